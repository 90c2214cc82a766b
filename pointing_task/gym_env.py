"""Gymnasium view of a pointing task: one environment, the same physics, observations and r_G.

``import pointing_task.gym_env`` registers every task with gymnasium; ``gymnasium.make("Pointing-Cluster3-v0")``
then builds this (so does ``gymnasium.make("pointing_task.gym_env:Pointing-Cluster3-v0")`` without the import). Observations are the ``policy`` group;
the reward is r_G (a style reward needs a discriminator, which lives in the learner). ``info`` carries
the AMP features, the critic observation and the pointing angle, so other learners can use them.
``reset(options={"target": xyz, "clip": i})`` starts a given target (evaluation), else one is sampled.
"""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np

from pointing_task.config import PointingEnvCfg
from pointing_task.env import PointingVecEnv


class PointingGymEnv(gymnasium.Env):
    """A single pointing environment.

    Args:
        task_id: a registered task ID (its default config), or None with ``cfg``.
        cfg: an explicit config instead of a task ID.
        render_mode: None or ``"rgb_array"`` (needs an OpenGL backend, e.g. ``MUJOCO_GL=egl``).
        **overrides: config fields to replace (as in :func:`pointing_task.make_vec_env`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task_id: str | None = None, cfg: PointingEnvCfg | None = None,
                 render_mode: str | None = None, **overrides):
        if cfg is None:
            from pointing_task.registry import make_env_cfg

            cfg = make_env_cfg(task_id or "Pointing-All-v0", **overrides)
        elif overrides:
            cfg = dataclasses.replace(cfg, **overrides)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.vec = PointingVecEnv(dataclasses.replace(cfg, nthread=1), 1)
        self.metadata = {**self.metadata, "render_fps": cfg.control_hz}
        clip = np.float32(cfg.action_clip)
        self.action_space = gymnasium.spaces.Box(-clip, clip, (self.vec.num_actions,), np.float32)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (self.vec.num_policy_obs,), np.float32)
        self._renderer = None

    def _obs_info(self, extra: dict | None = None) -> tuple[np.ndarray, dict]:
        obs = self.vec.get_observations()
        info = {"critic": obs["critic"][0].numpy(), "amp_features": obs["amp"][0].numpy(),
                "clip": int(self.vec.clip_ids[0]), "target": self.vec.targets[0], **(extra or {})}
        return obs["policy"][0].numpy(), info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.vec.seed(seed)
        options = options or {}
        if "target" in options:
            clip = options.get("clip")
            self.vec.reset_to(np.asarray(options["target"], dtype=np.float64)[None],
                              None if clip is None else np.array([clip]))
        else:
            self.vec.reset()
        return self._obs_info()

    def step(self, action):
        tr = self.vec.advance(np.asarray(action, dtype=np.float64)[None])
        obs, info = self._obs_info({"pointing_angle_deg": float(tr.angle_deg[0]),
                                    "goal_active": bool(tr.goal_active[0]), "blown_up": bool(tr.blown_up[0])})
        return obs, float(tr.goal_reward[0]), bool(tr.terminated[0]), bool(tr.truncated[0]), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        import mujoco

        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.vec.model, 240, 320)
        self._renderer.update_scene(self.vec.sim_data(0), camera="front")
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _register() -> None:
    from pointing_task.registry import list_tasks

    list_tasks()  # registers the tasks, and with gymnasium


_register()
