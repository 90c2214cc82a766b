"""Experiment YAML: what differs from the registered defaults, checked strictly.

Top-level keys (all optional except ``name``):

    extends: recipes/amp.yaml   # (optional) a YAML whose keys this one overrides, path relative to this file
    name: amp_base              # run folder name
    model: amp                  # amp (this file's keys) or moglow (experiments/moglow_train.py)
    clusters: 1                 # 1: one policy on Pointing-All-v0; 3, 8, natural: one policy per cluster
    num_envs: 256
    iterations: 300             # PPO iterations per policy
    seed: 0
    env: {...}                  # PointingEnvCfg fields (phase_input, embodiment, goal_gate, ...)
    runner: {...}               # num_steps_per_env, save_interval
    algorithm: {...}            # PPO keyword arguments, and amp_cfg: {...} (rsl_amp.AMPConfig fields)
    actor: {...}                # rsl-rl MLPModel kwargs (hidden_dims, activation, obs_normalization, distribution_cfg)
    critic: {...}
    update_threads: 2           # torch threads for the update (collection always uses 1)
    validate_every: 0           # iterations between validations; the best is kept as policy.pt (0: the last)
    validation_targets: 64      # gestures per validation (experiments/validation.py)

An unknown key at any level is an error that names it. ``--set a.b=value`` overrides (value parsed
as YAML). :func:`resolve` returns the full rsl-rl train_cfg of every policy of the experiment.
"""

from __future__ import annotations

import copy
import inspect
from pathlib import Path

import yaml

from experiments.errors import ExperimentError  # noqa: F401  (re-exported: experiments.config.ExperimentError)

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


def _deep_merge(base: dict, over: dict) -> dict:
    """``base`` with ``over``'s keys on top; mappings merge key by key, anything else replaces."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def read_experiment_yaml(path: str | Path, _seen: tuple = ()) -> dict:
    """The raw mapping of an experiment file, with its ``extends:`` chain merged in (base first)."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError:
        raise ExperimentError(f"{path}: no such experiment file") from None
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ExperimentError(f"{path}: invalid YAML ({e})") from None
    except IsADirectoryError:
        raise ExperimentError(f"{path}: is a folder, not an experiment file") from None
    if not isinstance(raw, dict):
        raise ExperimentError(f"{path}: the top level must be a mapping")
    base = raw.pop("extends", None)
    if base is None:
        return raw
    if not isinstance(base, str) or not base:
        raise ExperimentError(f"{path}: extends must be a path to a YAML file, got {base!r}")
    base_path = (path.parent / base).resolve()
    if base_path in _seen:
        raise ExperimentError(f"{path}: extends {base!r} makes a cycle")
    return _deep_merge(read_experiment_yaml(base_path, _seen + (path.resolve(), base_path)), raw)


def load_experiment(path: str | Path, overrides: list[str] | None = None) -> dict:
    """The experiment dict (``extends`` and defaults merged, overrides applied, every key checked)."""
    path = Path(path)
    raw = read_experiment_yaml(path)
    for item in overrides or []:
        key, sep, value = item.partition("=")
        if not sep:
            raise ExperimentError(f"--set {item!r}: expected key=value")
        node = raw
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ExperimentError(f"--set {key}: {p} is not a mapping")
        node[parts[-1]] = yaml.safe_load(value)
    model = raw.pop("model", "amp")
    if model == "moglow":  # the supervised baseline has its own keys (experiments/moglow_train.py)
        from experiments.moglow_config import load_moglow_experiment

        return load_moglow_experiment({**raw, "model": model}, str(path))
    if model != "amp":
        raise ExperimentError(f"{path}: model must be 'amp' or 'moglow', got {model!r}")
    exp = _merge(DEFAULTS, raw, "", set(DEFAULTS))
    exp["runner"] = _merge(DEFAULTS["runner"], raw.get("runner", {}), "runner.", RUNNER_KEYS)
    exp["algorithm"] = _merge(DEFAULTS["algorithm"], raw.get("algorithm", {}), "algorithm.", _ppo_keys())
    for model in ("actor", "critic"):
        exp[model] = _merge(DEFAULTS[model], raw.get(model, {}), f"{model}.", MODEL_KEYS)
    if not exp["name"] or not isinstance(exp["name"], str):
        raise ExperimentError(f"{path}: 'name' (a string) is required")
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
        raise ExperimentError(f"{path}: {e}") from None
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
