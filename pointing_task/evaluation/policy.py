"""Physics-based systems: trained policies rolled out in the pointing environment, all targets at once.

``rollout_motions(policy, env, targets)`` resets one env per target (``reset_to``: the target exactly,
timing and initial pose from the nearest clip of the task), runs the deterministic policy until that
clip's end and records every keypoint (the model's sites) at the control rate; with the env's
``trim_lead_in``, the stand the nearest clip dropped comes first, as the start pose held still. The
gesture spans its clip, as GT-NN's (the clip itself) does: the episode's ``episode_margin_s`` past the
clip is a training device (time to settle while the rest reward pays), not part of the gesture, and a
retraction that is not done by the clip's end counts as not done. Ours (session 23): the margin's
0.5 s of standing still was 10 % of every gesture's windows in the Fréchet distance, where neither
the clips nor GT-NN have it (amp_pfnn_8: 3.3× GT-NN's with it, 2.4× without; docs/learner.md). ``PolicySystem``
loads the checkpoints of a ``pointing train`` run folder (one policy, or one per cluster) and sends
each target to the policy of its nearest training target's cluster (paper).
"""

from __future__ import annotations

import contextlib
import copy
import io
from pathlib import Path
from typing import Callable

import numpy as np
import torch
import yaml

from motions.humanoid import hinge_names, keypoint_names
from motions.kinematics import full_body_qpos_names
from pointing_task.evaluation.motion import Motion, System


def _full_body_qpos(env, qpos: np.ndarray) -> np.ndarray:
    """(T, nq_env) env qpos → (T, 37) full-body qpos (welded pelvis at rest, legs straight)."""
    if env.cfg.embodiment == "full_body":
        return qpos
    names = full_body_qpos_names()
    out = np.zeros((len(qpos), len(names)))
    out[:, 2], out[:, 3] = env.pelvis_rest[2], 1.0
    cols = [names.index(n) for n in hinge_names(env.model)]
    out[:, cols] = qpos
    return out


