"""Left–right symmetry of the pointing task: one policy, one arm's problem.

The humanoid is built exactly symmetric about its sagittal plane (:mod:`motions.mirror`), and the
datasets hold every clip and its mirror. A left-hand gesture is then the mirror image of a
right-hand one, and a policy that must learn both learns the same skill twice. With
``PointingEnvCfg.mirror_left`` the env shows every left-hand episode to the policy mirrored, as the
right-hand episode it mirrors, and mirrors the policy's actions back: the one network only ever
solves right-hand problems, with twice the samples for each, and points with the left hand by
symmetry. The discriminator, the rewards and every recorded motion stay in the world as it is.

The maps are signed permutations, ``mirrored = sign * x[..., perm]``, under the reflection
M = diag(1, −1, 1) (y → −y). A body frame mirrors to its partner's as R ↦ M R M, so, in the root frame:

* positions, linear velocities, directions (a body's x and z axes, the up axis, the target, the aim
  vectors) keep x and z and negate y, and are swapped with the partner body's;
* angular velocities are axial vectors: they negate x and z and keep y;
* hinge angles and speeds swap with the partner hinge, negated for hinges about x or z
  (:func:`motions.mirror.swap_side`, the sign rule of :mod:`motions.mirror`);
* the hand input flips; the height, the phase and the critic's timing terms are unchanged.

``tests/test_symmetry.py`` checks the maps against the simulator: the observation of a mirrored
state is the mirrored observation, to float precision, after reset and after steps.
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from motions.mirror import hinge_sign, swap_side

POLAR = np.array([1.0, -1.0, 1.0])
"""Sign of a polar vector's (x, y, z) under the reflection."""
AXIAL = np.array([-1.0, 1.0, -1.0])
"""Sign of an axial vector's (angular velocity's) components under the reflection."""

_VECTOR_TERMS = {"root_up": POLAR, "root_lin_vel": POLAR, "root_ang_vel": AXIAL, "target": POLAR}
_BODY_TERMS = {"body_pos": POLAR, "body_xaxis": POLAR, "body_zaxis": POLAR, "body_lin_vel": POLAR,
               "body_ang_vel": AXIAL}


def hinge_mirror(model: mujoco.MjModel, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(perm, sign) over the hinges ``names`` of ``model``: swap with the partner, negate about x or z.

    Raises:
        ValueError: if a hinge's partner is not among ``names`` (the set is not symmetric).
    """
    names = list(names)
    missing = sorted({swap_side(n) for n in names} - set(names))
    if missing:
        raise ValueError(f"hinges without a mirror partner: {missing}")
    perm = np.array([names.index(swap_side(n)) for n in names])
    sign = np.array([hinge_sign(model, n) for n in names])
    return perm, sign


def observation_mirror(layout: Sequence[tuple[str, int]], bodies: Sequence[str], hinges: Sequence[str],
                       model: mujoco.MjModel, extra: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(perm, sign) of the policy observation (``pointing_task.observations.observation_layout``),
    followed by ``extra`` unchanged columns (the critic's timing terms).

    Raises:
        ValueError: on a term this map does not know (a new term must say how it mirrors).
    """
    bodies = list(bodies)
    body_perm = np.array([bodies.index(swap_side(b)) for b in bodies])
    h_perm, h_sign = hinge_mirror(model, hinges)
    perm, sign, start = [], [], 0
    for term, size in layout:
        idx = start + np.arange(size)
        if term in ("root_height", "phase"):
            p, s = idx, np.ones(size)
        elif term in _VECTOR_TERMS:
            p, s = idx, _VECTOR_TERMS[term]
        elif term in ("joint_pos", "joint_vel"):
            p, s = start + h_perm, h_sign
        elif term in _BODY_TERMS:
            p = (start + 3 * body_perm[:, None] + np.arange(3)[None]).ravel()
            s = np.tile(_BODY_TERMS[term], len(bodies))
        elif term == "aim":
            p, s = idx, np.tile(POLAR, 2)
        elif term == "hand":
            p, s = idx, -np.ones(size)
        else:
            raise ValueError(f"observation term {term!r} has no mirror rule")
        if len(p) != size:
            raise ValueError(f"observation term {term!r}: {size} columns, mirror rule for {len(p)}")
        perm.append(p)
        sign.append(s)
        start += size
    perm.append(start + np.arange(extra))
    sign.append(np.ones(extra))
    return np.concatenate(perm).astype(np.int64), np.concatenate(sign)


def action_mirror(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(perm, sign) over the actuators: PD targets of the mirrored pose are ``sign * q[perm]``.

    Raises:
        ValueError: if an actuated hinge's partner is not actuated.
    """
    joints = [model.joint(j).name for j in model.actuator_trnid[:, 0]]
    return hinge_mirror(model, joints)


def mirror_actions(actions: np.ndarray, offset: np.ndarray, scale: np.ndarray, perm: np.ndarray,
                   sign: np.ndarray, clip: float) -> np.ndarray:
    """Policy actions in the mirrored frame → the env's actions for the real (mirrored back) pose.

    PD target q = offset + clip(a)·scale; the real pose's target is sign·q[perm], and the env's
    action the one that gives it. With a symmetric offset and scale (a dataset with its mirrors)
    this is sign·clip(a)[perm] exactly.
    """
    target = offset + np.clip(actions, -clip, clip) * scale
    return (sign * target[..., perm] - offset) / scale
