"""What several benchmarks share: an AMP training runner built and warmed up from an experiment, and
writing a result as JSON (atomically, as every output of the project is)."""

from __future__ import annotations

import copy
import json
from pathlib import Path


def amp_runner(experiment: str, task: str, sets: list[str]):
    """(experiment dict, VecEnv, OnPolicyRunner) of one task of an AMP experiment on the CPU, with the
    experiment's update threads and one warm-up iteration done (numba compile, allocations)."""
    from rsl_rl.runners import OnPolicyRunner

    from experiments.config import load_experiment, train_cfg
    from experiments.train import use_update_threads
    from pointing_task import make_vec_env

    exp = load_experiment(experiment, sets)
    env = make_vec_env(task, exp["num_envs"], seed=0, **exp["env"])
    runner = OnPolicyRunner(env, copy.deepcopy(train_cfg(exp)), log_dir=None, device="cpu")
    use_update_threads(runner, exp["update_threads"])
    runner.learn(1)
    return exp, env, runner


def write_json(path: str | Path, doc: dict) -> None:
    """``doc`` as indented JSON at ``path``, written to a temporary name and renamed."""
    from motions.clip import atomic_write_bytes

    atomic_write_bytes(Path(path), (json.dumps(doc, indent=1) + "\n").encode())
