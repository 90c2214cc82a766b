"""AMP features of the humanoid: the one definition, used by the environment and the expert sampler.

A frame's features (after Peng et al. 2021 / IsaacGymEnvs HumanoidAMP, adapted to our hinges and made
heading-invariant, as task-conditioned AMP environments do):

====================  =====  ==========================================================
term                  size   meaning
====================  =====  ==========================================================
root height           1      pelvis z, metres
root tilt             6      pelvis rotation with the heading removed: its x and z axes
root linear velocity  3      in the heading frame, m/s
root angular velocity 3      in the heading frame, rad/s
joint positions       D      hinge angles, rad
joint velocities      D      hinge velocities, rad/s
key positions         3·K    key keypoints relative to the pelvis, in the heading frame, m
====================  =====  ==========================================================

The discriminator sees a pair (s_t, s_t+1): :func:`amp_pair_features` concatenates the two frames.
For the welded ``upper_body`` the root terms are constant (the running normaliser maps them to 0).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

KEY_KEYPOINTS = {
    "upper_body": ("head", "right_wrist", "left_wrist", "right_index_tip", "left_index_tip"),
    "full_body": ("head", "right_wrist", "left_wrist", "right_index_tip", "left_index_tip",
                  "right_ankle", "left_ankle"),
}
"""Keypoints whose root-relative positions enter the AMP features, per embodiment."""


class HumanoidState(NamedTuple):
    """A batch of humanoid states (torch tensors, or numpy arrays converted by the functions).

    Shapes: N states, D hinges of the embodiment, K key keypoints.
    """

    root_pos: torch.Tensor
    """(N, 3) pelvis position, world metres."""
    root_quat: torch.Tensor
    """(N, 4) pelvis orientation, unit quaternion (w, x, y, z), world."""
    root_lin_vel: torch.Tensor
    """(N, 3) pelvis linear velocity, world m/s."""
    root_ang_vel: torch.Tensor
    """(N, 3) pelvis angular velocity, world rad/s."""
    joint_pos: torch.Tensor
    """(N, D) hinge angles, rad."""
    joint_vel: torch.Tensor
    """(N, D) hinge velocities, rad/s."""
    key_pos: torch.Tensor
    """(N, K, 3) key keypoint positions, world metres."""


def as_torch_state(state: HumanoidState, device: str | torch.device = "cpu") -> HumanoidState:
    """Convert every field to a float32 tensor on ``device``."""
    return HumanoidState(*(torch.as_tensor(np.asarray(v) if not torch.is_tensor(v) else v,
                                           dtype=torch.float32, device=device) for v in state))


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) unit quaternions (w, x, y, z) → (..., 3, 3) rotation matrices."""
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], dim=-1).reshape(q.shape[:-1] + (3, 3))


def heading_rotation(rot: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotations → (..., 3, 3) world-to-heading-frame rotations (inverse yaw about z)."""
    yaw = torch.atan2(rot[..., 1, 0], rot[..., 0, 0])
    c, s = torch.cos(yaw), torch.sin(yaw)
    zero, one = torch.zeros_like(c), torch.ones_like(c)
    return torch.stack([c, s, zero, -s, c, zero, zero, zero, one], dim=-1).reshape(c.shape + (3, 3))


def amp_frame_features(state: HumanoidState) -> torch.Tensor:
    """Per-frame AMP features, (N, 13 + 2D + 3K) float32 (see the module docstring)."""
    s = state if all(torch.is_tensor(v) for v in state) else as_torch_state(state)
    rot = quat_to_matrix(s.root_quat)
    to_heading = heading_rotation(rot)
    local_rot = to_heading @ rot
    tilt = torch.cat([local_rot[..., :, 0], local_rot[..., :, 2]], dim=-1)
    lin_vel = (to_heading @ s.root_lin_vel.unsqueeze(-1)).squeeze(-1)
    ang_vel = (to_heading @ s.root_ang_vel.unsqueeze(-1)).squeeze(-1)
    rel = s.key_pos - s.root_pos.unsqueeze(-2)
    key = torch.einsum("nij,nkj->nki", to_heading, rel).reshape(rel.shape[0], -1)
    return torch.cat([s.root_pos[..., 2:3], tilt, lin_vel, ang_vel, s.joint_pos, s.joint_vel, key], dim=-1)


def amp_pair_features(state_t: HumanoidState, state_next: HumanoidState) -> torch.Tensor:
    """Discriminator input for transitions (s_t, s_t+1): (N, 2F) = [features(s_t), features(s_t+1)]."""
    return torch.cat([amp_frame_features(state_t), amp_frame_features(state_next)], dim=-1)


def amp_feature_size(num_joints: int, num_keys: int) -> int:
    """F, the per-frame feature size."""
    return 13 + 2 * num_joints + 3 * num_keys
