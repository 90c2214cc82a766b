"""Policy observations of the pointing task: the humanoid state in the root frame.

MuJoCo sensors compute the humanoid terms inside the physics call (:mod:`pointing_task.model`); the
environment appends hand and phase.

Layout of the ``policy`` group, in order (B = bodies below the pelvis, D = hinges):

===============  ======  ===================================================================
term             size    meaning (root frame = the pelvis frame)
===============  ======  ===================================================================
root_height      1       pelvis height above the floor, m
root_up          3       the world's up axis in the root frame (tilt; gravity direction)
root_lin_vel     3       pelvis linear velocity, root frame, m/s
root_ang_vel     3       pelvis angular velocity, root frame, rad/s
joint_pos        D       hinge angles, rad
joint_vel        D       hinge velocities, rad/s
body_pos         3B      body origins relative to the pelvis, root frame, m
body_xaxis       3B      body x axes in the root frame  } the 6-D rotation of each body
body_zaxis       3B      body z axes in the root frame  }
body_lin_vel     3B      body origin velocities relative to the moving pelvis, root frame, m/s
body_ang_vel     3B      body angular velocities relative to the pelvis, root frame, rad/s
target           3       pointing target relative to the pelvis, root frame, m
aim              6       (``aim_input``) the clip hand's unit elbow→wrist and wrist→target directions,
                         root frame: r_pt is a function of their angle
hand             1       (``hand_input``) +1 right hand, −1 left
phase            1       (``phase_input``) p = t / T_clip in [0, 1], or segment-aligned (``segment_phase``)
===============  ======  ===================================================================

The ``critic`` group is the policy group followed by [phase, goal_active, episode_progress]
(privileged timing the value function needs to predict a gated reward, even without phase input).
"""

from __future__ import annotations


def observation_layout(num_bodies: int, num_joints: int, hand_input: bool, phase_input: bool,
                       aim_input: bool) -> list[tuple[str, int]]:
    """(term, size) of the policy group, in order (see the module docstring)."""
    layout = [("root_height", 1), ("root_up", 3), ("root_lin_vel", 3), ("root_ang_vel", 3),
              ("joint_pos", num_joints), ("joint_vel", num_joints)]
    layout += [(name, 3 * num_bodies) for name in ("body_pos", "body_xaxis", "body_zaxis", "body_lin_vel",
                                                   "body_ang_vel")]
    layout.append(("target", 3))
    if aim_input:
        layout.append(("aim", 6))
    if hand_input:
        layout.append(("hand", 1))
    if phase_input:
        layout.append(("phase", 1))
    return layout


CRITIC_EXTRA = (("phase", 1), ("goal_active", 1), ("episode_progress", 1))
