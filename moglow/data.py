"""MoGlow's data, as the paper prepared it: the mirrored training clips at 20 fps, 6 s windows, 0.5 s step.

**Pose** = the humanoid's 18 upper-body hinge angles (rad), standardised with the training mean and
standard deviation. Our clips move only these joints (the root and the legs are constant), so joint
angles reconstruct every keypoint exactly through forward kinematics, and the generated motion can
be rendered and played on the humanoid (``qpos``).

**Control** (4 per frame) = the target in the character (pelvis) frame, z-scored, and the pointing
indicator: +1 from the clip's ``raise_start`` to its ``end`` (the hand back at rest), −1 while idle.

**Windows.** Our clips are 3.5–5.8 s, shorter than the paper's 6 s window, so each clip is padded
with its own idle pose: ``lead_pad_s`` of its first frame before it and its last frame after it, to
``padded_s`` in total; 6 s windows with a 0.5 s step then give (8 − 6) / 0.5 + 1 = 5 windows a clip.

**Synthesis control** for a target: idle for the training clips' median lead (the pad plus the clip's
own idle before the raise), the indicator on for their median gesture span, then ``tail_s`` idle.
The history starts at the mean first pose of the training clips.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from motions.clip import Clip
from motions.features import quat_to_matrix
from motions.humanoid import build_model, hinge_names
from motions.kinematics import full_body_qpos_names

FPS = 20.0
"""The paper's MoGlow frame rate."""


@dataclasses.dataclass
class WindowSpec:
    """How clips become training windows (paper: 20 fps, 6 s, 0.5 s step)."""

    fps: float = FPS
    """Frame rate the clips are resampled to."""
    window_s: float = 6.0
    """Length of a training window."""
    step_s: float = 0.5
    """Stride between consecutive windows of a clip."""
    lead_pad_s: float = 1.0
    """Idle (the clip's first pose) prepended to every clip, so that windows see the start from rest."""
    padded_s: float = 8.0
    """Length every clip is padded to (its last pose after it): (8 − 6) / 0.5 + 1 = 5 windows a clip."""
    tail_s: float = 1.0
    """Idle after the gesture when synthesising."""

    def __post_init__(self):
        if self.fps <= 0 or self.window_s <= 0 or self.step_s <= 0 or self.lead_pad_s < 0 or self.tail_s < 0:
            raise ValueError("WindowSpec: fps, window_s and step_s must be positive, lead_pad_s and tail_s ≥ 0")
        if self.padded_s < self.window_s:
            raise ValueError(f"WindowSpec.padded_s ({self.padded_s}) must be ≥ window_s ({self.window_s})")


def pose_columns() -> list[int]:
    """Columns of the clip format's qpos that form the pose (the upper-body hinges)."""
    names = full_body_qpos_names()
    return [names.index(n) for n in hinge_names(build_model("upper_body"))]


