"""BVH reading and retargeting of real pointing mocap onto our humanoid, in the clip format.

Reading: the standard BVH grammar (HIERARCHY with ROOT/JOINT/End Site, OFFSET, CHANNELS; MOTION with
Frames and Frame Time); rotation channels compose in the order listed (intrinsic), positions add to
the offset. Retargeting (``retarget_bvh``):

1. world joint positions by BVH forward kinematics, converted to our axes (z up, facing +x, left +y)
   from the file's up axis and the facing of its first frame, and to metres (``scale``);
2. the body by IK to a *direction-preserving* goal skeleton (each keypoint at its parent plus our
   segment length along the file's segment direction, whatever the actor's proportions), the arms
   in closed form from the file's upper-arm, forearm and hand directions, so the elbow angle and
   the pointing direction carry over exactly (:mod:`motions.retarget`).

Joint maps (YAML, keypoint → BVH joint; ``<joint>/end`` names the joint's End Site) ship for Motive
and CMU naming (``motions/bvh_maps``); the importer picks the one that fits or takes ``map_path``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from motions.clip import Clip
from motions.humanoid import keypoint_names
from motions.retarget import solve_retarget
from motions.kinematics import axis_rotations, farthest_travelling_hand, full_body_kinematics, full_body_qpos_names
from motions.skeleton import REQUIRED_ROLES, BVHError  # noqa: F401  (BVHError re-exported: motions.bvh.BVHError)

MAP_DIR = Path(__file__).resolve().parent / "bvh_maps"
MAX_BVH_VALUE = 1e6
"""Largest |value| a MOTION channel may hold (positions in file units, rotations in degrees)."""


@dataclasses.dataclass
class BVHJoint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str]
    end_offset: np.ndarray | None = None


@dataclasses.dataclass
class BVH:
    joints: list[BVHJoint]
    frame_time: float
    motion: np.ndarray
    """(T, total channels) raw channel values (degrees, file units)."""

    def joint_index(self, name: str) -> int:
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise KeyError(name)


class _Tokens:
    """The whitespace-separated words of a BVH file, read in order; running out is an error."""

    def __init__(self, text: str, where: str):
        self.words, self.pos, self.where = text.split(), 0, where

    def take(self) -> str:
        if self.pos >= len(self.words):
            raise BVHError(f"{self.where}: unexpected end of file")
        self.pos += 1
        return self.words[self.pos - 1]

    def expect(self, word: str) -> None:
        got = self.take()
        if got != word:
            raise BVHError(f"{self.where}: expected {word!r}, found {got!r}")

    def floats(self, n: int) -> np.ndarray:
        try:
            return np.array([float(self.take()) for _ in range(n)])
        except ValueError:
            raise BVHError(f"{self.where}: expected {n} numbers near token {self.pos}") from None


def _parse_joint(tok: _Tokens, joints: list, parent: int) -> None:
    """One joint (after ``ROOT``/``JOINT``) and, recursively, its children, appended to ``joints``."""
    name = tok.take()
    tok.expect("{")
    tok.expect("OFFSET")
    joint = BVHJoint(name, parent, tok.floats(3), [])
    joints.append(joint)
    index = len(joints) - 1
    while True:
        word = tok.take()
        if word == "CHANNELS":
            n = int(tok.take())
            joint.channels = [tok.take() for _ in range(n)]
        elif word == "JOINT":
            _parse_joint(tok, joints, index)
        elif word == "End":
            tok.expect("Site")
            tok.expect("{")
            tok.expect("OFFSET")
            joint.end_offset = tok.floats(3)
            tok.expect("}")
        elif word == "}":
            return
        else:
            raise BVHError(f"{tok.where}: unexpected {word!r} in joint {name!r}")


def _parse_motion(tok: _Tokens, joints: list) -> tuple[float, np.ndarray]:
    """(frame time, (frames, channels) values) of the MOTION section, every value checked."""
    where = tok.where
    tok.expect("MOTION")
    tok.expect("Frames:")
    try:
        num_frames = int(tok.take())
        tok.expect("Frame")
        tok.expect("Time:")
        frame_time = float(tok.take())
    except ValueError:
        raise BVHError(f"{where}: MOTION needs 'Frames: N' and 'Frame Time: SECONDS'") from None
    width = sum(len(j.channels) for j in joints)
    values = tok.words[tok.pos:]
    if len(values) != num_frames * width:
        raise BVHError(f"{where}: MOTION has {len(values)} numbers, expected Frames {num_frames} × "
                       f"{width} channels = {num_frames * width}")
    if num_frames < 2 or not frame_time > 0:
        raise BVHError(f"{where}: need at least 2 frames and a positive Frame Time")
    for j in joints:
        bad = [c for c in j.channels if c not in
               ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")]
        if bad:
            raise BVHError(f"{where}: joint {j.name!r} has unknown channel(s) {bad}")
    try:
        motion = np.array([float(v) for v in values], dtype=np.float64).reshape(num_frames, width)
    except ValueError:
        bad = next(v for v in values if not _is_number(v))
        raise BVHError(f"{where}: MOTION value {bad!r} is not a number") from None
    finite = np.isfinite(motion)
    if not finite.all() or np.abs(motion).max() > MAX_BVH_VALUE:
        frame, channel = np.argwhere(~finite | (np.abs(np.where(finite, motion, 0.0)) > MAX_BVH_VALUE))[0]
        raise BVHError(f"{where}: MOTION frame {frame}, channel {channel}: {motion[frame, channel]!r} is not a finite "
                       f"value within ±{MAX_BVH_VALUE:g} (file units or degrees)")
    return frame_time, motion


def parse_bvh(text: str, where: str = "BVH") -> BVH:
    """Parse BVH text; raises :class:`BVHError` saying what is malformed."""
    tok = _Tokens(text, where)
    tok.expect("HIERARCHY")
    joints: list[BVHJoint] = []
    tok.expect("ROOT")
    _parse_joint(tok, joints, -1)
    frame_time, motion = _parse_motion(tok, joints)
    return BVH(joints, frame_time, motion)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def bvh_positions(bvh: BVH) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """World positions per frame of every joint and every End Site (file axes and units), (T, 3)."""
    T = bvh.motion.shape[0]
    col = 0
    rotations: list[np.ndarray] = []
    positions: list[np.ndarray] = []
    joints, ends = {}, {}
    for j in bvh.joints:
        local_t = np.tile(j.offset, (T, 1))
        local_r = np.tile(np.eye(3), (T, 1, 1))
        for ch in j.channels:
            values = bvh.motion[:, col]
            col += 1
            if ch.endswith("position"):
                local_t[:, "XYZ".index(ch[0])] += values
            else:
                local_r = local_r @ axis_rotations(ch[0], np.radians(values))
        if j.parent < 0:
            rot, p = local_r, local_t
        else:
            parent_r, parent_p = rotations[j.parent], positions[j.parent]
            rot = parent_r @ local_r
            p = parent_p + np.einsum("tij,tj->ti", parent_r, local_t)
        rotations.append(rot)
        positions.append(p)
        joints[j.name] = p
        if j.end_offset is not None:
            ends[j.name] = p + rot @ j.end_offset
    return joints, ends


def rest_keypoints(bvh: BVH, joint_map: dict[str, tuple[str, bool]]) -> dict[str, np.ndarray]:
    """Each mapped keypoint's position (3,) in the file's rest pose (every channel zero), file axes."""
    rest = dataclasses.replace(bvh, motion=np.zeros((1, bvh.motion.shape[1])))
    joints, ends = bvh_positions(rest)
    return {k: (ends if end else joints)[name][0] for k, (name, end) in joint_map.items()}


def _normalise_name(name: str) -> str:
    """Drop a Motive asset prefix ("Skeleton_Hip", "Actor:Hip") for matching."""
    return re.split(r"[:|]", name)[-1].split("_", 1)[-1] if re.search(r"[:_|]", name) else name


def load_joint_map(path: str | os.PathLike) -> dict[str, str]:
    """A joint map YAML: {keypoint: BVH joint name or '<joint>/end'}."""
    data = yaml.safe_load(Path(path).read_text())
    if not isinstance(data, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in data.items()):
        raise BVHError(f"{path}: a joint map is a YAML mapping of keypoint name → BVH joint name")
    unknown = sorted(set(data) - set(keypoint_names("full_body")))
    if unknown:
        raise BVHError(f"{path}: unknown keypoint(s) {unknown}; valid: {list(keypoint_names('full_body'))}")
    return data


def resolve_joint_map(bvh: BVH, joint_map: dict[str, str] | None, where: str) -> dict[str, tuple[str, bool]]:
    """Match a map to the file: {keypoint: (BVH joint, is End Site)}. Without one, the joints are told
    by their names and the hierarchy (motions.skeleton); the shipped maps are the fallback."""
    names = {_normalise_name(j.name): j.name for j in bvh.joints}
    with_end = {_normalise_name(j.name) for j in bvh.joints if j.end_offset is not None}
    detection_error = None
    if joint_map is None:  # tell the joints by their names and the hierarchy first: a shipped map can
        from motions.skeleton import detect_joint_map  # "fit" a rig it was not made for (CMU's Spine1
        # is the middle of HumanIK's spine, not where its arms meet)
        try:
            detected, _ = detect_joint_map(bvh, where)
            return {k: ((v[:-4], True) if v.endswith("/end") else (v, False)) for k, v in detected.items()}
        except BVHError as e:
            detection_error = str(e)
    candidates = [("--map", joint_map)] if joint_map is not None else \
        [(p.stem, load_joint_map(p)) for p in sorted(MAP_DIR.glob("*.yaml"))]
    report = []
    for label, m in candidates:
        resolved, missing = {}, []
        for key, joint in m.items():
            base, end = (joint[:-4], True) if joint.endswith("/end") else (joint, False)
            base = _normalise_name(base)
            if base in names and (not end or base in with_end):
                resolved[key] = (names[base], end)
            else:
                missing.append(f"{key}←{joint}")
        lacking_roles = [r for r in REQUIRED_ROLES if r not in resolved]
        if not lacking_roles:
            return resolved
        report.append(f"{label}: missing {', '.join(missing)}")
    if detection_error is not None:
        raise BVHError(f"{detection_error} (shipped maps: " + "; ".join(report) + ")")
    raise BVHError(f"{where}: no joint map fits this skeleton (joints: {sorted(names.values())}). "
                   f"Required keypoints {list(REQUIRED_ROLES)}; " + "; ".join(report) +
                   ". Pass --map MAP.yaml with keypoint: joint lines.")


def _to_our_axes(points: dict[str, np.ndarray], up: str) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) and origin (3,) taking file coordinates to ours, from the first frame."""
    up_vec = np.eye(3)["xyz".index(up)]
    left = points["left_shoulder"][0] - points["right_shoulder"][0]
    left = left - (left @ up_vec) * up_vec
    if np.linalg.norm(left) < 1e-9:
        raise BVHError("cannot tell the facing: the shoulders are vertically aligned in frame 0")
    left /= np.linalg.norm(left)
    forward = np.cross(left, up_vec)
    rotation = np.stack([forward, left, up_vec])  # rows: our x, y, z in file coordinates
    origin = points["pelvis"][0] - (points["pelvis"][0] @ up_vec) * up_vec
    return rotation, origin


