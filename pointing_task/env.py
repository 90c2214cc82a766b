"""The batched pointing environment: an ``rsl_rl.env.VecEnv`` over ``mujoco.batch`` (physics in C).

One episode is one pointing gesture (paper §Method): a reference clip is drawn from the task's
clips, the target is the clip's target plus a uniform offset in a 20 cm cube, the character starts in
the clip's pose (reference state initialisation) and the episode lasts the clip's duration plus a
margin. The env returns r_G = r_pt of the clip's pointing hand (optionally only during the clip's
hold); the style reward r_I comes from the discriminator in the algorithm, which mixes the two.

Observation groups (a ``TensorDict``): ``policy`` and ``critic`` (see :mod:`pointing_task.observations`)
and ``amp`` (φ(s_t), :func:`motions.features.amp_frame_features`). ``extras`` of :meth:`step` holds
``time_outs``, ``amp_obs`` = [φ(s_t), φ(s_t+1)] taken before any reset (``amp_steps`` > 2: the
window φ(s_t−K+2) … φ(s_t+1)), ``amp_phase`` (phase of s_t)
and ``log``. MuJoCo steps all environments in one call on its own threads; the policy's humanoid
state comes from sensors computed in that call, and the per-env bookkeeping runs in the compiled
loops of :mod:`pointing_task.kernels`: no Python loop over environments.
"""

from __future__ import annotations

import functools
import math
import typing
from pathlib import Path
from typing import NamedTuple

import mujoco
import mujoco.batch
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from motions.dataset import MANIFEST, load_dataset
from motions.features import KEY_KEYPOINTS, amp_feature_size, quat_to_matrix
from motions.humanoid import hinge_names
from motions.library import MotionLibrary
from motions.reward import R_PT_MAX, pointing_reward
from pointing_task import kernels
from pointing_task.actions import action_map
from pointing_task.clusters import load_clusters
from pointing_task.config import PointingEnvCfg, validate_targets
from pointing_task.handedness import data_hand, fit_switch_azimuth
from pointing_task.model import POLICY_SENSOR_OFFSET, ROOT_BODY, TARGET_BODY, build_model, humanoid_bodies
from pointing_task.observations import CRITIC_EXTRA, observation_layout
from pointing_task.symmetry import action_mirror, mirror_actions, observation_mirror


HOLD_SIGMA_MPS = 0.1
"""m/s: ``hold_still_weight``'s scale: an excess speed of this costs 63 % of the weight, one of 0.2
costs 98 %; bounded, so that a raise that runs into the clip's hold costs at most the weight per step."""


HOLD_SAG_SIGMA_M = 0.05
"""m: ``hold_sag_weight``'s scale: a sag of this beyond the clips' costs 63 % of the weight."""


def _pointing_wrist(clip) -> np.ndarray:
    """(T, 3) the clip's pointing wrist."""
    return clip.keypoints[:, list(clip.keypoint_names).index(f"{clip.hand}_wrist")]


def _hold_sag(clip) -> float:
    """The farthest the clip's pointing wrist falls back, within its hold, from the farthest it has
    been from its rest (its first frame) so far in the hold, m (``hold_sag_weight``)."""
    wrist = _pointing_wrist(clip)
    d = np.linalg.norm(wrist - wrist[0], axis=1)[int(clip.phase_bounds[1]):int(clip.phase_bounds[2]) + 1]
    return float(np.max(np.maximum.accumulate(d) - d)) if len(d) else 0.0


def _hold_fall(clip) -> float:
    """The farthest the clip's pointing wrist comes back toward its rest (its first frame), within its
    hold, from where it was when the hold started, m (``hold_fall_weight``)."""
    wrist = _pointing_wrist(clip)
    d = np.linalg.norm(wrist - wrist[0], axis=1)[int(clip.phase_bounds[1]):int(clip.phase_bounds[2]) + 1]
    return float(max(np.max(d[0] - d), 0.0)) if len(d) else 0.0


def _pace_table(clips) -> np.ndarray:
    """(clips, frames) ``pace_by_clip``'s warped clip time at each frame (−1 past a clip's end): over the
    raise, raise start + p·(hold start − raise start), p the clip's share of its way up (its wrist's
    farthest distance from rest so far, from the raise's start to the hold's); over the retraction,
    hold end + q·(rest − hold end), q its share of the way back (its wrist's closest to rest so far,
    from the hold's end to the rest); the frame's own time elsewhere."""
    table = np.full((len(clips), max(c.num_frames for c in clips)), -1.0)
    for k, c in enumerate(clips):
        wrist = _pointing_wrist(c)
        d = np.linalg.norm(wrist - wrist[0], axis=1)
        t = np.arange(c.num_frames) / c.fps
        tau = t.copy()
        rs, hs, he, re = (int(b) for b in c.phase_bounds)
        for a, b, share in ((rs, hs, np.maximum.accumulate(d[rs:hs + 1])),
                            (he, re, -np.minimum.accumulate(d[he:re + 1]))):
            span = share[-1] - share[0]
            if b > a and span > 1e-6:
                tau[a:b + 1] = t[a] + (share - share[0]) / span * (t[b] - t[a])
        table[k, :c.num_frames] = tau
    return table


def _control_rate_wrist(clip, control_hz: float) -> np.ndarray:
    """(T, 3) the clip's pointing wrist resampled at the control rate (linear interpolation)."""
    wrist = _pointing_wrist(clip)
    t = np.arange(len(wrist)) / clip.fps
    at = np.arange(0.0, t[-1] + 1e-9, 1.0 / control_hz)
    return np.stack([np.interp(at, t, wrist[:, k]) for k in range(3)], axis=1)