def rollout_motions(policy, env, targets: np.ndarray, hand: str | None = None,
                    progress: Callable[[float], None] | None = None, through_margin: bool = False) -> list[Motion]:
    """Roll the policy out for every target in parallel (``env.num_envs == len(targets)``) until each
    env's clip ends (``through_margin``: until its episode ends, the margin after the clip included);
    ``progress(fraction done)`` after each quarter of the steps."""
    obs = env.reset_to(targets)
    limit = env.episode_steps if through_margin else env.clip_steps
    steps = int(limit.max())
    names = keypoint_names(env.cfg.embodiment)
    site_ids = [env.model.site(n).id for n in names]
    keypoints = np.empty((steps + 1, env.num_envs, len(names), 3))
    qpos = np.empty((steps + 1, env.num_envs, env.model.nq))
    keypoints[0], qpos[0] = env.site_positions[:, site_ids], env.qpos
    for t in range(steps):
        with torch.inference_mode():
            actions = policy(obs)
        env.advance(actions)
        keypoints[t + 1], qpos[t + 1] = env.site_positions[:, site_ids], env.qpos
        obs = env.get_observations()
        if progress is not None and env.num_envs >= 50 and (t + 1) % max(1, steps // 4) == 0 and t + 1 < steps:
            progress((t + 1) / steps)  # large batches only: small ones take a second
    hands = env.clip_hands
    stand = np.rint(env.clip_lead_in_s * env.cfg.control_hz).astype(np.int64)

    def held(x: np.ndarray, i: int) -> np.ndarray:
        """Env i's frames, after its clip's dropped lead-in shown as the start pose held still."""
        x = x[:limit[i] + 1, i]
        return np.concatenate([np.repeat(x[:1], stand[i], axis=0), x]) if stand[i] else x.copy()

    return [Motion(held(keypoints, i), tuple(names), env.cfg.control_hz, hand or hands[i],
                   _full_body_qpos(env, held(qpos, i))) for i in range(env.num_envs)]


def checkpoint_iteration(path: str | Path) -> int:
    """The iteration of a ``model_<it>.pt`` checkpoint, from its name."""
    return int(Path(path).stem.split("_")[1])


def model_checkpoints(run: str | Path) -> list[Path]:
    """The ``model_<it>.pt`` checkpoints of a training folder, oldest iteration first."""
    return sorted(Path(run).glob("model_*.pt"), key=checkpoint_iteration)


def policy_checkpoint(run: str | Path) -> Path:
    """The checkpoint of a task folder that evaluation loads: always its kept ``policy.pt``
    (``pointing_task.run_folder``); a folder without one is not finished (RunNotFinished)."""
    from pointing_task.run_folder import RunFolder

    return RunFolder(run).checkpoint()


# the task and the machine decide these; everything else is replayed as the policy was trained
_NOT_REPLAYED = ("dataset", "num_clusters", "cluster", "nthread", "seed", "device")


def trained_env_overrides(config: dict) -> dict:
    """The env settings a policy was trained with (its config.yaml), so that later changes of the
    defaults do not change its observations: the experiment's overrides, plus every recorded
    ``env_cfg`` field except the task's and the machine's."""
    recorded = {k: v for k, v in config.get("env_cfg", {}).items() if k not in _NOT_REPLAYED}
    return {**recorded, **config["experiment"]["env"]}


def task_env(run: str | Path, num_envs: int):
    """A fresh env of a trained task folder, with the settings its policy was trained with."""
    from pointing_task.registry import make_vec_env

    config = yaml.safe_load((Path(run) / "config.yaml").read_text())
    return make_vec_env(config["task"], num_envs, **trained_env_overrides(config))


def load_actor(run: str | Path, env, checkpoint: str | Path | None = None):
    """The deterministic policy of a trained task folder, built for ``env`` (a :func:`task_env`): its
    kept ``policy.pt``, or ``checkpoint`` (one of its :func:`model_checkpoints`, for diagnostics)."""
    from rsl_rl.runners import OnPolicyRunner

    config = yaml.safe_load((Path(run) / "config.yaml").read_text())
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the resolved obs sets and models
        runner = OnPolicyRunner(env, copy.deepcopy(config["train_cfg"]), log_dir=None, device="cpu")
    path = policy_checkpoint(run) if checkpoint is None else Path(checkpoint)
    runner.load(str(path), load_cfg={"actor": True, "discriminator": False}, map_location="cpu")
    return runner.get_inference_policy()


def load_policy(run: str | Path, num_envs: int):
    """(policy, env) of a task folder of a ``pointing train`` run (or of the shipped policies)."""
    env = task_env(run, num_envs)
    return load_actor(run, env), env


class PolicySystem(System):
    """The policies of an experiment folder (``runs/<name>``), dispatched by nearest cluster."""

    kind = "physics"

    def __init__(self, run: str | Path):
        from pointing_task.run_folder import RunFolder, RunNotFinished

        folder = RunFolder(run)
        self.seed = folder.primary().name if folder.is_multi_seed() else None
        """A multi-seed run is one system per seed in the evaluation; alone (``pointing point``, the
        study's stimuli) it is its first seed's policies."""
        self.run = folder.primary()
        folder = RunFolder(self.run)
        expected = folder.expected_tasks()
        if not expected:
            raise FileNotFoundError(f"{self.run}: no trained policies (no */config.yaml); run `pointing train`")
        missing = folder.unfinished(expected)
        if missing:
            raise RunNotFinished(f"{self.run}: not finished: {', '.join(missing)} (no train.json or policy.pt); "
                                 "let training finish or `pointing train EXP --resume RUN`")
        self.tasks = {t: self.run / t for t in expected}
        exp = yaml.safe_load((self.tasks[expected[0]] / "config.yaml").read_text())["experiment"]
        self.num_clusters = exp["clusters"]
        self._policies: dict = {}
        self.progress: Callable[[str], None] | None = None
        """If set, called with a line of progress while :meth:`generate` rolls the policies out."""

    def describe(self) -> dict:
        """The run folder and, per policy, its training facts (train.json: iterations, samples, time, commit)."""
        import json

        policies = {}
        for task, folder in self.tasks.items():
            facts = folder / "train.json"
            policies[task] = json.loads(facts.read_text()) if facts.exists() else {}
        return {"run": str(self.run), "clusters": self.num_clusters, "policies": policies,
                **({"seed": self.seed} if self.seed else {})}

    def generate(self, targets: np.ndarray) -> list[Motion]:
        from pointing_task.clusters import nearest_cluster
        from pointing_task.registry import cluster_task_id

        targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
        if str(self.num_clusters) == "1":
            labels = np.zeros(len(targets), dtype=int)
        else:
            labels = np.atleast_1d(nearest_cluster(targets, self.num_clusters))
        out: list[Motion | None] = [None] * len(targets)
        clusters = np.unique(labels)
        for n, k in enumerate(clusters, start=1):
            task = cluster_task_id(int(k), "natural" if self.num_clusters == "natural" else int(self.num_clusters))
            if task not in self.tasks:
                raise FileNotFoundError(f"{self.run}: no policy for {task}")
            idx = np.flatnonzero(labels == k)
            env = task_env(self.tasks[task], len(idx))  # sized to the targets
            if task not in self._policies:  # one load per policy
                self._policies[task] = load_actor(self.tasks[task], env)
            label = f"policy {n}/{len(clusters)} ({len(idx)} targets)"
            report = None if self.progress is None else (lambda fraction, label=label: self.progress(
                f"{label} {fraction:.0%}"))
            for i, motion in zip(idx, rollout_motions(self._policies[task], env, targets[idx], progress=report)):
                out[i] = motion
            if self.progress is not None:
                self.progress(f"{label} done")
        return out
