"""Left/right mirroring about the character's sagittal plane (y → −y).

The model is built exactly symmetric (see :mod:`motions.humanoid`), so a configuration mirrors by a
sign rule: swap every ``left_``/``right_`` hinge with its partner and negate the hinges about the x or
z axis (a reflection turns a rotation by θ about x or z into one by −θ, about y into the same one);
the root position's y and the root quaternion's x and z components change sign.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from motions.clip import Clip
from motions.humanoid import build_model
from motions.kinematics import full_body_qpos_names


def swap_side(name: str) -> str:
    """``left_x`` ↔ ``right_x``; other names unchanged."""
    if name.startswith("left_"):
        return "right_" + name[5:]
    if name.startswith("right_"):
        return "left_" + name[6:]
    return name


def hinge_sign(model, name: str) -> float:
    """How a hinge's angle mirrors: +1 about y, −1 about x or z (module docstring)."""
    return 1.0 if abs(model.jnt_axis[model.joint(name).id][1]) >= 0.5 else -1.0


@functools.lru_cache(maxsize=None)
def _qpos_mirror_rule() -> tuple[np.ndarray, np.ndarray]:
    """(permutation, sign) with mirrored_qpos = sign * qpos[..., permutation]."""
    names = full_body_qpos_names()
    model = build_model("full_body")
    perm = np.array([names.index(swap_side(n)) for n in names])
    sign = np.ones(len(names))
    sign[[1, 4, 6]] = -1.0  # root y, quaternion x and z
    sign[7:] = [hinge_sign(model, n) for n in names[7:]]
    return perm, sign


def mirror_qpos(qpos: np.ndarray) -> np.ndarray:
    """Mirror full-body configurations, (..., 37) → (..., 37)."""
    perm, sign = _qpos_mirror_rule()
    return sign * np.asarray(qpos)[..., perm]


def mirror_points(points: np.ndarray) -> np.ndarray:
    """Reflect world points, (..., 3): y → −y."""
    out = np.array(points, dtype=np.float64, copy=True)
    out[..., 1] *= -1.0
    return out


def mirror_keypoints(keypoints: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Mirror keypoint trajectories (T, K, 3): reflect and swap left/right columns."""
    perm = [names.index(swap_side(n)) for n in names]
    return mirror_points(np.asarray(keypoints)[:, perm])


MIRROR_NOTE = "mirrored clip: geometric entries of params (aim_point, target_facts) describe the unmirrored original"


def mirror_clip(clip: Clip) -> Clip:
    """The clip's mirror image (pointing with the other hand at the reflected target)."""
    if tuple(clip.qpos_names) != full_body_qpos_names():
        raise ValueError("mirror_clip needs full-body qpos in the clip format's column order")
    params = {k: v for k, v in clip.params.items() if k != "mirror_note"}
    if not clip.mirrored:
        params["mirror_note"] = MIRROR_NOTE
    return dataclasses.replace(
        clip,
        qpos=mirror_qpos(clip.qpos),
        keypoints=mirror_keypoints(clip.keypoints, tuple(clip.keypoint_names)),
        target=mirror_points(clip.target),
        hand="left" if clip.hand == "right" else "right",
        mirrored=not clip.mirrored,
        params=params,
    )
