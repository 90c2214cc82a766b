"""The AMP experiment's keys: defaults, the strict check that names a bad key or value, and what an
AMP experiment resolves to (its tasks and each policy's rsl-rl train_cfg). The keys are listed in
``experiments/config.py``."""

from __future__ import annotations

import copy
import inspect

from experiments.errors import ExperimentError

DEFAULTS = {
    "name": None,
    "clusters": 1,
    "num_envs": 256,
    "iterations": 300,
    "seed": 0,
    "env": {},
    "runner": {"num_steps_per_env": 16, "save_interval": 50},
    "algorithm": {"class_name": "rsl_amp:AMPPPO", "num_learning_epochs": 4, "num_mini_batches": 4,
                  "clip_param": 0.2, "gamma": 0.99, "lam": 0.95, "value_loss_coef": 1.0, "entropy_coef": 0.0,
                  "learning_rate": 3e-4, "max_grad_norm": 1.0, "schedule": "adaptive", "desired_kl": 0.01,
                  "amp_cfg": {}},
    "actor": {"class_name": "MLPModel", "hidden_dims": [256, 128], "activation": "elu", "obs_normalization": True,
              "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3}},
    "critic": {"class_name": "MLPModel", "hidden_dims": [256, 128], "activation": "elu", "obs_normalization": True},
    "update_threads": 2,
    "validate_every": 0,
    "validation_targets": 64,
}
RUNNER_KEYS = {"num_steps_per_env", "save_interval"}
MODEL_KEYS = {"class_name", "hidden_dims", "activation", "obs_normalization", "distribution_cfg"}


def _merge(base: dict, over: dict, where: str, strict_keys: set | None) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if strict_keys is not None and k not in strict_keys:
            raise ExperimentError(f"unknown key {where}{k!r}; allowed: {sorted(strict_keys)}")
        out[k] = v
    return out


def _ppo_keys() -> set:
    from rsl_rl.algorithms import PPO

    return set(inspect.signature(PPO.__init__).parameters) - {"self", "actor", "critic", "storage", "device",
                                                               "multi_gpu_cfg"} | {"class_name", "amp_cfg"}


def load_amp_experiment(raw: dict, where: str) -> dict:
    """The AMP experiment dict: defaults merged, every key checked (``raw`` without ``model``)."""
    exp = _merge(DEFAULTS, raw, "", set(DEFAULTS))
    exp["runner"] = _merge(DEFAULTS["runner"], raw.get("runner", {}), "runner.", RUNNER_KEYS)
    exp["algorithm"] = _merge(DEFAULTS["algorithm"], raw.get("algorithm", {}), "algorithm.", _ppo_keys())
    for model in ("actor", "critic"):
        exp[model] = _merge(DEFAULTS[model], raw.get(model, {}), f"{model}.", MODEL_KEYS)
    if not exp["name"] or not isinstance(exp["name"], str):
        raise ExperimentError(f"{where}: 'name' (a string) is required")
    if str(exp["clusters"]) not in ("1", "3", "8", "natural"):
        raise ExperimentError(f"clusters must be 1, 3, 8 or natural, got {exp['clusters']!r}")
    for key in ("num_envs", "iterations", "validation_targets"):
        if not isinstance(exp[key], int) or exp[key] < 1:
            raise ExperimentError(f"{key} must be a positive integer, got {exp[key]!r}")
    if not isinstance(exp["validate_every"], int) or exp["validate_every"] < 0:
        raise ExperimentError(f"validate_every must be an integer ≥ 0, got {exp['validate_every']!r}")
    from pointing_task.registry import TaskError, make_env_cfg
    from rsl_amp import AMPConfig

    try:
        AMPConfig.from_dict({**exp["algorithm"]["amp_cfg"], "amp_dim": 1})  # checks its keys and choices
        make_env_cfg("Pointing-All-v0", **exp["env"])  # checks the env overrides
    except (ValueError, TaskError) as e:
        raise ExperimentError(f"{where}: {e}") from None
    exp["model"] = "amp"
    return exp


def task_ids(exp: dict) -> list[str]:
    """The task of each policy: all clips, or one per cluster of the partition."""
    from pointing_task.run_folder import experiment_tasks

    return experiment_tasks(exp["clusters"], exp["env"].get("dataset"))


def train_cfg(exp: dict) -> dict:
    """The rsl-rl train_cfg of one policy of the experiment."""
    return {"num_steps_per_env": exp["runner"]["num_steps_per_env"], "save_interval": exp["runner"]["save_interval"],
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": copy.deepcopy(exp["algorithm"]), "actor": copy.deepcopy(exp["actor"]),
            "critic": copy.deepcopy(exp["critic"]), "run_name": exp["name"]}