def _plan(path: Path, map_path, up: str, scale: float | None):
    """Parse, tell the joints and read the up axis and units: (bvh, joint map, keypoint positions,
    joint positions, up, scale, why up/scale were chosen or None)."""
    bvh = parse_bvh(path.read_text(errors="replace"), str(path))
    joint_map = resolve_joint_map(bvh, load_joint_map(map_path) if map_path else None, str(path))
    joints, ends = bvh_positions(bvh)
    points = {k: (ends if end else joints)[name] for k, (name, end) in joint_map.items()}
    detected = None
    if up == "auto" or scale is None:
        from motions.skeleton import detect_up_and_scale

        frame0 = {"head": points["head"][0], "pelvis": points["pelvis"][0], **{n: p[0] for n, p in joints.items()}}
        auto_up, auto_scale, detected = detect_up_and_scale(frame0)
        up = auto_up if up == "auto" else up
        scale = auto_scale if scale is None else scale
    return bvh, joint_map, points, joints, up, scale, detected


def import_plan(path: str | os.PathLike, map_path: str | os.PathLike | None = None, up: str = "auto",
                scale: float | None = None) -> dict:
    """What :func:`retarget_bvh` would use, without retargeting (``import-bvh --dry-run``): the joint
    map, the up axis, the scale and why."""
    path = Path(path)
    if not path.is_file():
        raise BVHError(f"{path}: no such file")
    bvh, joint_map, _, _, up, scale, detected = _plan(path, map_path, up, scale)
    return _plan_summary(bvh, joint_map, up, scale, detected)


