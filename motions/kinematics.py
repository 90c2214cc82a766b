"""Forward kinematics of the humanoid: qpos sequences → keypoint positions, and qpos naming."""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from motions.humanoid import build_model, hinge_names, keypoint_names, site_ids

ROOT_QPOS_NAMES = ("root_x", "root_y", "root_z", "root_qw", "root_qx", "root_qy", "root_qz")


@functools.lru_cache(maxsize=None)
def full_body_qpos_names() -> tuple[str, ...]:
    """Names of the full-body model's qpos columns (the clip format's qpos layout)."""
    return ROOT_QPOS_NAMES + hinge_names(build_model("full_body"))


def axis_rotations(axis: str, angles: np.ndarray | float) -> np.ndarray:
    """Rotation matrices (..., 3, 3) by ``angles`` (radians, any shape) about the axis ``"X"``, ``"Y"``
    or ``"Z"`` (right-handed, active)."""
    a = np.asarray(angles, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    rows = {"X": [one, zero, zero, zero, c, -s, zero, s, c],
            "Y": [c, zero, s, zero, one, zero, -s, zero, c],
            "Z": [c, -s, zero, s, c, zero, zero, zero, one]}[axis]
    return np.stack(rows, axis=-1).reshape(a.shape + (3, 3))


def point_speed(points: np.ndarray, fps: float) -> np.ndarray:
    """(T, 3) trajectory → (T,) speed, m/s (central differences, one-sided at the ends)."""
    return np.linalg.norm(np.gradient(np.asarray(points, dtype=np.float64), 1.0 / fps, axis=0), axis=-1)


def farthest_travelling_hand(wrists: dict[str, np.ndarray]) -> str:
    """The pointing hand of a motion without a label: of {"right": (T, 3), "left": (T, 3)} wrist
    trajectories, the one that gets farthest from its first position."""
    travel = {side: float(np.linalg.norm(w - w[0], axis=1).max()) for side, w in wrists.items()}
    return max(travel, key=travel.get)


def embodiment_qpos(qpos_full: np.ndarray, embodiment: str) -> np.ndarray:
    """Select an embodiment's qpos from full-body qpos, (..., 37) → (..., nq of the embodiment).

    ``upper_body`` has no root joint and no legs: its qpos is the full body's upper hinges.
    """
    if embodiment == "full_body":
        return np.asarray(qpos_full)
    names = full_body_qpos_names()
    cols = [names.index(n) for n in hinge_names(build_model(embodiment))]
    return np.asarray(qpos_full)[..., cols]


class ForwardKinematics:
    """Keypoint world positions of the full-body model for a batch of configurations."""

    def __init__(self, embodiment: str = "full_body"):
        self.embodiment = embodiment
        self.model = build_model(embodiment)
        self.data = mujoco.MjData(self.model)
        self.keypoint_names = keypoint_names(embodiment)
        self._site_ids = site_ids(self.model, self.keypoint_names)

    def keypoints(self, qpos: np.ndarray) -> np.ndarray:
        """(T, nq) configurations of this embodiment → (T, K, 3) keypoint positions, metres."""
        qpos = np.atleast_2d(np.asarray(qpos, dtype=np.float64))
        if qpos.shape[1] != self.model.nq:
            raise ValueError(f"qpos has {qpos.shape[1]} columns, the {self.embodiment} model has nq={self.model.nq}")
        out = np.empty((qpos.shape[0], len(self._site_ids), 3))
        for t, q in enumerate(qpos):  # offline data path only; the environment steps in batch
            self.data.qpos[:] = q
            mujoco.mj_kinematics(self.model, self.data)
            out[t] = self.data.site_xpos[self._site_ids]
        return out


@functools.lru_cache(maxsize=None)
def full_body_kinematics() -> ForwardKinematics:
    """A shared full-body FK object (not thread-safe; the data pipeline is single-threaded)."""
    return ForwardKinematics("full_body")