def _control_step_speed(clip, control_hz: float, part: str = "all") -> float:
    """The fastest the clip's pointing wrist moves over one control step (1/control_hz s), m/s:
    forward differences at the control rate (as the evaluation measures it). ``part``: ``"all"``;
    ``"hold"``, only the steps that start and end within the clip's hold (its ``phase_bounds[1]`` to
    ``[2]``); ``"after_hold"``, only those from the hold's end on (the way back and the rest after it)."""
    x = _control_rate_wrist(clip, control_hz)
    t = np.arange(len(x)) * (clip.fps / control_hz)  # the control-rate samples' clip frames
    if part == "hold":
        x = x[(t >= clip.phase_bounds[1]) & (t <= clip.phase_bounds[2])]
    elif part == "after_hold":
        x = x[t >= clip.phase_bounds[2]]
    return float(np.linalg.norm(np.diff(x, axis=0), axis=1).max() * control_hz) if len(x) > 1 else 0.0


def _free_wrist(clip) -> np.ndarray:
    """(T, 3) the clip's free (non-pointing) wrist."""
    free = "left" if clip.hand == "right" else "right"
    return clip.keypoints[:, list(clip.keypoint_names).index(f"{free}_wrist")]


def _free_arm_excursion(clip) -> float:
    """The farthest the clip's free wrist gets from where it is in the clip's first frame, m (as the
    evaluation's free-arm excursion measures a gesture)."""
    w = _free_wrist(clip)
    return float(np.linalg.norm(w - w[0], axis=1).max())


def _control_step_accel(clip, control_hz: float) -> float:
    """The largest change of the clip's pointing-wrist velocity over one control step, per second
    (m/s²): second differences at the control rate."""
    x = _control_rate_wrist(clip, control_hz)
    return float(np.linalg.norm(np.diff(x, 2, axis=0), axis=1).max() * control_hz ** 2) if len(x) > 2 else 0.0


def _manifest_mtime(root: str) -> int:
    return (Path(root) / MANIFEST).stat().st_mtime_ns if (Path(root) / MANIFEST).is_file() else 0


@functools.lru_cache(maxsize=4)
def _training_clips(root: str, mtime: int) -> tuple:
    """The training clips of a dataset, loaded once per process (and again if the manifest changes)."""
    return tuple(load_dataset(root).split("train"))


REGION_POOL = 20000
"""Half-cylinder points drawn for ``target_region_fraction``'s pool, before a cluster keeps its own."""
_BAD_WARNINGS = np.array([int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                         mujoco.mjtWarning.mjWARN_BADQACC)])


def dispatch_region_targets(cfg: PointingEnvCfg, train, rng: np.random.Generator) -> np.ndarray:
    """Targets uniform in a task's dispatch region: :data:`REGION_POOL` points of the training targets'
    half-cylinder (the paper's test sampler), of which a cluster task keeps those whose nearest training
    target is in its cluster, which is where evaluation sends its policy. ``train``: the training clips."""
    from pointing_task.evaluation.accuracy import cylinder_ranges, sample_cylinder

    all_targets = np.array([c.target for c in train], dtype=np.float64)
    points = sample_cylinder(REGION_POOL, cylinder_ranges(all_targets), rng)
    if cfg.cluster is not None:
        points = points[load_clusters(cfg.dataset).nearest_cluster(points, cfg.num_clusters) == cfg.cluster]
    if len(points) == 0:
        raise ValueError(f"cluster {cfg.cluster} of {cfg.num_clusters} has no dispatch region in the half-cylinder")
    return validate_targets(points)


class Transition(NamedTuple):
    """What one control step did, before any reset (numpy, one row per env)."""

    goal_reward: np.ndarray
    """(N,) r_G (0 outside the gate and for blown-up envs), with the rest reward, the aim bonus and
    minus the action-rate penalty where they are on."""
    angle_deg: np.ndarray
    """(N,) pointing angle ∠(V_HT, V_EH) of the clip's hand, degrees."""
    terminated: np.ndarray
    """(N,) bool: fell or blew up."""
    truncated: np.ndarray
    """(N,) bool: reached the episode length (and did not terminate)."""
    blown_up: np.ndarray
    """(N,) bool: the simulation became invalid (NaN, MuJoCo's instability reset, huge velocity)."""
    fallen: np.ndarray
    """(N,) bool: full_body pelvis below the fall height."""
    goal_active: np.ndarray
    """(N,) bool: r_G was paid at this step."""


class StepStats(typing.NamedTuple):
    """What ``kernels.evaluate_step`` returns about one control step of all envs."""

    mean_goal_reward: float
    """Mean r_G over the envs (before the action-rate penalty)."""
    blowups: float
    """Envs whose simulation blew up this step."""
    falls: float
    """Envs whose pelvis dropped below the fall height (full body)."""
    mean_angle_deg: float
    """Mean pointing angle over the envs whose r_G is gated on (NaN if none)."""


