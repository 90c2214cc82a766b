"""The batched pointing environment: an ``rsl_rl.env.VecEnv`` over ``mujoco.batch`` (physics in C).

One episode is one pointing gesture (paper §Method): a reference clip is drawn from the task's
clips, the target is the clip's target plus a uniform offset in a 20 cm cube, the character starts in
the clip's pose (reference state initialisation) and the episode lasts the clip's duration plus a
margin. The env returns r_G = r_pt of the clip's pointing hand (optionally only during the clip's
hold); the style reward r_I comes from the discriminator in the algorithm, which mixes the two.

Observation groups (a ``TensorDict``): ``policy`` and ``critic`` (see :mod:`pointing_task.observations`)
and ``amp`` (φ(s_t), :func:`motions.features.amp_frame_features`). ``extras`` of :meth:`step` holds
``time_outs``, ``amp_obs`` = [φ(s_t), φ(s_t+1)] taken before any reset, ``amp_phase`` (phase of s_t)
and ``log``. Every per-environment operation is a numpy/torch array operation; MuJoCo steps all
environments in its own threads.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import mujoco.batch
import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from motions.dataset import load_dataset
from motions.features import KEY_KEYPOINTS, HumanoidState, amp_feature_size, amp_frame_features, quat_to_matrix
from motions.humanoid import hinge_names
from motions.library import MotionLibrary
from motions.reward import pointing_angle, reward_from_angle
from pointing_task.clusters import load_clusters
from pointing_task.config import PointingEnvCfg, validate_targets
from pointing_task.model import POLICY_SENSOR_OFFSET, ROOT_BODY, TARGET_BODY, build_model, humanoid_bodies
from pointing_task.observations import CRITIC_EXTRA, observation_layout

_BAD_WARNINGS = np.array([int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                         mujoco.mjtWarning.mjWARN_BADQACC)])


class Transition(NamedTuple):
    """What one control step did, before any reset (numpy, one row per env)."""

    goal_reward: np.ndarray
    """(N,) r_G (0 outside the gate and for blown-up envs)."""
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

        dataset = load_dataset(cfg.dataset)
        train = dataset.split("train")
        if cfg.cluster is None:
            indices = np.arange(len(train))
        else:
            indices = load_clusters(cfg.dataset).partition(cfg.num_clusters).clip_indices(cfg.cluster)
        self.clip_indices = indices
        """Indices (into the dataset's training split) of this task's clips."""
        self.library = MotionLibrary([train[i] for i in indices], cfg.embodiment)
        half = cfg.target_box_m / 2
        for corner in (-half, half):
            validate_targets(self.library.targets + corner)
        fps = self.library.clip_fps
        bounds = np.array([c.phase_bounds for c in self.library.clips], dtype=np.float64)
        self._hold = (bounds[:, 1] / fps, bounds[:, 2] / fps)
        self._clip_right = np.array([h == "right" for h in self.library.hands])
        self._hand_sign = np.where(self._clip_right, 1.0, -1.0)

        self.model = build_model(cfg.embodiment)
        m = self.model
        self.num_actions = m.nu
        self._batch = mujoco.batch.Batch(m, self.num_envs, nthread=cfg.nthread, persistent=True)
        b = self._batch
        self._qpos, self._qvel, self._ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self._mocap = b.bind("mocap_pos")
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
        self._act_scale = np.maximum(np.abs(self._act_lo), np.abs(self._act_hi))
        self._act_hinge = np.array([list(names).index(m.joint(j).name) for j in act_joint])
        site = lambda n: m.site(n).id  # noqa: E731
        self._elbow = np.array([site("left_elbow"), site("right_elbow")])
        self._wrist = np.array([site("left_wrist"), site("right_wrist")])
        self._key_sites = np.array([site(n) for n in KEY_KEYPOINTS[cfg.embodiment]])
        self._pelvis_rest = np.tile(m.body_pos[self._root_body], (self.num_envs, 1))
        self._identity = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (self.num_envs, 1))
        self._identity_rot = np.tile(np.eye(3), (self.num_envs, 1, 1))
        self._zeros3 = np.zeros((self.num_envs, 3))

        layout = observation_layout(len(bodies), len(names), cfg.hand_input, cfg.phase_input)
        self.observation_layout = layout
        """(term, size) of the policy group, in order."""
        self.num_policy_obs = sum(s for _, s in layout)
        self._num_sensor_obs = sum(s for n, s in layout if n not in ("hand", "phase"))
        assert m.nsensordata == POLICY_SENSOR_OFFSET + self._num_sensor_obs, "sensor layout drifted"
        self.num_critic_obs = self.num_policy_obs + sum(s for _, s in CRITIC_EXTRA)
        self.amp_dim = amp_feature_size(len(names), len(self._key_sites))
        """F, the size of φ(s); the discriminator sees pairs of 2F."""
        durations = self.library.clip_duration
        self.max_episode_length = int(math.ceil((durations.max() + cfg.episode_margin_s) / self.step_dt))

        n = self.num_envs
        self.episode_length_buf = torch.zeros(n, dtype=torch.long, device=self.device)
        self._steps = np.zeros(n, dtype=np.int64)
        self._limit = np.ones(n, dtype=np.int64)
        self._clip = np.zeros(n, dtype=np.int64)
        self._time = np.zeros(n, dtype=np.float64)
        self._targets = np.zeros((n, 3), dtype=np.float64)
        self._amp = np.zeros((n, self.amp_dim), dtype=np.float32)
        self._counts = {"blowups": 0, "falls": 0}
        self.reset()

    # ------------------------------------------------------------------ resets

    def seed(self, seed: int) -> None:
        """Reseed clip, start-time and target sampling (physics is deterministic)."""
        self._rng = np.random.default_rng(seed)

    def reset(self) -> TensorDict:
        """Reset every environment with freshly sampled clips and targets; return the observations."""
        self._reset_envs(np.arange(self.num_envs))
        return self.get_observations()

    def reset_to(self, targets: np.ndarray, clip_ids: np.ndarray | None = None,
                 start_time: float = 0.0) -> TensorDict:
        """Reset every environment to given targets (evaluation): no target offset, clip from t.

        Args:
            targets: (num_envs, 3) world targets, metres; checked against the workspace.
            clip_ids: (num_envs,) library clips for timing and the initial pose; default: the clip whose
                target is nearest to each target.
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
        return self.get_observations()

    def nearest_clip(self, targets: np.ndarray) -> np.ndarray:
        """(N, 3) world targets → (N,) index of the task clip with the nearest target."""
        d = np.linalg.norm(np.asarray(targets)[:, None] - self.library.targets[None], axis=-1)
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
        b = self._batch
        # A full reset of the rows (warm start, time, warning counters): episodes are then
        # reproducible whatever ran before in that simulation.
        b.reset(ids=ids, stage=mujoco.mjtStage.mjSTAGE_NONE)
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
        self._ctrl[ids] = qpos[:, self._hinge_q][:, self._act_hinge]  # hold the initial pose
        self._mocap[ids, self._target_mocap] = targets
        b.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._clip[ids] = clip_ids
        self._time[ids] = times
        self._targets[ids] = targets
        self._steps[ids] = 0
        self._limit[ids] = np.maximum(1, np.ceil(
            (lib.clip_duration[clip_ids] + self.cfg.episode_margin_s - times) / self.step_dt - 1e-9)).astype(np.int64)
        self._amp[ids] = self._amp_features(ids)

    # ------------------------------------------------------------- observing

    def _amp_features(self, rows: np.ndarray | None = None) -> np.ndarray:
        """φ(s) of the current state of the given rows (all when None), (n, F) float32."""
        sel = slice(None) if rows is None else rows
        qpos, qvel = self._qpos[sel], self._qvel[sel]
        n = qpos.shape[0]
        if self._free_root:
            rot = self._xmat[sel, self._root_body].reshape(n, 3, 3)
            root = (qpos[:, :3], qpos[:, 3:7], qvel[:, :3], (rot @ qvel[:, 3:6, None])[..., 0])
        else:  # welded pelvis: fixed, upright, at rest
            rot = self._identity_rot[:n]
            root = (self._pelvis_rest[:n], self._identity[:n], self._zeros3[:n], self._zeros3[:n])
        state = HumanoidState(*root, qpos[:, self._hinge_q], qvel[:, self._hinge_v],
                              self._site_xpos[sel][:, self._key_sites], rot)
        return amp_frame_features(state)

    def _phase(self, sel=slice(None)) -> np.ndarray:
        clip = self._clip[sel]
        return np.clip(self._time[sel] / self.library.clip_duration[clip], 0.0, 1.0)

    def _goal_active(self) -> np.ndarray:
        if self.cfg.goal_gate == "none":
            return np.ones(self.num_envs, dtype=bool)
        start, end = self._hold
        return (self._time >= start[self._clip]) & (self._time <= end[self._clip])

    def get_observations(self) -> TensorDict:
        """The current observation groups ``policy``, ``critic``, ``amp`` (float32 tensors)."""
        n, k = self.num_envs, self._num_sensor_obs
        phase = self._phase()
        critic = np.empty((n, self.num_critic_obs), dtype=np.float32)
        critic[:, :k] = self._sensors[:, POLICY_SENSOR_OFFSET:POLICY_SENSOR_OFFSET + k]
        col = k
        if self.cfg.hand_input:
            critic[:, col] = self._hand_sign[self._clip]
            col += 1
        if self.cfg.phase_input:
            critic[:, col] = phase
            col += 1
        critic[:, col] = phase
        critic[:, col + 1] = self._goal_active()
        critic[:, col + 2] = self._steps / self._limit
        critic_t = torch.from_numpy(critic)
        return TensorDict({"policy": critic_t[:, :self.num_policy_obs].clone(), "critic": critic_t,
                           "amp": torch.from_numpy(self._amp.copy())}, batch_size=[n], device=self.device)

    # ---------------------------------------------------------------- stepping

    def advance(self, actions: torch.Tensor | np.ndarray) -> Transition:
        """Apply actions and step the physics, without resetting anything (the gymnasium env uses this).

        Args:
            actions: (num_envs, num_actions), clipped to ±action_clip.
        """
        a = actions.detach().cpu().numpy() if torch.is_tensor(actions) else np.asarray(actions)
        if a.shape != (self.num_envs, self.num_actions):
            raise ValueError(f"actions must have shape {(self.num_envs, self.num_actions)}, got {a.shape}")
        c = self.cfg.action_clip
        np.clip(np.clip(a, -c, c) * self._act_scale, self._act_lo, self._act_hi, out=self._ctrl)
        self._batch.step(nstep=self.cfg.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._time += self.step_dt
        self._steps += 1
        goal_active = self._goal_active()  # r_G is a function of s_t+1, so gated at its time

        warned = np.any(self._batch.warning[:, _BAD_WARNINGS, 1] > 0, axis=1)  # MuJoCo reset it already
        blown = warned | ~(np.abs(self._qvel).max(axis=1) < self.cfg.max_joint_speed)  # NaN fails "<"
        if blown.any():  # keep NaNs and garbage out of the observations; the caller resets the env
            ids = np.flatnonzero(blown)
            self._qpos[ids] = self.model.qpos0
            self._qvel[ids] = 0.0
            self._batch.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._amp = self._amp_features()

        rows = np.arange(self.num_envs)
        right = self._clip_right[self._clip].astype(np.int64)
        elbow = self._site_xpos[rows, self._elbow[right]]
        wrist = self._site_xpos[rows, self._wrist[right]]
        angle = pointing_angle(elbow, wrist, self._targets)
        goal = np.where(goal_active & ~blown, reward_from_angle(angle), 0.0)
        if self._free_root:
            fallen = (self._qpos[:, 2] < self.cfg.fall_height_m) & ~blown
        else:
            fallen = np.zeros(self.num_envs, dtype=bool)
        terminated = blown | fallen
        truncated = (self._steps >= self._limit) & ~terminated
        self._counts["blowups"] += int(blown.sum())
        self._counts["falls"] += int(fallen.sum())
        return Transition(goal, np.degrees(angle), terminated, truncated, blown, fallen, goal_active)

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """One control step of every env; done envs are reset (their new observations are returned).

        Returns:
            observations, r_G (num_envs,), dones (num_envs,) and extras (``time_outs``, ``amp_obs``
            (num_envs, 2F) pre-reset pairs, ``amp_phase`` (num_envs,), ``log``).
        """
        amp_prev = self._amp
        phase_prev = self._phase()
        tr = self.advance(actions)
        amp_next = self._amp.copy()  # φ(s_t+1) before any reset
        if tr.blown_up.any():  # a blown-up s_t+1 is meaningless: pair s_t with itself
            amp_next[tr.blown_up] = amp_prev[tr.blown_up]
        amp_pair = torch.from_numpy(np.concatenate([amp_prev, amp_next], axis=1))
        dones = tr.terminated | tr.truncated
        self._reset_envs(np.flatnonzero(dones))
        self.episode_length_buf = torch.from_numpy(self._steps.copy()).to(self.device)
        gated = tr.goal_active
        log = {
            "/env/goal_reward": float(tr.goal_reward.mean()),
            "/env/blowups": float(tr.blown_up.sum()),
            "/env/falls": float(tr.fallen.sum()),
        }
        if gated.any():
            log["/env/pointing_angle_deg"] = float(tr.angle_deg[gated].mean())
        extras = {
            "time_outs": torch.from_numpy(tr.truncated).to(self.device),
            "amp_obs": amp_pair.to(self.device),
            "amp_phase": torch.from_numpy(phase_prev.astype(np.float32)).to(self.device),
            "log": log,
        }
        rewards = torch.from_numpy(tr.goal_reward.astype(np.float32)).to(self.device)
        return self.get_observations(), rewards, torch.from_numpy(dones).to(self.device), extras

    # ------------------------------------------------------------ AMP interface

    def sample_expert_amp(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Expert transitions of this task's clips: (n, 2F) pairs at the control dt, (n,) phases."""
        return self.library.sample_expert_pairs(n, self.step_dt, self._rng, device=self.device)

    @property
    def counts(self) -> dict:
        """Totals since construction: ``blowups`` and ``falls``."""
        return dict(self._counts)

    @property
    def targets(self) -> np.ndarray:
        """(num_envs, 3) current world targets."""
        return self._targets.copy()

    @property
    def unwrapped(self) -> "PointingVecEnv":
        return self
