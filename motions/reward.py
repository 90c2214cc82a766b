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


def angle_between(a, b) -> np.ndarray:
    """Angle between vectors, radians, as atan2(|a × b|, a · b), broadcasting over (..., 3) numpy."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


@numba.njit(inline="always")
def vector_angle(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """:func:`angle_between` of one pair of 3-vectors, for compiled loops (the environment's step).

    The same formula, atan2(|a × b|, a · b); tests hold the two equal to 1e-12. The numpy version
    stays numpy because the shipped dataset's bytes depend on its exact rounding.
    """
    cx = ay * bz - az * by
    cy = az * bx - ax * bz
    cz = ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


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
    """r_pt of one angle (radians), for compiled loops: the formula of :func:`reward_from_angle`."""
    return (math.exp(1.0 - angle / math.pi) - 1.0) / math.e


def reward_from_angle(angle):
    """r_pt of pointing angles ∠(V_HT, V_EH) in radians (numpy or torch): θ̂ = 1 − angle/π, (e^θ̂ − 1)/e."""
    theta_hat = 1.0 - angle / math.pi
    if _is_torch(angle):
        import torch

        return (torch.exp(theta_hat) - 1.0) / math.e
    return (np.exp(theta_hat) - 1.0) / math.e


def reward_to_angle_deg(reward):
    """Inverse of r_pt: the alignment angle (degrees) that gives a reward value."""
    theta_hat = np.log(np.asarray(reward, dtype=np.float64) * math.e + 1.0)
    return np.degrees((1.0 - theta_hat) * math.pi)
