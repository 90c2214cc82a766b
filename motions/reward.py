"""The paper's pointing reward, r_pt (Deichler et al. 2023, Eq. 2): the one definition in the project.

``pointing_task.rewards`` re-exports it for the environment; the motion tools (dataset figures,
generator calibration) use it from here because ``motions`` sits below ``pointing_task``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

R_PT_MAX = (math.e - 1.0) / math.e
"""Maximum of r_pt (perfect alignment): (e − 1)/e ≈ 0.632."""


def _is_torch(x) -> bool:
    return type(x).__module__.startswith("torch")


@numba.njit(inline="always")
def vector_angle(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """Angle between two 3-vectors, radians: atan2(|a × b|, a · b), accurate near 0 and π.

    The one scalar definition; the numpy path and the environment's compiled step both call it.
    """
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


@numba.njit(cache=True)
def _angle_rows(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    for i in range(a.shape[0]):
        out[i] = vector_angle(a[i, 0], a[i, 1], a[i, 2], b[i, 0], b[i, 1], b[i, 2])


def angle_between(a, b) -> np.ndarray:
    """Angle between vectors, radians, broadcasting over (..., 3) numpy (see :func:`vector_angle`)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    shape = a.shape[:-1]
    out = np.empty(int(np.prod(shape)))
    _angle_rows(np.ascontiguousarray(a.reshape(-1, 3)), np.ascontiguousarray(b.reshape(-1, 3)), out)
    return out.reshape(shape) if shape else out[0]


def pointing_angle(elbow, wrist, target):
    """∠(V_HT, V_EH), radians: between wrist → target and elbow → wrist. Broadcasts over (..., 3).

    Computed as atan2(|a × b|, a · b), accurate near 0 and π. Numpy arrays or torch tensors.
    """
    if _is_torch(elbow) or _is_torch(wrist) or _is_torch(target):
        import torch

        elbow, wrist, target = torch.broadcast_tensors(*(torch.as_tensor(v) for v in (elbow, wrist, target)))
        v_eh = wrist - elbow
        v_ht = target - wrist
        return torch.atan2(torch.linalg.norm(torch.cross(v_ht, v_eh, dim=-1), dim=-1), (v_ht * v_eh).sum(-1))
    wrist = np.asarray(wrist, dtype=np.float64)
    return angle_between(np.asarray(target, dtype=np.float64) - wrist, wrist - np.asarray(elbow, dtype=np.float64))


def pointing_reward(elbow, wrist, target):
    """r_pt = (e^θ̂ − 1)/e with θ̂ = 1 − ∠(V_HT, V_EH)/π; in [0, (e − 1)/e].

    Args:
        elbow: (..., 3) elbow positions, metres (numpy or torch, broadcasting).
        wrist: (..., 3) wrist positions.
        target: (..., 3) target positions.

    Returns:
        (...) reward; 0.632 when the forearm points exactly at the target, 0 when exactly away.
    """
    return reward_from_angle(pointing_angle(elbow, wrist, target))


@numba.njit(inline="always")
def r_pt_of_angle(angle: float) -> float:
    """r_pt of one angle (radians): θ̂ = 1 − angle/π, r_pt = (e^θ̂ − 1)/e. The scalar definition."""
    return (math.exp(1.0 - angle / math.pi) - 1.0) / math.e


@numba.njit(cache=True)
def _r_pt_rows(angle: np.ndarray, out: np.ndarray) -> None:
    for i in range(angle.shape[0]):
        out[i] = r_pt_of_angle(angle[i])


def reward_from_angle(angle):
    """r_pt of pointing angles ∠(V_HT, V_EH) in radians (numpy or torch, any shape)."""
    if _is_torch(angle):
        import torch

        return (torch.exp(1.0 - angle / math.pi) - 1.0) / math.e  # the same formula, differentiable
    a = np.asarray(angle, dtype=np.float64)
    out = np.empty(a.size)
    _r_pt_rows(np.ascontiguousarray(a.reshape(-1)), out)
    return out.reshape(a.shape) if a.shape else out[0]


def reward_to_angle_deg(reward):
    """Inverse of r_pt: the alignment angle (degrees) that gives a reward value."""
    theta_hat = np.log(np.asarray(reward, dtype=np.float64) * math.e + 1.0)
    return np.degrees((1.0 - theta_hat) * math.pi)
