"""Retargeting keypoint trajectories (a BVH file's, in our axes and metres) onto the humanoid.

Two parts, because they fail differently:

* **Body** (pelvis, spine, chest, neck, head, shoulders, legs): mink IK on the full-body model with a
  free root, to a *direction-preserving* goal skeleton (each keypoint at its parent's goal plus our
  segment length along the file's segment direction), warm-started frame to frame. It is solved at
  ``solve_fps`` (30 by default) and interpolated in between (root position linearly, root
  orientation by normalised lerp, hinges linearly): the body moves slowly next to the control rate,
  and IK is what an import spends its time on.
* **Arms**, at every frame, in closed form from the solved torso: the shoulder's flexion and
  abduction put the upper arm along the file's, its twist puts the elbow's bend in the file's plane,
  the elbow angle is the file's, and the wrist points the hand along the file's. Position IK on the
  arms could not do this: our shoulders are rigid on the chest, so where the file's collar puts a
  shoulder our chest cannot reach, the IK bent the elbow to make up the distance (4–11° too flexed),
  and from a T pose (the shoulder's gimbal) it slid into the far corner of the joint limits.
  Of the two solutions of the y-x-z shoulder, the one within the joint limits and nearest the
  previous frame is taken; at the gimbal (arm straight out to the side) and with a straight elbow
  (bend plane undefined) the previous frame's flexion and twist are kept.
"""

from __future__ import annotations

import math
from typing import Callable

import mink
import mujoco
import numpy as np

from motions.humanoid import build_model
from motions.kinematics import axis_rotations, full_body_kinematics

PARENT = {
    "spine": "pelvis", "chest": "spine", "neck": "chest", "head": "neck",
    **{f"{s}_{k}": f"{s}_{p}" for s in ("right", "left") for k, p in
       (("elbow", "shoulder"), ("wrist", "elbow"), ("index_tip", "wrist"), ("knee", "hip"),
        ("ankle", "knee"), ("toe", "ankle"))},
    **{f"{s}_shoulder": "chest" for s in ("right", "left")},
    **{f"{s}_hip": "pelvis" for s in ("right", "left")},
}
"""Parent keypoint of each keypoint in the retargeting tree (pelvis is the root)."""
ROLE_COST = {"pelvis": 1.0, "spine": 0.3, "chest": 0.5, "neck": 0.3, "head": 0.3}
"""IK position cost per keypoint; shoulder and leg keypoints default to 1.0."""
ARM_KEYPOINTS = ("elbow", "wrist", "index_tip")
"""Keypoints placed by the closed-form arm solve, not by the body IK."""
GIMBAL_COS = 0.05
"""|cos(abduction)| below which the shoulder is at its gimbal (flexion and twist share an axis)."""
STRAIGHT_SIN = math.sin(math.radians(8.0))
"""sin(elbow angle) below which the bend plane is too ill-defined to set the twist from."""


def solve_retarget(points: dict[str, np.ndarray], rest: dict[str, np.ndarray], fps: float, iterations: int = 20, solve_fps: float = 30.0,
                   progress: Callable[[int, int], None] | None = None) -> np.ndarray:
    """(T, 37) full-body qpos meeting the keypoint trajectories ``points`` ({keypoint: (T, 3)}).

    Args:
        points: keypoint positions per frame, our axes, metres (pelvis, chest, head, shoulders,
            elbows and wrists at least).
        rest: the same keypoints (3,) in the file's rest pose, our axes (any units): the body's
            segments turn from our rest pose as the file's turn from its rest pose, so a file whose
            spine is shaped unlike ours does not bend ours.
        fps: their frame rate.
        iterations: IK iterations per solved body frame (warm-started; the first frame gets 5×).
        solve_fps: the rate the body is solved at (≥ ``fps``: every frame).
        progress: called with (frames done, total).
    """
    T = next(iter(points.values())).shape[0]
    step = max(1, int(round(fps / solve_fps)))
    solved = np.unique(np.r_[np.arange(0, T, step), T - 1])
    model = build_model("full_body")
    qpos = interpolate_qpos(solved, _solve_body(model, points, rest, solved, iterations, progress, T), np.arange(T))
    for side in ("right", "left"):
        _set_arm(model, qpos, points, side)
    if progress:
        progress(T, T)
    return qpos