class PointingVecEnv(VecEnv):
    """Batched pointing task.

    Args:
        cfg: the task configuration (see :class:`pointing_task.config.PointingEnvCfg`).
        num_envs: number of simulations.
    """

    def __init__(self, cfg: PointingEnvCfg, num_envs: int):
        cfg.check()
        if num_envs < 1:
            raise ValueError(f"num_envs must be ≥ 1, got {num_envs}")
        self.cfg = cfg
        self.num_envs = int(num_envs)
        self.device = torch.device(cfg.device)
        self.step_dt = cfg.step_dt
        self._rng = np.random.default_rng(cfg.seed)

        train = self._init_clips(cfg)
        bodies, names = self._init_model(cfg, train)
        self._init_layout(cfg, bodies, names)
        self._init_buffers()
        self.reset()

    def _init_clips(self, cfg: PointingEnvCfg) -> list:
        """The task's clips, its hand switch, and the goal's clocks per clip; returns the training split."""
        train = _training_clips(str(Path(cfg.dataset).resolve()), _manifest_mtime(cfg.dataset))
        if cfg.cluster is None:
            indices = np.arange(len(train))
        else:
            indices = load_clusters(cfg.dataset).partition(cfg.num_clusters).clip_indices(cfg.cluster)
        self.clip_indices = indices
        """Indices (into the dataset's training split) of this task's clips."""
        clips = [train[i] for i in indices]
        if cfg.trim_lead_in:
            clips = [c.trimmed(cfg.lead_in_keep_s) for c in clips]
        self.library = MotionLibrary(clips, cfg.embodiment, segment_phase=cfg.segment_phase,
                                     hold_still_phase=cfg.hold_still_phase)
        self.lead_in_trimmed_s = np.array([c.params.get("trimmed_lead_in_frames", 0) / c.fps for c in clips])
        """(clips,) seconds of each task clip's lead-in that ``trim_lead_in`` dropped (0 without it)."""
        self.switch_azimuth_deg = fit_switch_azimuth(np.array([c.target for c in train]), [c.hand for c in train])
        """Where the dataset's pointing hand changes from right to left (degrees, :mod:`pointing_task.handedness`)."""
        half = cfg.target_box_m / 2
        for corner in (-half, half):
            validate_targets(self.library.targets + corner)
        self._region_targets, self._region_clips = self._dispatch_region(cfg, train)
        fps = self.library.clip_fps
        bounds = np.array([c.phase_bounds for c in self.library.clips], dtype=np.float64)
        # (raise_start, hold_start, hold_end) of each clip, seconds: the goal gate's clock
        self._hold = tuple(np.ascontiguousarray(bounds[:, k] / fps) for k in (0, 1, 2))
        self._gate = kernels.GATE_CODES[cfg.goal_gate]
        self._rest_end = np.ascontiguousarray(bounds[:, 3] / fps)
        self._rest_wrist = np.array([c.keypoints[0, list(c.keypoint_names).index(f"{c.hand}_wrist")]
                                     for c in self.library.clips], dtype=np.float64)
        # how far the clip's wrist is from its rest when its hold ends (rest_progress: the way back), ≥ 5 cm
        self._retract_from = np.array([max(0.05, float(np.linalg.norm(
            c.keypoints[c.phase_bounds[2], list(c.keypoint_names).index(f"{c.hand}_wrist")] - rest)))
            for c, rest in zip(self.library.clips, self._rest_wrist)])
        self._clip_right = np.array([h == "right" for h in self.library.hands])
        self._hand_sign = np.where(self._clip_right, 1.0, -1.0)
        self.wrist_speed_limit_mps = max(_control_step_speed(c, cfg.control_hz) for c in self.library.clips)
        """The fastest any of the task's clips moves its pointing wrist over one control step, m/s
        (``overspeed_weight``)."""
        self.wrist_accel_limit_mps2 = max(_control_step_accel(c, cfg.control_hz) for c in self.library.clips)
        """The largest change of velocity per second any of the task's clips shows in its pointing
        wrist at the control rate, m/s² (``overaccel_weight``)."""
        self.hold_speed_limit_mps = max(_control_step_speed(c, cfg.control_hz, "hold") for c in self.library.clips)
        """The fastest any of the task's clips moves its pointing wrist over one control step within
        its hold, m/s (``hold_still_weight``)."""
        self.retract_speed_limit_mps = max(_control_step_speed(c, cfg.control_hz, "after_hold")
                                           for c in self.library.clips)
        """The fastest any of the task's clips moves its pointing wrist over one control step after its
        hold, m/s (``retract_overspeed_weight``)."""
        self._pace = _pace_table(self.library.clips) if cfg.pace_by_clip else np.zeros((len(self.library.clips), 0))
        self.hold_sag_limit_m = max(_hold_sag(c) for c in self.library.clips)
        """The farthest any of the task's clips lets its pointing wrist fall back within its hold from
        its farthest reach from rest there, m (``hold_sag_weight``)."""
        self.hold_fall_limit_m = max(_hold_fall(c) for c in self.library.clips)
        """The farthest any of the task's clips lets its pointing wrist come back toward rest within its
        hold from where it was at the hold's start, m (``hold_fall_weight``)."""
        self.free_arm_limit_m = max(_free_arm_excursion(c) for c in self.library.clips)
        """The farthest any of the task's clips takes its free wrist from where it starts, m
        (``free_arm_weight``)."""
        self._free_rest = np.array([_free_wrist(c)[0] for c in self.library.clips], dtype=np.float64)
        self._wrist_key = np.array([self.library.key_names.index(f"{h}_wrist") for h in ("left", "right")])
        return train

    def _init_model(self, cfg: PointingEnvCfg, train: list) -> tuple:
        """The MuJoCo model, its batch and bound arrays, and the joint, actuator and site indices;
        returns (body names, hinge names)."""
        self.model = build_model(cfg.embodiment)
        m = self.model
        self.num_actions = m.nu
        self._batch = mujoco.batch.Batch(m, self.num_envs, nthread=cfg.nthread, persistent=True)
        b = self._batch
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._mocap, self._warmstart = b.bind("mocap_pos"), b.bind("qacc_warmstart")
        self._xmat, self._site_xpos, self._sensors = b.bind("xmat"), b.bind("site_xpos"), b.bind("sensordata")

        self._free_root = cfg.embodiment == "full_body"
        self._root_body = m.body(ROOT_BODY).id
        self._target_mocap = m.body_mocapid[m.body(TARGET_BODY).id]
        bodies = humanoid_bodies(cfg.embodiment)
        names = hinge_names(m)
        self._hinge_q = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
        self._hinge_v = np.array([m.jnt_dofadr[m.joint(n).id] for n in names])
        act_joint = m.actuator_trnid[:, 0]
        self._act_lo, self._act_hi = m.jnt_range[act_joint, 0], m.jnt_range[act_joint, 1]
        self._act_hinge = np.array([list(names).index(m.joint(j).name) for j in act_joint])
        self._act_offset, self._act_scale = action_map(m, cfg.action_offset, cfg.action_scale, train)
        site = lambda n: m.site(n).id  # noqa: E731
        self._elbow = np.array([site("left_elbow"), site("right_elbow")])
        self._wrist = np.array([site("left_wrist"), site("right_wrist")])
        self._key_sites = np.array([site(n) for n in KEY_KEYPOINTS[cfg.embodiment]])
        self._pelvis_rest = m.body_pos[self._root_body].copy()
        return bodies, names

    def _init_layout(self, cfg: PointingEnvCfg, bodies, names) -> None:
        """Observation and AMP feature sizes, and the episode length."""
        m = self.model
        layout = observation_layout(len(bodies), len(names), cfg.hand_input, cfg.phase_input, cfg.aim_input)
        self.observation_layout = layout
        """(term, size) of the policy group, in order."""
        self.num_policy_obs = sum(s for _, s in layout)
        self._num_sensor_obs = sum(s for n, s in layout if n not in ("aim", "hand", "phase"))
        assert m.nsensordata == POLICY_SENSOR_OFFSET + self._num_sensor_obs, "sensor layout drifted"
        self.num_critic_obs = self.num_policy_obs + sum(s for _, s in CRITIC_EXTRA)
        self._amp_width = amp_feature_size(len(names), len(self._key_sites))
        self.amp_dim = self._amp_width + (3 if cfg.disc_target_input else 0)
        """F, the size of φ(s) (with ``disc_target_input``, the world target appended); the
        discriminator sees windows of ``amp_steps`` · F."""
        self.amp_steps = int(cfg.amp_steps)
        """K, the frames of each discriminator sample (``PointingEnvCfg.amp_steps``; 2: pairs)."""
        if cfg.mirror_left:  # left-hand episodes are shown to the policy as their mirror (pointing_task.symmetry)
            perm, sign = observation_mirror(layout, bodies, names, m, extra=len(CRITIC_EXTRA))
            self._obs_mirror = perm, sign.astype(np.float32)  # the observations' dtype, once
            self._act_mirror = action_mirror(m)
        durations = self.library.clip_duration
        self.max_episode_length = int(math.ceil((durations.max() + cfg.episode_margin_s) / self.step_dt))

    def _init_buffers(self) -> None:
        """Per-env state and output buffers."""
        m = self.model
        n = self.num_envs
        self.episode_length_buf = self._episode_buf_ref = torch.zeros(n, dtype=torch.long, device=self.device)
        self._steps = np.zeros(n, dtype=np.int64)
        self._limit = np.ones(n, dtype=np.int64)
        self._clip_end = np.ones(n, dtype=np.int64)  # control steps from the episode's start to its clip's end
        self._clip = np.zeros(n, dtype=np.int64)
        self._time = np.zeros(n, dtype=np.float64)
        self._start_ctrl = np.zeros((n, m.nu))  # the PD target that holds the episode's start pose (start_ramp_s)
        self._rest_start = np.zeros(n, dtype=bool)  # the episode started at its clip's start (start_ramp_s)
        self._targets = np.zeros((n, 3), dtype=np.float64)
        self._hold_best = np.zeros(n, dtype=np.float64)  # best r_pt in this episode's hold so far
        self._start_r_pt = np.zeros(n, dtype=np.float64)  # r_pt of the episode's start pose (rest_after_point)
        self._hold_raise = np.zeros(n, dtype=np.float64)  # farthest from rest in this hold (rest_after_raise)
        self._retract_own = np.full(n, np.nan)  # the wrist's distance from rest as this hold ended (rest_progress_own)
        # the last two clipped actions (the action-rate penalty) and this step's rate measure
        self._action_prev = np.zeros((n, m.nu))
        self._action_before = np.zeros((n, m.nu))
        self._action_rate = np.zeros(n)
        self._wrist_velocity = np.zeros((n, 3))  # the pointing wrist's over the last control step (overaccel)
        self._overspeed = np.zeros(n)
        self._retract_overspeed = np.zeros(n)
        self._hold_excess = np.zeros(n)
        self._hold_reach = np.zeros(n)  # farthest the pointing wrist has been from rest in this hold (hold_sag_weight)
        self._hold_sag = np.zeros(n)
        self._hold_from = np.full(n, np.nan)  # the pointing wrist's distance from rest as this hold began (hold_fall_weight)
        self._hold_fall = np.zeros(n)
        self._overaccel = np.zeros(n)
        self._free_excess = np.zeros(n)
        self._amp = np.zeros((n, self._amp_width), dtype=np.float32)  # the kernel's φ(s), no target
        # φ of the K − 2 states before s_t, oldest first (amp_steps > 2): filled from the clip at a reset
        self._amp_hist = np.zeros((n, self.amp_steps - 2, self._amp_width), dtype=np.float32)
        self._all_rows = np.arange(n)
        self._phase_buf = np.zeros(n, dtype=np.float32)  # phase of the last observation (s_t of the next step)
        self._out = {k: np.zeros(n, dtype=np.float64) for k in ("goal", "angle_deg")}
        self._out.update({k: np.zeros(n, dtype=bool) for k in ("active", "blown", "fallen", "terminated", "truncated")})
        self._counts = {"blowups": 0, "falls": 0}

    # ------------------------------------------------------------------ resets

    def seed(self, seed: int) -> None:
        """Reseed clip, start-time and target sampling (physics is deterministic)."""
        self._rng = np.random.default_rng(seed)

    def reset(self) -> TensorDict:
        """Reset every environment with freshly sampled clips and targets; return the observations."""
        self._reset_envs(np.arange(self.num_envs))
        self.episode_length_buf = self._episode_buf_ref = torch.from_numpy(self._steps.copy()).to(self.device)
        return self.get_observations()

    def reset_to(self, targets: np.ndarray, clip_ids: np.ndarray | None = None,
                 start_time: float = 0.0) -> TensorDict:
        """Reset every environment to given targets (evaluation): no target offset, clip from t.

        Args:
            targets: (num_envs, 3) world targets, metres; checked against the workspace.
            clip_ids: (num_envs,) library clips for timing, the initial pose and the pointing hand;
                default: :meth:`nearest_clip`.
            start_time: seconds into the clip.
        """
        targets = validate_targets(targets)
        if targets.shape[0] != self.num_envs:
            raise ValueError(f"need {self.num_envs} targets, got {targets.shape[0]}")
        if clip_ids is None:
            clip_ids = self.nearest_clip(targets)
        clip_ids = np.asarray(clip_ids, dtype=np.int64)
        if clip_ids.shape != (self.num_envs,) or clip_ids.min() < 0 or clip_ids.max() >= self.library.num_clips:
            raise ValueError(f"clip_ids must be {self.num_envs} indices into the task's {self.library.num_clips} clips")
        self._reset_envs(np.arange(self.num_envs), clip_ids, np.full(self.num_envs, float(start_time)), targets)
        self.episode_length_buf = self._episode_buf_ref = torch.from_numpy(self._steps.copy()).to(self.device)
        return self.get_observations()

    def _dispatch_region(self, cfg: PointingEnvCfg, train) -> tuple[np.ndarray, np.ndarray]:
        """With ``target_region_fraction``: a fixed pool of targets uniform in the task's dispatch region
        (:attr:`PointingEnvCfg.target_region_fraction`) and each one's clip; empty arrays without it."""
        if cfg.target_region_fraction <= 0:
            return np.empty((0, 3)), np.empty(0, dtype=np.int64)
        pool = dispatch_region_targets(cfg, train, np.random.default_rng([cfg.seed, 15]))
        return pool, self.nearest_clip(pool)

    def nearest_clip(self, targets: np.ndarray) -> np.ndarray:
        """(N, 3) world targets → (N,) index of the task clip with the nearest target among the clips
        of the hand the data uses on that side (:func:`pointing_task.handedness.data_hand`); of all
        the task's clips where it has none of that hand."""
        targets = np.asarray(targets, dtype=np.float64)
        d = np.linalg.norm(targets[:, None] - self.library.targets[None], axis=-1)
        want = data_hand(targets, self.switch_azimuth_deg)
        other_hand = want[:, None] != np.asarray(self.library.hands)[None]
        has_hand = ~other_hand.all(axis=1)
        d[has_hand[:, None] & other_hand] = np.inf
        return np.argmin(d, axis=1)

    def _reset_envs(self, ids: np.ndarray, clip_ids=None, times=None, targets=None) -> None:
        k = len(ids)
        if k == 0:
            return
        lib, rng = self.library, self._rng
        if clip_ids is None:
            clip_ids = lib.sample_clips(k, rng)
            random_start = rng.uniform(size=k) < self.cfg.random_start_fraction
            times = np.where(random_start, lib.sample_times(clip_ids, rng, end_margin=self.step_dt), 0.0)
            half = self.cfg.target_box_m / 2
            targets = lib.targets[clip_ids] + rng.uniform(-half, half, size=(k, 3))
            region = (rng.uniform(size=k) < self.cfg.target_region_fraction if self.cfg.target_region_fraction > 0
                      else np.zeros(k, dtype=bool))  # off: the random stream as before the option
            if region.any():  # targets of the task's dispatch region, each with its nearest clip
                pick = rng.integers(len(self._region_targets), size=int(region.sum()))
                clip_ids[region], targets[region] = self._region_clips[pick], self._region_targets[pick]
                times[region] = np.where(random_start[region],
                                         lib.sample_times(clip_ids[region], rng, end_margin=self.step_dt), 0.0)
        b = self._batch
        # Episodes must not depend on what ran before in a simulation: the solver warm start is the
        # only carried-over state (besides qpos/qvel/ctrl/mocap, written below). mj_resetData is ~10×
        # dearer, so it is kept for blown-up rows, whose warning counters it clears.
        blown = self._out["blown"][ids]
        if blown.any():
            b.reset(ids=ids[blown], stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._warmstart[ids] = 0.0
        qpos = self._qpos[ids]
        qvel = np.zeros((k, self.model.nv))
        if self._free_root:
            s = lib.state(clip_ids, times)
            joint_pos, joint_vel = s.joint_pos, s.joint_vel
            qpos[:, :3], qpos[:, 3:7] = s.root_pos, s.root_quat
            qvel[:, :3] = s.root_lin_vel
            # free-joint angular velocity is in the body frame: Rᵀ ω_world
            qvel[:, 3:6] = (s.root_ang_vel[:, None] @ quat_to_matrix(s.root_quat))[:, 0]
        else:
            joint_pos, joint_vel = lib.joint_state(clip_ids, times)
        qpos[:, self._hinge_q] = joint_pos
        qvel[:, self._hinge_v] = joint_vel
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        start_ctrl = qpos[:, self._hinge_q][:, self._act_hinge]
        self._ctrl[ids] = start_ctrl  # hold the initial pose
        self._start_ctrl[ids] = start_ctrl
        self._rest_start[ids] = times <= 1e-9
        # the action history starts at the action that holds the start pose: no rate penalty at a reset
        clip = self.cfg.action_clip
        start_action = np.clip((start_ctrl - self._act_offset) / self._act_scale, -clip, clip)
        self._action_prev[ids] = start_action
        self._action_before[ids] = start_action
        if self.cfg.overaccel_weight > 0:  # the wrist moves as its clip does there (the sim starts at its qvel)
            key = self._wrist_key[self._clip_right[clip_ids].astype(np.int64)]
            self._wrist_velocity[ids] = lib.key_velocity(clip_ids, times)[np.arange(k), key]
        self._mocap[ids, self._target_mocap] = targets
        b.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._clip[ids] = clip_ids
        self._time[ids] = times
        self._targets[ids] = targets
        self._steps[ids] = 0
        # an episode that starts after the hold ended starts from the clip, which pointed; one that
        # starts in it must still point for the rest of it
        self._hold_best[ids] = np.where(times > self._hold[2][clip_ids], R_PT_MAX, 0.0)
        self._hold_raise[ids] = np.where(times > self._hold[2][clip_ids], self._retract_from[clip_ids], 0.0)
        self._retract_own[ids] = np.nan  # set at the episode's first step after its clip's hold
        self._hold_reach[ids] = 0.0
        self._hold_from[ids] = np.nan
        hand = self._clip_right[clip_ids].astype(np.int64)
        rows = self._site_xpos[ids]
        self._start_r_pt[ids] = pointing_reward(rows[np.arange(k), self._elbow[hand]],
                                                rows[np.arange(k), self._wrist[hand]], targets)
        self._limit[ids] = np.maximum(1, np.ceil(
            (lib.clip_duration[clip_ids] + self.cfg.episode_margin_s - times) / self.step_dt - 1e-9)).astype(np.int64)
        self._clip_end[ids] = np.minimum(self._limit[ids], np.maximum(1, np.ceil(
            (lib.clip_duration[clip_ids] - times) / self.step_dt - 1e-9)).astype(np.int64))
        self._amp_features(ids, self._amp)
        if self.amp_steps > 2:  # the states before the start are the clip's (its first frame before it)
            h = self.amp_steps - 2
            self._amp_hist[ids] = lib.window_features(clip_ids, times - h * self.step_dt, self.step_dt, h).reshape(
                k, h, self._amp_width)

    # ------------------------------------------------------------- observing

    def _amp_features(self, rows: np.ndarray, out: np.ndarray) -> None:
        """Write φ(s) of the current state of ``rows`` into ``out[rows]`` ((N, F) float32)."""
        kernels.amp_from_sim(rows, self._qpos, self._qvel, self._xmat, self._site_xpos, self._hinge_q,
                             self._hinge_v, self._key_sites, self._root_body, self._free_root,
                             self._pelvis_rest, out)

    def _phase(self, sel=slice(None)) -> np.ndarray:
        return self.library.phase(self._clip[sel], self._time[sel])

    def get_observations(self) -> TensorDict:
        """The current observation groups ``policy``, ``critic``, ``amp`` (float32 tensors)."""
        critic = np.empty((self.num_envs, self.num_critic_obs), dtype=np.float32)
        cfg = self.cfg
        kernels.assemble_observations(self._sensors, POLICY_SENSOR_OFFSET, self._num_sensor_obs, self._clip,
                                      self._hand_sign, cfg.hand_input, cfg.phase_input, self._time,
                                      self._phase(), self._gate, *self._hold,
                                      self._steps, self._limit, cfg.aim_input, self._site_xpos, self._xmat,
                                      self._root_body, self._targets, self._clip_right, self._elbow, self._wrist,
                                      self._pace, self.library.clip_fps, critic, self._phase_buf)
        if cfg.mirror_left:
            rows = np.flatnonzero(~self._clip_right[self._clip])
            perm, sign = self._obs_mirror
            critic[rows] = critic[rows][:, perm] * sign
        critic_t = torch.from_numpy(critic)
        return TensorDict({"policy": critic_t[:, :self.num_policy_obs].clone(), "critic": critic_t,
                           "amp": torch.from_numpy(self._with_target(self._amp, self._targets))},
                          batch_size=[self.num_envs], device=self.device)

    def _with_target(self, features: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(N, F₀) kernel φ(s) → (N, ``amp_dim``): a copy, the targets appended with ``disc_target_input``."""
        if not self.cfg.disc_target_input:
            return features.copy()
        return np.concatenate([features, targets.astype(np.float32)], axis=1)

    # ---------------------------------------------------------------- stepping

    def advance(self, actions: torch.Tensor | np.ndarray) -> Transition:
        """Apply actions and step the physics, without resetting anything (the gymnasium env uses this).

        The returned arrays are the env's buffers: valid until the next call (copy to keep them).

        Args:
            actions: (num_envs, num_actions), clipped to ±action_clip.
        """
        a = actions.detach().cpu().numpy() if torch.is_tensor(actions) else np.asarray(actions)
        if a.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape {(self.num_envs, self.num_actions)}, got {a.shape}")
        cfg, o = self.cfg, self._out
        a = np.array(a, dtype=np.float64)
        if cfg.mirror_left:  # the policy acted in the mirrored frame of its left-hand episodes
            rows = np.flatnonzero(~self._clip_right[self._clip])
            a[rows] = mirror_actions(a[rows], self._act_offset, self._act_scale, *self._act_mirror, cfg.action_clip)
        moves = (cfg.overspeed_weight > 0 or cfg.overaccel_weight > 0 or cfg.hold_still_weight > 0
                 or cfg.retract_overspeed_weight > 0)
        if moves:  # the pointing wrist before the step (site_xpos is current; no reset until after it)
            wrist_site = self._wrist[self._clip_right[self._clip].astype(np.int64)]
            wrist_before = self._site_xpos[self._all_rows, wrist_site]
        if cfg.action_filter > 0:
            target_before = self._ctrl.copy()  # the filter's state: last step's PD target (a reset's: the start pose)
        kernels.apply_actions(a, float(cfg.action_clip), self._act_offset,
                              self._act_scale, self._act_lo, self._act_hi, self._ctrl, self._action_prev,
                              self._action_before, self._action_rate)
        if cfg.action_filter > 0:
            self._ctrl[:] = cfg.action_filter * target_before + (1.0 - cfg.action_filter) * self._ctrl
        if cfg.start_ramp_s > 0:  # the policy takes the arm over smoothly from a rest start
            tau = np.minimum((self._time + self.step_dt) / cfg.start_ramp_s, 1.0)
            ramp = np.flatnonzero(self._rest_start & (tau < 1.0))
            if len(ramp):
                w = (3.0 * tau[ramp] ** 2 - 2.0 * tau[ramp] ** 3)[:, None]
                self._ctrl[ramp] = self._start_ctrl[ramp] + w * (self._ctrl[ramp] - self._start_ctrl[ramp])
        self._batch.step(nstep=cfg.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        # r_G is a function of s_t+1, so it is gated at the new time (the kernel advances the clocks)
        self._stats = StepStats(*kernels.evaluate_step(
            self._site_xpos, self._qpos, self._qvel, self._batch.warning, _BAD_WARNINGS, self._targets, self._clip, self._clip_right,
            self._elbow, self._wrist, self._time, self.step_dt, self._steps, self._limit, *self._hold,
            self._gate, self._rest_end, self._rest_wrist, cfg.rest_sigma_m, cfg.rest_after_point,
            cfg.rest_before_raise, cfg.rest_progress, self._retract_from, cfg.lead_in_sigma_m, self._hold_best,
            self._start_r_pt, cfg.rest_after_raise, self._hold_raise, cfg.rest_settle_sigma_m,
            math.radians(cfg.aim_sigma_deg), cfg.aim_in_hold, cfg.max_joint_speed, self._free_root, cfg.fall_height_m,
            self._pace, self.library.clip_fps, cfg.rest_progress_own, self._retract_own, o["goal"], o["angle_deg"], o["active"], o["blown"], o["fallen"], o["terminated"], o["truncated"]))
        blown = o["blown"]
        if cfg.hold_still_weight > 0 or cfg.hold_sag_weight > 0 or cfg.hold_fall_weight > 0:
            clip = self._clip  # while the clip holds (its clock is after the step now)
            holding = (self._time >= self._hold[1][clip]) & (self._time <= self._hold[2][clip])
        if cfg.action_rate_weight > 0:  # smooth actions: the period-2 chatter is the second difference
            o["goal"] -= np.where(blown, 0.0, cfg.action_rate_weight * self._action_rate)
        if moves:  # faster, or changing speed faster, than any clip's pointing wrist does
            velocity = (self._site_xpos[self._all_rows, wrist_site] - wrist_before) / self.step_dt
            if cfg.overspeed_weight > 0:
                self._overspeed = np.maximum(np.linalg.norm(velocity, axis=1) - self.wrist_speed_limit_mps, 0.0)
                o["goal"] -= np.where(blown, 0.0, cfg.overspeed_weight * self._overspeed ** 2)
            if cfg.retract_overspeed_weight > 0:  # after the clip's hold: no faster than any clip goes back
                back = self._time > self._hold[2][self._clip]
                self._retract_overspeed = np.where(back, np.maximum(
                    np.linalg.norm(velocity, axis=1) - self.retract_speed_limit_mps, 0.0), 0.0)
                o["goal"] -= np.where(blown, 0.0, cfg.retract_overspeed_weight * self._retract_overspeed ** 2)
            if cfg.overaccel_weight > 0:
                accel = np.linalg.norm(velocity - self._wrist_velocity, axis=1) / self.step_dt
                self._overaccel = np.maximum(accel - self.wrist_accel_limit_mps2, 0.0)
                o["goal"] -= np.where(blown, 0.0, cfg.overaccel_weight * self._overaccel ** 2)
                self._wrist_velocity[:] = velocity  # a reset (after this step) sets its env's from the clip
            if cfg.hold_still_weight > 0:  # still while the clip holds
                self._hold_excess = np.where(holding, np.maximum(
                    np.linalg.norm(velocity, axis=1) - self.hold_speed_limit_mps, 0.0), 0.0)
                o["goal"] -= np.where(blown, 0.0, cfg.hold_still_weight * -np.expm1(-(self._hold_excess / HOLD_SIGMA_MPS) ** 2))
        if cfg.hold_sag_weight > 0 or cfg.hold_fall_weight > 0:  # the pointing wrist coming back while the clip holds
            holding = holding & ~blown
            site = self._wrist[self._clip_right[clip].astype(np.int64)]
            d = np.linalg.norm(self._site_xpos[self._all_rows, site] - self._rest_wrist[clip], axis=1)
            if cfg.hold_sag_weight > 0:  # from its farthest reach so far, bounded
                self._hold_reach = np.where(holding, np.maximum(self._hold_reach, d), self._hold_reach)
                self._hold_sag = np.where(holding, np.maximum(self._hold_reach - d - self.hold_sag_limit_m, 0.0), 0.0)
                o["goal"] -= cfg.hold_sag_weight * -np.expm1(-(self._hold_sag / HOLD_SAG_SIGMA_M) ** 2)
            if cfg.hold_fall_weight > 0:  # from where it was as the hold began, squared
                self._hold_from = np.where(holding & np.isnan(self._hold_from), d, self._hold_from)
                self._hold_fall = np.where(holding, np.maximum(self._hold_from - d - self.hold_fall_limit_m, 0.0), 0.0)
                o["goal"] -= cfg.hold_fall_weight * (self._hold_fall / HOLD_SAG_SIGMA_M) ** 2
        if cfg.free_arm_weight > 0:  # the free wrist farther from its start than any clip's goes
            free_site = self._wrist[1 - self._clip_right[self._clip].astype(np.int64)]
            d = np.linalg.norm(self._site_xpos[self._all_rows, free_site] - self._free_rest[self._clip], axis=1)
            self._free_excess = np.maximum(d - self.free_arm_limit_m, 0.0)
            o["goal"] -= np.where(blown, 0.0, cfg.free_arm_weight * self._free_excess ** 2)
        if self._stats.blowups:  # keep NaNs and garbage out of the observations; the caller resets the env
            ids = np.flatnonzero(blown)
            self._qpos[ids] = self.model.qpos0
            self._qvel[ids] = 0.0
            self._batch.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._amp = np.empty_like(self._amp)  # the previous array stays φ(s_t) for the caller
        self._amp_features(self._all_rows, self._amp)
        self._counts["blowups"] += int(self._stats.blowups)
        self._counts["falls"] += int(self._stats.falls)
        return Transition(o["goal"], o["angle_deg"], o["terminated"], o["truncated"], blown, o["fallen"], o["active"])

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """One control step of every env; done envs are reset (their new observations are returned).

        Returns:
            observations, r_G (num_envs,), dones (num_envs,) and extras (``time_outs``, ``amp_obs``
            (num_envs, K·F) pre-reset windows [φ(s_t−K+2) … φ(s_t+1)] of ``amp_steps`` K frames (2:
            pairs), ``amp_phase`` (num_envs,) of s_t, ``log``).
        """
        if self.episode_length_buf is not self._episode_buf_ref:  # rsl-rl's init_at_random_ep_len
            self._steps[:] = self.episode_length_buf.cpu().numpy()  # ends those episodes early (time-outs)
        amp_prev = self._amp
        phase_prev = self._phase_buf.copy()
        tr = self.advance(actions)
        amp_next = self._amp.copy()  # φ(s_t+1) before any reset
        if self._stats.blowups:  # a blown-up s_t+1 is meaningless: pair s_t with itself
            amp_next[tr.blown_up] = amp_prev[tr.blown_up]
        frames = [*(self._amp_hist[:, j] for j in range(self.amp_steps - 2)), amp_prev, amp_next]
        amp_pair = torch.from_numpy(np.concatenate([self._with_target(f, self._targets) for f in frames], axis=1))
        if self.amp_steps > 2:  # s_t joins the history of s_t+1; a reset below refills its rows
            self._amp_hist[:, :-1] = self._amp_hist[:, 1:]
            self._amp_hist[:, -1] = amp_prev
        dones = tr.terminated | tr.truncated
        self._reset_envs(np.flatnonzero(dones))
        self.episode_length_buf = self._episode_buf_ref = torch.from_numpy(self._steps.copy()).to(self.device)
        stats = self._stats
        log = {"/env/goal_reward": float(stats.mean_goal_reward), "/env/blowups": float(stats.blowups),
               "/env/falls": float(stats.falls), "/env/action_rate": float(self._action_rate.mean())}
        if self.cfg.overspeed_weight > 0:
            log["/env/overspeed_mps"] = float(self._overspeed.mean())
        if self.cfg.retract_overspeed_weight > 0:
            log["/env/retract_overspeed_mps"] = float(self._retract_overspeed.mean())
        if self.cfg.hold_still_weight > 0:
            log["/env/hold_excess_mps"] = float(self._hold_excess.mean())
        if self.cfg.hold_sag_weight > 0:
            log["/env/hold_sag_m"] = float(self._hold_sag.mean())
        if self.cfg.hold_fall_weight > 0:
            log["/env/hold_fall_m"] = float(self._hold_fall.mean())
        if self.cfg.overaccel_weight > 0:
            log["/env/overaccel_mps2"] = float(self._overaccel.mean())
        if self.cfg.free_arm_weight > 0:
            log["/env/free_arm_excess_m"] = float(self._free_excess.mean())
        if not math.isnan(stats.mean_angle_deg):
            log["/env/pointing_angle_deg"] = float(stats.mean_angle_deg)
        extras = {
            "time_outs": torch.from_numpy(tr.truncated).to(self.device),
            "amp_obs": amp_pair.to(self.device),
            "amp_phase": torch.from_numpy(phase_prev).to(self.device),
            "log": log,
        }
        rewards = torch.from_numpy(tr.goal_reward.astype(np.float32)).to(self.device)
        return self.get_observations(), rewards, torch.from_numpy(dones).to(self.device), extras

    # ------------------------------------------------------------ AMP interface

    def sample_expert_amp(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Expert transitions of this task's clips: (n, K·F) windows of ``amp_steps`` frames at the
        control dt (2: pairs), (n,) phases of s_t; with ``disc_target_input`` each frame carries its
        clip's target plus a target-box offset."""
        lib, rng, k = self.library, self._rng, self.amp_steps
        if not self.cfg.disc_target_input:
            return lib.sample_expert_pairs(n, self.step_dt, rng, device=self.device, steps=k)
        clip_ids = lib.sample_clips(n, rng)
        pairs, phase = lib.sample_expert_pairs(n, self.step_dt, rng, clip_ids=clip_ids, steps=k)
        half = self.cfg.target_box_m / 2
        g = lib.targets[clip_ids] + rng.uniform(-half, half, size=(n, 3))
        f = pairs.numpy()
        w = self._amp_width
        out = np.concatenate([self._with_target(f[:, j * w:(j + 1) * w], g) for j in range(k)], axis=1)
        return torch.from_numpy(out).to(self.device), phase.to(self.device)

    @property
    def counts(self) -> dict:
        """Totals since construction: ``blowups`` and ``falls``."""
        return dict(self._counts)

    @property
    def targets(self) -> np.ndarray:
        """(num_envs, 3) current world targets."""
        return self._targets.copy()

    # ------------------------------------------------ read-only state (evaluation, gymnasium)

    @property
    def episode_steps(self) -> np.ndarray:
        """(num_envs,) the episode length of each env's current episode, control steps (clip + margin)."""
        return self._limit.copy()

    @property
    def clip_steps(self) -> np.ndarray:
        """(num_envs,) control steps from the current episode's start to its reference clip's end (the
        episode runs ``episode_margin_s`` past it: :attr:`episode_steps`)."""
        return self._clip_end.copy()

    @property
    def clip_ids(self) -> np.ndarray:
        """(num_envs,) index into ``library`` of each env's reference clip."""
        return self._clip.copy()

    @property
    def clip_hands(self) -> list[str]:
        """(num_envs,) the pointing hand of each env's reference clip, ``"right"`` or ``"left"``."""
        return ["right" if r else "left" for r in self._clip_right[self._clip]]

    @property
    def clip_lead_in_s(self) -> np.ndarray:
        """(num_envs,) seconds of lead-in that ``trim_lead_in`` dropped from each env's reference clip."""
        return self.lead_in_trimmed_s[self._clip]

    @property
    def site_positions(self) -> np.ndarray:
        """(num_envs, nsite, 3) world positions of the model's sites now (a view: copy to keep)."""
        return self._site_xpos

    @property
    def qpos(self) -> np.ndarray:
        """(num_envs, nq) the simulation's joint configuration now (a view: copy to keep)."""
        return self._qpos

    @property
    def pelvis_rest(self) -> np.ndarray:
        """(3,) where the pelvis stands (the root of an upper-body model is welded there)."""
        return self._pelvis_rest.copy()

    def sim_data(self, i: int):
        """The MuJoCo ``MjData`` of env ``i`` (rendering)."""
        return self._batch.get_data(i)

    @property
    def unwrapped(self) -> "PointingVecEnv":
        return self
