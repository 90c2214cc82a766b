"""How a policy's action becomes PD targets: ctrl = clamp(offset + clip(a) · scale, joint range).

Two maps (``PointingEnvCfg.action_offset``):

* ``"rest"``: the offset is the dataset's mean first-frame pose, so a = 0 holds the character still
  at rest; the scale is ``action_scale`` × each joint's largest deviation from that pose in the
  training clips (at least :data:`MIN_ACTION_REACH`). Joints the clips keep still (the trunk) get a
  small range, and so little exploration noise; the pointing shoulder its full flexion.
* ``"zero"``: the offset is 0 (the arms straight down) and the scale ``action_scale`` ×
  max(|lower|, |upper|) of the joint's range (the map of the policies trained before session 6).
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from motions.clip import Clip
from motions.kinematics import full_body_qpos_names

MIN_ACTION_REACH = 0.05
"""rad: the smallest PD-target reach per unit action with ``action_offset="rest"`` (a joint the clips
hold still, such as the trunk, still gets a little room to balance)."""


def action_map(model: mujoco.MjModel, offset_kind: str, action_scale: float,
               train_clips: Sequence[Clip]) -> tuple[np.ndarray, np.ndarray]:
    """(nu,) offset and (nu,) scale of the actuators' PD targets, radians (module docstring).

    Args:
        model: the embodiment's model (its actuators drive hinges).
        offset_kind: ``"rest"`` or ``"zero"``.
        action_scale: the multiple of each joint's reach that a = ±1 spans.
        train_clips: the dataset's training clips (full-body qpos), for the rest pose and reach.
    """
    joints = model.actuator_trnid[:, 0]
    if offset_kind == "zero":
        lo, hi = model.jnt_range[joints, 0], model.jnt_range[joints, 1]
        return np.zeros(model.nu), action_scale * np.maximum(np.abs(lo), np.abs(hi))
    if offset_kind != "rest":
        raise ValueError(f"action offset must be 'rest' or 'zero', got {offset_kind!r}")
    names = full_body_qpos_names()
    cols = [names.index(model.joint(j).name) for j in joints]
    rest = np.mean([c.qpos[0, cols] for c in train_clips], axis=0)
    reach = np.max([np.abs(c.qpos[:, cols] - rest).max(axis=0) for c in train_clips], axis=0)
    return np.ascontiguousarray(rest), action_scale * np.maximum(reach, MIN_ACTION_REACH)