def _solve_body(model, points: dict[str, np.ndarray], rest: dict[str, np.ndarray], frames: np.ndarray,
                iterations: int, progress: Callable[[int, int], None] | None, total: int) -> np.ndarray:
    """IK of the body keypoints at ``frames``: (len(frames), nq)."""
    fk = full_body_kinematics()
    ours_rest = fk.keypoints(model.qpos0)[0]
    rest_of = {n: ours_rest[i] for i, n in enumerate(fk.keypoint_names)}
    wanted = {k for k in PARENT if (k in points or k in ("spine", "neck")) and
              not k.endswith(ARM_KEYPOINTS)}
    order = ["pelvis"]
    while len(order) <= len(wanted):  # parents before children
        order += sorted(k for k in wanted if k not in order and PARENT[k] in order)

    def source_of(key: str) -> str | None:
        """The nearest mapped ancestor-or-self of a keypoint (to take directions from)."""
        while key is not None and key not in points:
            key = PARENT.get(key)
        return key

    offsets = {}  # our segment offset per body keypoint and frame, (T, 3)
    for k in order[1:]:
        parent = PARENT[k]
        a, b = source_of(parent), (k if k in points else None)
        ours = rest_of[k] - rest_of[parent]
        if b is None or a is None or a == b:  # unmapped: keep our rest offset
            offsets[k] = np.broadcast_to(ours, (total, 3))
        else:
            offsets[k] = _turn(rest[b] - rest[a], points[b] - points[a], ours)
    tasks = {k: mink.FrameTask(k, "site", position_cost=ROLE_COST.get(k, 1.0), orientation_cost=0.0)
             for k in order}
    posture = mink.PostureTask(model, cost=1e-3)
    posture.set_target(model.qpos0)
    limits = [mink.ConfigurationLimit(model)]
    cfg = mink.Configuration(model)
    cfg.update(model.qpos0.copy())
    out = np.empty((len(frames), model.nq))
    for i, t in enumerate(frames):
        goal = {"pelvis": points["pelvis"][t]}
        for k in order[1:]:
            goal[k] = goal[PARENT[k]] + offsets[k][t]
        for k, task in tasks.items():
            task.set_target(mink.SE3.from_translation(goal[k]))
        for _ in range(iterations if i else 5 * iterations):
            v = mink.solve_ik(cfg, list(tasks.values()) + [posture], dt=0.1, solver="daqp",
                              damping=1e-3, limits=limits)
            cfg.integrate_inplace(v, 0.1)
        out[i] = cfg.q
        if progress:
            progress(int(t) + 1, total)
    out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    return out


def _turn(rest: np.ndarray, now: np.ndarray, ours: np.ndarray) -> np.ndarray:
    """(T, 3): ``ours`` turned by the shortest rotation that takes the direction ``rest`` (3,) to each
    direction ``now`` (T, 3) (Rodrigues); where they are opposite, ``ours`` flipped."""
    a = rest / max(np.linalg.norm(rest), 1e-12)
    b = now / np.maximum(np.linalg.norm(now, axis=1, keepdims=True), 1e-12)
    axis = np.cross(a, b)
    s = np.linalg.norm(axis, axis=1, keepdims=True)
    c = b @ a
    k = axis / np.maximum(s, 1e-12)
    turned = ours * c[:, None] + np.cross(k, ours) * s + k * (k @ ours)[:, None] * (1.0 - c[:, None])
    degenerate = (s[:, 0] < 1e-9)
    turned[degenerate] = np.where(c[degenerate, None] > 0, ours, -ours)
    return turned