def _plan_summary(bvh, joint_map: dict, up: str, scale: float, detected: str) -> dict:
    return {"joint_map": {k: v[0] + ("/end" if v[1] else "") for k, v in joint_map.items()}, "up": up,
            "scale": scale, "detected": detected, "frames": len(bvh.motion), "fps": 1.0 / bvh.frame_time}


def retarget_bvh(
    path: str | os.PathLike,
    target: np.ndarray,
    hand: str | None = None,
    map_path: str | os.PathLike | None = None,
    up: str = "auto",
    scale: float | None = None,
    iterations_per_frame: int = 20,
    solve_fps: float = 30.0,
    progress: Callable[[int, int], None] | None = None,
    on_plan: Callable[[dict], None] | None = None,
) -> Clip:
    """Import a BVH pointing clip.

    Args:
        path: the BVH file.
        target: (3,) the pointing target in the file's coordinates and units.
        hand: the pointing hand; inferred (the wrist that travels farther) when None.
        map_path: a joint-map YAML; by default the shipped Motive and CMU maps are tried, then the
            joints are told by their names and the hierarchy (motions.skeleton.detect_joint_map).
        up: the file's up axis, ``"y"`` (Motive, most BVH), ``"z"``, or ``"auto"`` (the axis along
            which the head is above the pelvis in frame 0; motions.skeleton.detect_up_and_scale).
        scale: file units → metres; by default from the head's height in frame 0 (m, cm, in or mm).
        iterations_per_frame: IK iterations per solved body frame (warm-started).
        solve_fps: the rate the body IK runs at, interpolated in between; the arms are solved in
            closed form at every frame (motions.retarget).
        progress: called with (frames done, total) while retargeting.
        on_plan: called with :func:`import_plan`'s dict once the file is parsed, before the slow
            part (the file is read once).
    """
    path = Path(path)
    if not path.is_file():
        raise BVHError(f"{path}: no such file")
    if up not in ("y", "z", "auto"):
        raise BVHError(f"up must be 'y', 'z' or 'auto', got {up!r}")
    if scale is not None and not (math.isfinite(scale) and 0.0 < scale <= 10.0):
        raise BVHError(f"--scale (file units → metres) must be in (0, 10], got {scale!r}")
    target = np.asarray(target, dtype=np.float64)
    if target.shape != (3,) or not np.isfinite(target).all():
        raise BVHError(f"the target must be 3 finite numbers, got {target.tolist()}")
    bvh, joint_map, points, joints, up, scale, detected = _plan(path, map_path, up, scale)
    if on_plan is not None:
        on_plan(_plan_summary(bvh, joint_map, up, scale, detected))
    rotation, origin = _to_our_axes(points, up)
    convert = lambda p: (np.asarray(p) - origin) @ rotation.T * scale  # noqa: E731
    points = {k: convert(v) for k, v in points.items()}
    rest = {k: v @ rotation.T for k, v in rest_keypoints(bvh, joint_map).items()}  # the file's rest pose, our axes (directions only)
    target_ours = convert(np.asarray(target, dtype=np.float64))

    if hand is None:
        hand = farthest_travelling_hand({s: points[f"{s}_wrist"] for s in ("right", "left")})
    if hand not in ("right", "left"):
        raise BVHError(f"hand must be 'right' or 'left', got {hand!r}")

    qpos = solve_retarget(points, rest, 1.0 / bvh.frame_time, iterations_per_frame, solve_fps, progress)
    fk = full_body_kinematics()
    keypoints = fk.keypoints(qpos)
    wrist = keypoints[:, fk.keypoint_names.index(f"{hand}_wrist")]
    params = {
        "importer": "bvh-direction-retarget-2",
        "file": path.name, "joint_map": {k: v[0] + ("/end" if v[1] else "") for k, v in joint_map.items()},
        "up": up, "scale": scale, "detected": detected, "target_file_coordinates": [float(v) for v in target],
        "iterations_per_frame": iterations_per_frame, "solve_fps": solve_fps,
    }
    return Clip(
        fps=1.0 / bvh.frame_time, qpos=qpos.astype(np.float32).astype(np.float64),
        qpos_names=full_body_qpos_names(), keypoints=keypoints, keypoint_names=fk.keypoint_names,
        target=target_ours, hand=hand, phase_bounds=detect_phase_bounds(wrist), mirrored=False,
        source=f"bvh:{path.name}", params=params,
    )


def detect_phase_bounds(wrist: np.ndarray, low: float = 0.1, high: float = 0.9) -> np.ndarray:
    """[raise_start, hold_start, retract_start, end] from the wrist's displacement from frame 0.

    raise/end: first/last frame beyond ``low`` of the peak displacement; hold/retract: first/last
    frame beyond ``high`` of it (the paper parsed its recordings by displacement peaks too).
    """
    d = np.linalg.norm(wrist - wrist[0], axis=1)
    if d.max() <= 1e-6:
        return np.array([0, 0, len(d) - 1, len(d) - 1])
    above_low = np.flatnonzero(d > low * d.max())
    above_high = np.flatnonzero(d > high * d.max())
    return np.array([above_low[0], above_high[0], above_high[-1], above_low[-1]], dtype=np.int64)
