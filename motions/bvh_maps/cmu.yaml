# CMU Graphics Lab mocap naming (the common BVH conversions of the CMU database).
# keypoint of our humanoid: BVH joint ("<joint>/end" = that joint's End Site)
pelvis: Hips
spine: LowerBack
chest: Spine1
neck: Neck
head: Head
right_shoulder: RightArm
right_elbow: RightForeArm
right_wrist: RightHand
right_index_tip: RightHandIndex1/end
left_shoulder: LeftArm
left_elbow: LeftForeArm
left_wrist: LeftHand
left_index_tip: LeftHandIndex1/end
right_hip: RightUpLeg
right_knee: RightLeg
right_ankle: RightFoot
right_toe: RightToeBase
left_hip: LeftUpLeg
left_knee: LeftLeg
left_ankle: LeftFoot
left_toe: LeftToeBase