def interpolate_qpos(known: np.ndarray, qpos: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Full-body qpos given at the (increasing) frame positions ``known`` → at the positions ``at``
    (fractional allowed): the root quaternion by normalised lerp (sign-aligned), the rest linearly."""
    quat = qpos[:, 3:7].copy()
    for i in range(1, len(quat)):  # q and −q are one rotation: keep neighbours on one side
        if quat[i] @ quat[i - 1] < 0:
            quat[i] = -quat[i]
    out = np.stack([np.interp(at, known, qpos[:, j]) for j in range(qpos.shape[1])], axis=1)
    q = np.stack([np.interp(at, known, quat[:, j]) for j in range(4)], axis=1)
    out[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)
    return out


def _ry(a: float) -> np.ndarray:
    return axis_rotations("Y", a)


def _rx(a: float) -> np.ndarray:
    return axis_rotations("X", a)


def _rz(a: float) -> np.ndarray:
    return axis_rotations("Z", a)


def _wrap_into(angle: float, lo: float, hi: float) -> tuple[float, float]:
    """``angle`` + 2πk nearest the range [lo, hi], clipped into it, and how far it had to be clipped."""
    best, excess = angle, math.inf
    for k in (-1, 0, 1):
        a = angle + 2.0 * math.pi * k
        clipped = min(max(a, lo), hi)
        if abs(a - clipped) < excess:
            best, excess = clipped, abs(a - clipped)
    return best, excess


def _set_arm(model, qpos: np.ndarray, points: dict[str, np.ndarray], side: str) -> None:
    """Write one arm's shoulder (y, x, z), elbow and wrist (x, y) angles into ``qpos`` in place, from
    the file's upper-arm, forearm and hand directions in the solved torso's frame."""
    col = {n: model.jnt_qposadr[model.joint(f"{side}_{n}").id] for n in
           ("shoulder_y", "shoulder_x", "shoulder_z", "elbow", "wrist_x", "wrist_y")}
    rng = {n: model.jnt_range[model.joint(f"{side}_{n}").id] for n in col}
    tip = model.site_pos[model.site(f"{side}_index_tip").id]
    tip_tilt = math.atan2(tip[0], -tip[2])  # the fingertip sits ahead of the hand's long axis
    torso = _torso_rotations(model, qpos)
    upper = points[f"{side}_elbow"] - points[f"{side}_shoulder"]
    fore = points[f"{side}_wrist"] - points[f"{side}_elbow"]
    hand = points[f"{side}_index_tip"] - points[f"{side}_wrist"] if f"{side}_index_tip" in points else fore
    prev = {"shoulder_y": 0.0, "shoulder_x": 0.0, "shoulder_z": 0.0}
    for t in range(len(qpos)):
        rt = torso[t].T
        u, f, h = (rt @ v[t] for v in (upper, fore, hand))
        u, f, h = (v / max(np.linalg.norm(v), 1e-12) for v in (u, f, h))
        elbow = math.acos(float(np.clip(u @ f, -1.0, 1.0)))
        best = None
        for y, x in _shoulder_branches(u, prev["shoulder_y"]):
            m = _ry(y) @ _rx(x)
            if math.sin(elbow) > STRAIGHT_SIN:
                bend = m.T @ (f - math.cos(elbow) * u) / math.sin(elbow)
                z = math.atan2(bend[1], bend[0])
            else:
                z = prev["shoulder_z"]
            angles, excess = {}, 0.0
            for name, a in (("shoulder_y", y), ("shoulder_x", x), ("shoulder_z", z)):
                angles[name], over = _wrap_into(a, *rng[name])
                excess += over
            distance = sum((angles[n] - prev[n]) ** 2 for n in angles)
            if best is None or (excess, distance) < best[0]:
                best = ((round(excess, 6), distance), angles)
        angles = best[1]
        angles["elbow"] = float(np.clip(elbow, *rng["elbow"]))
        lower = _ry(angles["shoulder_y"]) @ _rx(angles["shoulder_x"]) @ _rz(angles["shoulder_z"]) @ _ry(-angles["elbow"])
        hl = lower.T @ h  # = Rx(wx) Ry(wy - tilt) (0, 0, -1) = (-sin(wy'), sin wx cos wy', -cos wx cos wy')
        wy = math.asin(float(np.clip(-hl[0], -1.0, 1.0)))
        angles["wrist_x"] = float(np.clip(math.atan2(hl[1], -hl[2]), *rng["wrist_x"]))
        angles["wrist_y"] = float(np.clip(wy + tip_tilt, *rng["wrist_y"]))
        for name, a in angles.items():
            qpos[t, col[name]] = a
        prev = {n: angles[n] for n in prev}


def _shoulder_branches(u: np.ndarray, prev_y: float) -> list[tuple[float, float]]:
    """The (flexion y, abduction x) pairs with Ry(y) Rx(x) (0, 0, -1) = u: u = (−sin y cos x, sin x,
    −cos y cos x). Two branches (x and π − x); at the gimbal (cos x ≈ 0) y is the previous frame's."""
    x = math.asin(float(np.clip(u[1], -1.0, 1.0)))
    if abs(math.cos(x)) < GIMBAL_COS:
        v = _ry(prev_y).T @ u  # = (0, sin x, -cos x) for that y, up to the small residual
        return [(prev_y, math.atan2(v[1], -v[2]))]
    y = math.atan2(-u[0], -u[2])
    return [(y, x), (y + math.pi, math.pi - x)]


def _torso_rotations(model, qpos: np.ndarray) -> np.ndarray:
    """(T, 3, 3) world rotation of the torso body per frame."""
    data = mujoco.MjData(model)
    torso = model.body("torso").id
    out = np.empty((len(qpos), 3, 3))
    for t, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[t] = data.xmat[torso].reshape(3, 3)
    return out
