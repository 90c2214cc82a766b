# OptiTrack Motive skeleton naming (BVH export; an asset prefix such as "Skeleton_" is ignored).
# keypoint of our humanoid: BVH joint ("<joint>/end" = that joint's End Site)
pelvis: Hip
spine: Ab
chest: Chest
neck: Neck
head: Head
right_shoulder: RUArm
right_elbow: RFArm
right_wrist: RHand
right_index_tip: RHand/end
left_shoulder: LUArm
left_elbow: LFArm
left_wrist: LHand
left_index_tip: LHand/end
right_hip: RThigh
right_knee: RShin
right_ankle: RFoot
right_toe: RToe
left_hip: LThigh
left_knee: LShin
left_ankle: LFoot
left_toe: LToe
