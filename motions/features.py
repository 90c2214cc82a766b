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

import math

import numba
import numpy as np
import torch

KEY_KEYPOINTS = {
    "upper_body": ("head", "right_wrist", "left_wrist", "right_index_tip", "left_index_tip"),
    "full_body": ("head", "right_wrist", "left_wrist", "right_index_tip", "left_index_tip",
                  "right_ankle", "left_ankle"),
}
"""Keypoints whose root-relative positions enter the AMP features, per embodiment."""


class HumanoidState(NamedTuple):
    """A batch of humanoid states (numpy arrays; CPU torch tensors are accepted and converted).

    Shapes: N states, D hinges of the embodiment, K key keypoints.
    """

    root_pos: np.ndarray
    """(N, 3) pelvis position, world metres."""
    root_quat: np.ndarray
    """(N, 4) pelvis orientation, unit quaternion (w, x, y, z), world."""
    root_lin_vel: np.ndarray
    """(N, 3) pelvis linear velocity, world m/s."""
    root_ang_vel: np.ndarray
    """(N, 3) pelvis angular velocity, world rad/s."""
    joint_pos: np.ndarray
    """(N, D) hinge angles, rad."""
    joint_vel: np.ndarray
    """(N, D) hinge velocities, rad/s."""
    key_pos: np.ndarray
    """(N, K, 3) key keypoint positions, world metres."""
    root_rot: np.ndarray | None = None
    """(N, 3, 3) pelvis rotation matrix, if the caller has it (the simulator does); else computed
    from ``root_quat``."""


def quat_to_matrix(q):
    """(..., 4) unit quaternions (w, x, y, z) → (..., 3, 3) rotation matrices (numpy or torch)."""
    if torch.is_tensor(q):
        return torch.from_numpy(quat_to_matrix(q.detach().cpu().numpy())).to(q)
    q = np.asarray(q, dtype=np.float64)
    w, x, y, z = (q[..., i] for i in range(4))
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


@numba.njit(inline="always")
def amp_row(root_pos, rot, lin_vel, ang_vel, joint_pos, joint_vel, key_pos, out) -> None:
    """Features of one frame into ``out`` (F,): the one definition (see the module docstring).

    Args: root_pos (3,), rot (3, 3) root rotation, lin_vel/ang_vel (3,) world, joint_pos/joint_vel
    (D,), key_pos (K, 3) world, out (F,) float32.
    """
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    d = joint_pos.shape[0]
    out[0] = root_pos[2]
    # vectors in the heading frame: (c·x + s·y, −s·x + c·y, z)
    for j, col in ((1, 0), (4, 2)):  # root x and z axes: the tilt (6-D rotation) once de-yawed
        out[j] = c * rot[0, col] + s * rot[1, col]
        out[j + 1] = -s * rot[0, col] + c * rot[1, col]
        out[j + 2] = rot[2, col]
    out[7] = c * lin_vel[0] + s * lin_vel[1]
    out[8] = -s * lin_vel[0] + c * lin_vel[1]
    out[9] = lin_vel[2]
    out[10] = c * ang_vel[0] + s * ang_vel[1]
    out[11] = -s * ang_vel[0] + c * ang_vel[1]
    out[12] = ang_vel[2]
    for j in range(d):
        out[13 + j] = joint_pos[j]
        out[13 + d + j] = joint_vel[j]
    base = 13 + 2 * d
    for k in range(key_pos.shape[0]):
        x = key_pos[k, 0] - root_pos[0]
        y = key_pos[k, 1] - root_pos[1]
        out[base + 3 * k] = c * x + s * y
        out[base + 3 * k + 1] = -s * x + c * y
        out[base + 3 * k + 2] = key_pos[k, 2] - root_pos[2]


@numba.njit(cache=True)
def _amp_rows(root_pos, rot, lin_vel, ang_vel, joint_pos, joint_vel, key_pos, out) -> None:
    for i in range(out.shape[0]):
        amp_row(root_pos[i], rot[i], lin_vel[i], ang_vel[i], joint_pos[i], joint_vel[i], key_pos[i], out[i])


def _numpy(x) -> np.ndarray:
    x = x.detach().cpu().numpy() if torch.is_tensor(x) else x
    return np.ascontiguousarray(x, dtype=np.float64)


def amp_frame_features(state: HumanoidState) -> np.ndarray:
    """Per-frame AMP features, (N, 13 + 2D + 3K) float32 numpy (see the module docstring)."""
    root_pos = _numpy(state.root_pos)
    rot = quat_to_matrix(_numpy(state.root_quat)) if state.root_rot is None else _numpy(state.root_rot)
    joint_pos = _numpy(state.joint_pos)
    key = _numpy(state.key_pos)
    out = np.empty((root_pos.shape[0], amp_feature_size(joint_pos.shape[1], key.shape[1])), dtype=np.float32)
    _amp_rows(root_pos, rot, _numpy(state.root_lin_vel), _numpy(state.root_ang_vel), joint_pos,
              _numpy(state.joint_vel), key, out)
    return out


def amp_pair_features(state_t: HumanoidState, state_next: HumanoidState) -> np.ndarray:
    """Discriminator input for transitions (s_t, s_t+1): (N, 2F) = [features(s_t), features(s_t+1)]."""
    return np.concatenate([amp_frame_features(state_t), amp_frame_features(state_next)], axis=-1)


def amp_feature_size(num_joints: int, num_keys: int) -> int:
    """F, the per-frame feature size."""
    return 13 + 2 * num_joints + 3 * num_keys


def amp_feature_names(joint_names, key_names) -> tuple[str, ...]:
    """The F names of a frame's features, in :func:`amp_row`'s order (diagnostics and reports)."""
    root = ("root_height", "tilt_x_x", "tilt_x_y", "tilt_x_z", "tilt_z_x", "tilt_z_y", "tilt_z_z",
            "root_vel_x", "root_vel_y", "root_vel_z", "root_angvel_x", "root_angvel_y", "root_angvel_z")
    keys = tuple(f"{k}_{a}" for k in key_names for a in "xyz")
    return root + tuple(f"q_{j}" for j in joint_names) + tuple(f"qd_{j}" for j in joint_names) + keys
