"""The motion library: clips in flat arrays for vectorised sampling, interpolation and AMP features.

Used by the environment (reference state initialisation, reference targets) and by the AMP expert
sampler (``sample_expert_pairs``); both get their features from :mod:`motions.features`.
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np
import torch

from motions.clip import Clip
from motions.dataset import DEFAULT_DATASET, load_dataset
from motions.features import KEY_KEYPOINTS, HumanoidState, amp_frame_features
from motions.humanoid import EMBODIMENTS, build_model, hinge_names
from motions.kinematics import full_body_qpos_names
from motions.mirror import mirror_clip


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation of (N, 4) unit quaternions at fractions (N,)."""
    dot = np.sum(a * b, axis=-1)
    b = np.where(dot[:, None] < 0, -b, b)
    dot = np.abs(dot)
    omega = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(omega)
    small = sin < 1e-6
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / np.where(small, 1.0, sin))
    wb = np.where(small, t, np.sin(t * omega) / np.where(small, 1.0, sin))
    out = wa[:, None] * a + wb[:, None] * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def clip_velocities(clip: Clip) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finite-difference velocities of a clip: root linear (T, 3) and angular (T, 3), both world
    frame, and hinge velocities (T, nq − 7)."""
    dt = 1.0 / clip.fps
    q = clip.qpos
    quat = q[:, 3:7].copy()
    flip = np.cumsum(np.r_[0, np.sum(quat[1:] * quat[:-1], axis=1) < 0]) % 2 == 1
    quat[flip] *= -1.0  # sign-continuous so the derivative is smooth
    dquat = np.gradient(quat, dt, axis=0)
    conj = quat * np.array([1.0, -1.0, -1.0, -1.0])
    ang = 2.0 * quat_multiply(dquat, conj)[:, 1:]
    return np.gradient(q[:, :3], dt, axis=0), ang, np.gradient(q[:, 7:], dt, axis=0)


class MotionLibrary:
    """Clips of one embodiment, stacked for batch sampling.

    Args:
        clips: the clips (full-body qpos, as in the clip format).
        embodiment: ``"upper_body"`` or ``"full_body"``: which hinges and key keypoints to expose.
        add_mirrors: also add every clip's mirror (for datasets that are not mirrored yet).
        segment_phase: :meth:`phase` is the segment-aligned phase (see there), not t / T_clip.
        hold_still_phase: :meth:`phase`'s clock stops through each clip's hold (see there).
    """

    def __init__(self, clips: Sequence[Clip], embodiment: str = "upper_body", add_mirrors: bool = False,
                 segment_phase: bool = False, hold_still_phase: bool = False):
        if embodiment not in EMBODIMENTS:
            raise ValueError(f"unknown embodiment {embodiment!r}; expected one of {EMBODIMENTS}")
        clips = list(clips)
        if not clips:
            raise ValueError("a motion library needs at least one clip")
        if add_mirrors:
            clips = clips + [mirror_clip(c) for c in clips]
        self.clips = clips
        self.embodiment = embodiment
        names = full_body_qpos_names()
        self.joint_names = hinge_names(build_model(embodiment))
        joint_cols = np.array([names.index(n) for n in self.joint_names])
        self.key_names = KEY_KEYPOINTS[embodiment]

        lengths = np.array([c.num_frames for c in clips])
        self.clip_start = np.r_[0, np.cumsum(lengths)[:-1]]
        self.clip_frames = lengths
        self.clip_fps = np.array([c.fps for c in clips], dtype=np.float64)
        self.clip_duration = (lengths - 1) / self.clip_fps
        self.targets = np.array([c.target for c in clips])
        self.hands = [c.hand for c in clips]
        self.segment_phase = segment_phase
        self.hold_still_phase = hold_still_phase
        if segment_phase and hold_still_phase:
            raise ValueError("segment_phase and hold_still_phase are alternatives: set one of the two")
        # (clips, 6) knot times, seconds: start, raise, hold start, hold end, back at rest, end
        bounds = np.array([c.phase_bounds for c in clips], dtype=np.float64) / self.clip_fps[:, None]
        self.phase_knots = np.column_stack([np.zeros(len(clips)), bounds, self.clip_duration])
        self.phase_knots = np.maximum.accumulate(np.minimum(self.phase_knots, self.clip_duration[:, None]), axis=1)
        canon = np.median(self.phase_knots / np.maximum(self.clip_duration, 1e-9)[:, None], axis=0)
        canon[0], canon[-1] = 0.0, 1.0
        self.phase_canon = np.maximum.accumulate(canon)
        """(6,) the phase each knot gets under ``segment_phase``: the clips' median t_k / T_clip."""

        root_pos, root_quat, lin, ang, jpos, jvel, keys = [], [], [], [], [], [], []
        for c in clips:
            v_lin, v_ang, v_joint = clip_velocities(c)
            root_pos.append(c.qpos[:, :3])
            root_quat.append(c.qpos[:, 3:7])
            lin.append(v_lin)
            ang.append(v_ang)
            jpos.append(c.qpos[:, joint_cols])
            jvel.append(v_joint[:, joint_cols - 7])
            keys.append(c.keypoints[:, [c.keypoint_names.index(k) for k in self.key_names]])
        cat = lambda xs: np.concatenate(xs, axis=0)  # noqa: E731
        self._root_pos, self._root_quat = cat(root_pos), cat(root_quat)
        self._lin_vel, self._ang_vel = cat(lin), cat(ang)
        self._joint_pos, self._joint_vel = cat(jpos), cat(jvel)
        self._key_pos = cat(keys)

    @classmethod
    def from_dataset(cls, root: str | os.PathLike = DEFAULT_DATASET, split: str = "train",
                     embodiment: str = "upper_body", clip_indices: Sequence[int] | None = None) -> "MotionLibrary":
        """Load a dataset split (optionally a subset of its clips, e.g. one target cluster)."""
        clips = load_dataset(root).split(split)
        if clip_indices is not None:
            clips = [clips[i] for i in clip_indices]
        return cls(clips, embodiment)

    @property
    def num_clips(self) -> int:
        return len(self.clips)

    def sample_clips(self, n: int, rng: np.random.Generator, weights: np.ndarray | None = None) -> np.ndarray:
        """(n,) clip indices, uniform or by ``weights``."""
        p = None if weights is None else np.asarray(weights, dtype=np.float64) / np.sum(weights)
        return rng.choice(self.num_clips, size=n, p=p)

    def sample_times(self, clip_ids: np.ndarray, rng: np.random.Generator, end_margin: float = 0.0) -> np.ndarray:
        """(n,) times uniform in [0, duration − end_margin] of each clip, seconds."""
        span = np.maximum(self.clip_duration[clip_ids] - end_margin, 0.0)
        return rng.uniform(0.0, 1.0, size=len(clip_ids)) * span

    def phase(self, clip_ids: np.ndarray, times: np.ndarray) -> np.ndarray:
        """(n,) phase in [0, 1] of clips at times (seconds): the normalised time t / T_clip, or with
        ``segment_phase`` the segment-aligned phase, piecewise linear in t through the clip's knots
        (raise, hold start, hold end, back at rest) which it maps to :attr:`phase_canon`.

        Why segments (ours): the clips' hold ends at t / T_clip 0.53–0.65 (5th–95th percentile, the
        shipped dataset), so at one normalised time some clips hold and some retract, and a policy
        that sees t / T_clip alone cannot know when its clip's hold ends. Under the aligned phase a
        value names one stage of the gesture in every clip, as the foot-contact phase of PFNN does.

        With ``hold_still_phase`` the clock stops while the clip holds: (t − h) / (T_clip − H), H the
        hold's length and h = clamp(t − hold start, 0, H) the part of it behind t.
        """
        clip_ids = np.asarray(clip_ids)
        times = np.asarray(times, dtype=np.float64)
        if self.hold_still_phase:
            knots = self.phase_knots[clip_ids]
            held = knots[:, 3] - knots[:, 2]  # hold end − hold start
            behind = np.clip(times - knots[:, 2], 0.0, held)
            return np.clip((times - behind) / np.maximum(self.clip_duration[clip_ids] - held, 1e-9), 0.0, 1.0)
        if not self.segment_phase:
            return np.clip(times / self.clip_duration[clip_ids], 0.0, 1.0)
        knots = self.phase_knots[clip_ids]
        seg = np.minimum((times[:, None] >= knots[:, 1:]).sum(axis=1), knots.shape[1] - 2)
        rows = np.arange(len(times))
        t0, t1 = knots[rows, seg], knots[rows, seg + 1]
        frac = np.clip((times - t0) / np.maximum(t1 - t0, 1e-9), 0.0, 1.0)
        c = self.phase_canon
        return c[seg] + (c[seg + 1] - c[seg]) * frac

    def _frames(self, clip_ids: np.ndarray, times: np.ndarray):
        clip_ids = np.asarray(clip_ids)
        f = np.clip(np.asarray(times, dtype=np.float64), 0.0, self.clip_duration[clip_ids]) * self.clip_fps[clip_ids]
        i0 = np.minimum(np.floor(f).astype(np.int64), self.clip_frames[clip_ids] - 1)
        i1 = np.minimum(i0 + 1, self.clip_frames[clip_ids] - 1)
        alpha = f - i0
        base = self.clip_start[clip_ids]
        return base + i0, base + i1, alpha

    def state(self, clip_ids: np.ndarray, times: np.ndarray) -> HumanoidState:
        """Interpolated states (numpy, float64) of clips at times (seconds); times are clamped."""
        a, b, w = self._frames(clip_ids, times)
        lerp = lambda x: x[a] + (x[b] - x[a]) * w.reshape((-1,) + (1,) * (x.ndim - 1))  # noqa: E731
        return HumanoidState(
            root_pos=lerp(self._root_pos),
            root_quat=quat_slerp(self._root_quat[a], self._root_quat[b], w),
            root_lin_vel=lerp(self._lin_vel),
            root_ang_vel=lerp(self._ang_vel),
            joint_pos=lerp(self._joint_pos),
            joint_vel=lerp(self._joint_vel),
            key_pos=lerp(self._key_pos),
        )

    def key_velocity(self, clip_ids: np.ndarray, times: np.ndarray) -> np.ndarray:
        """(n, K, 3) velocities of the key keypoints (:attr:`key_names`) at times (seconds): the
        forward difference over the clip frame that holds each time, m/s (0 on a clip's last frame)."""
        a, b, _ = self._frames(clip_ids, times)
        return (self._key_pos[b] - self._key_pos[a]) * self.clip_fps[np.asarray(clip_ids)][:, None, None]

    def joint_state(self, clip_ids: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, D) interpolated hinge angles and velocities: the part of :meth:`state` a reset of a
        welded-root character needs (cheaper)."""
        a, b, w = self._frames(clip_ids, times)
        w = w[:, None]
        return (self._joint_pos[a] + (self._joint_pos[b] - self._joint_pos[a]) * w,
                self._joint_vel[a] + (self._joint_vel[b] - self._joint_vel[a]) * w)

    def window_features(self, clip_ids: np.ndarray, first: np.ndarray, dt: float, frames: int) -> np.ndarray:
        """(n, frames · F) float32 AMP features of each clip at ``first, first + dt, …, first +
        (frames − 1)·dt`` (seconds; times clamped to the clip, so a window reaching before its start
        repeats the first frame), oldest first. Two frames are :func:`amp_pair_features`' pair."""
        clip_ids = np.asarray(clip_ids)
        n = len(clip_ids)
        times = np.asarray(first, dtype=np.float64)[:, None] + dt * np.arange(frames)[None, :]
        feats = amp_frame_features(self.state(np.repeat(clip_ids, frames), times.reshape(-1)))
        return feats.reshape(n, frames * feats.shape[1])

    def sample_expert_pairs(self, n: int, dt: float, rng: np.random.Generator, device: str | torch.device = "cpu",
                            clip_ids: np.ndarray | None = None, steps: int = 2) -> tuple[torch.Tensor, torch.Tensor]:
        """Expert transitions for the discriminator.

        Args:
            n: number of pairs.
            dt: time between the two frames, seconds (the control step).
            rng: random generator.
            device: torch device of the result.
            clip_ids: (n,) clips to take them from (default: drawn as :meth:`sample_clips` draws).
            steps: frames per sample: 2, the pair (s_t, s_t+1); K > 2, the window s_t−K+2 … s_t+1
                (frames before a clip's start repeat its first, as the env's history at a reset
                does). s_t is drawn as for a pair.

        Returns:
            features (n, steps · F) float32 (:meth:`window_features`), and the phase of s_t (n,)
            float32.
        """
        if clip_ids is None:
            clip_ids = self.sample_clips(n, rng)
        t = self.sample_times(clip_ids, rng, end_margin=dt)
        feats = torch.from_numpy(self.window_features(clip_ids, t - (steps - 2) * dt, dt, steps)).to(device)
        phase = torch.as_tensor(self.phase(clip_ids, t), dtype=torch.float32, device=device)
        return feats, phase