def resample(values: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """(T, ...) → frames at ``fps_out`` over the same duration (linear interpolation)."""
    t_in = np.arange(len(values)) / fps_in
    t_out = np.arange(0.0, t_in[-1] + 1e-9, 1.0 / fps_out)
    flat = values.reshape(len(values), -1)
    out = np.stack([np.interp(t_out, t_in, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((len(t_out),) + values.shape[1:])


def to_character_frame(root_qpos: np.ndarray, points: np.ndarray) -> np.ndarray:
    """World points (..., 3) → the pelvis frame of a full-body qpos (root position, quaternion w x y z)."""
    q = np.asarray(root_qpos, dtype=np.float64)
    rot = quat_to_matrix(q[3:7] / np.linalg.norm(q[3:7]))
    return (np.asarray(points, dtype=np.float64) - q[:3]) @ rot


def character_frame_target(clip: Clip) -> np.ndarray:
    """The clip's target in its pelvis frame at the first frame."""
    return to_character_frame(clip.qpos[0], clip.target)


@dataclasses.dataclass
class Standardizer:
    """Per-feature mean and standard deviation of the training set."""

    mean: np.ndarray
    std: np.ndarray

    def apply(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) / self.std

    def invert(self, x: np.ndarray) -> np.ndarray:
        return x * self.std + self.mean

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Standardizer":
        return cls(np.asarray(d["mean"], dtype=np.float64), np.asarray(d["std"], dtype=np.float64))

    @classmethod
    def fit(cls, x: np.ndarray) -> "Standardizer":
        flat = x.reshape(-1, x.shape[-1])
        return cls(flat.mean(0), np.maximum(flat.std(0), 1e-3))


def clip_sequence(clip: Clip, spec: WindowSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One clip at ``spec.fps``, padded: (poses (N, 18) rad, target (3,) character frame, indicator (N,))."""
    poses = resample(np.asarray(clip.qpos, dtype=np.float64)[:, pose_columns()], clip.fps, spec.fps)
    t = np.arange(len(poses)) / spec.fps
    raise_s, end_s = clip.phase_bounds[0] / clip.fps, clip.phase_bounds[3] / clip.fps
    indicator = np.where((t >= raise_s) & (t < end_s), 1.0, -1.0)
    lead = int(round(spec.lead_pad_s * spec.fps))
    total = max(int(round(spec.padded_s * spec.fps)), lead + len(poses))
    tail = total - lead - len(poses)
    poses = np.concatenate([np.repeat(poses[:1], lead, 0), poses, np.repeat(poses[-1:], tail, 0)])
    indicator = np.concatenate([-np.ones(lead), indicator, -np.ones(tail)])
    return poses, character_frame_target(clip), indicator


@dataclasses.dataclass(frozen=True)
class MoGlowMeta:
    """The data facts a trained model is synthesised with (stored in its checkpoint, as JSON types)."""

    pose_scaler: Standardizer
    target_scaler: Standardizer
    spec: WindowSpec
    lead_s: float
    """Median idle before the raise, seconds: when the synthesis control turns the indicator on."""
    span_s: float
    """Median raise-start → rest span, seconds: how long the indicator stays on."""
    init_pose: np.ndarray
    """(D,) the mean first pose, rad (the synthesis history)."""
    template_qpos: np.ndarray
    """(37,) a clip's first qpos: root and legs for the generated poses."""

    def to_dict(self) -> dict:
        return {"pose_scaler": self.pose_scaler.to_dict(), "target_scaler": self.target_scaler.to_dict(),
                "spec": dataclasses.asdict(self.spec), "lead_s": float(self.lead_s), "span_s": float(self.span_s),
                "init_pose": np.asarray(self.init_pose).tolist(), "template_qpos": np.asarray(self.template_qpos).tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "MoGlowMeta":
        missing = sorted({"pose_scaler", "target_scaler", "spec", "lead_s", "span_s", "init_pose", "template_qpos"}
                         - set(d))
        if missing:
            raise ValueError(f"MoGlow checkpoint metadata lacks {', '.join(missing)}")
        return cls(Standardizer.from_dict(d["pose_scaler"]), Standardizer.from_dict(d["target_scaler"]),
                   WindowSpec(**d["spec"]), float(d["lead_s"]), float(d["span_s"]),
                   np.asarray(d["init_pose"], dtype=np.float64), np.asarray(d["template_qpos"], dtype=np.float64))


@dataclasses.dataclass
class MoGlowData:
    """Standardised training (or validation) windows and everything synthesis needs."""

    poses: np.ndarray
    """(W, N, D) standardised poses."""
    controls: np.ndarray
    """(W, N, 4) standardised controls."""
    meta: MoGlowMeta
    """The scalers, window spec, timing and template these windows were made with (the checkpoint's)."""


def windows(sequences: list[tuple[np.ndarray, np.ndarray, np.ndarray]], spec: WindowSpec):
    """(poses (W, N, D) rad, targets (W, 3), indicator (W, N)) of every 6 s window of every sequence."""
    n = int(round(spec.window_s * spec.fps))
    step = int(round(spec.step_s * spec.fps))
    poses, targets, inds = [], [], []
    for p, target, ind in sequences:
        for start in range(0, len(p) - n + 1, step):
            poses.append(p[start:start + n])
            targets.append(target)
            inds.append(ind[start:start + n])
    return np.array(poses), np.array(targets), np.array(inds)


def build_data(train: list[Clip], spec: WindowSpec | None = None) -> MoGlowData:
    """Windows of the training clips, with scalers fitted on them."""
    spec = spec or WindowSpec()
    if not train:
        raise ValueError("MoGlow needs at least one training clip")
    seqs = [clip_sequence(c, spec) for c in train]
    poses, targets, inds = windows(seqs, spec)
    pose_scaler = Standardizer.fit(poses)
    target_scaler = Standardizer.fit(targets)
    lead = np.median([spec.lead_pad_s + c.phase_bounds[0] / c.fps for c in train])
    span = np.median([(c.phase_bounds[3] - c.phase_bounds[0]) / c.fps for c in train])
    meta = MoGlowMeta(pose_scaler, target_scaler, spec, float(lead), float(span),
                      np.mean([s[0][0] for s in seqs], axis=0), np.asarray(train[0].qpos[0], dtype=np.float64))
    return MoGlowData(*standardise(meta, poses, targets, inds), meta)


def standardise(meta: MoGlowMeta, poses: np.ndarray, targets: np.ndarray, inds: np.ndarray):
    """Raw windows → the model's (poses, controls), float32, with ``meta``'s scalers."""
    n = poses.shape[1]
    ctrl = np.concatenate([np.repeat(meta.target_scaler.apply(targets)[:, None], n, 1), inds[..., None]], axis=-1)
    return meta.pose_scaler.apply(poses).astype(np.float32), ctrl.astype(np.float32)


def validation_windows(data: MoGlowData, clips: list[Clip]) -> tuple[np.ndarray, np.ndarray]:
    """Held-out clips as standardised windows with the training scalers."""
    spec = data.meta.spec
    poses, targets, inds = windows([clip_sequence(c, spec) for c in clips], spec)
    return standardise(data.meta, poses, targets, inds)


def synthesis_controls(meta: MoGlowMeta, targets_character: np.ndarray) -> tuple[np.ndarray, int, int]:
    """(B, N, 4) standardised controls for gestures at the given character-frame targets: idle,
    the indicator on for the median span, ``tail_s`` idle; plus the frames the indicator turns on/off."""
    spec = meta.spec
    on = int(round(meta.lead_s * spec.fps))
    off = on + int(round(meta.span_s * spec.fps))
    n = off + int(round(spec.tail_s * spec.fps))
    t = meta.target_scaler.apply(np.atleast_2d(targets_character))
    ind = -np.ones(n)
    ind[on:off] = 1.0
    ctrl = np.concatenate([np.repeat(t[:, None], n, 1), np.broadcast_to(ind[None, :, None], (len(t), n, 1))], -1)
    return ctrl.astype(np.float32), on, off


def poses_to_qpos(meta: MoGlowMeta, poses_std: np.ndarray) -> np.ndarray:
    """(B, N, D) standardised poses → (B, N, 37) full-body qpos (root and legs from the template)."""
    poses = meta.pose_scaler.invert(np.asarray(poses_std, dtype=np.float64))
    qpos = np.broadcast_to(meta.template_qpos, poses.shape[:2] + (len(meta.template_qpos),)).copy()
    model = build_model("upper_body")
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]  # upper-body hinges, in pose order
    qpos[..., pose_columns()] = np.clip(poses, lo, hi)
    return qpos
