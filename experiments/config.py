"""Experiment YAML: what differs from the registered defaults, checked strictly.

Top-level keys (all optional except ``name``):

    extends: recipes/amp.yaml   # (optional) a YAML whose keys this one overrides, path relative to this file
    name: amp_base              # run folder name
    model: amp                  # amp (this file's keys) or moglow (experiments/moglow_train.py)
    clusters: 1                 # 1: one policy on Pointing-All-v0; 3, 8, natural: one policy per cluster
    mirror_clusters: false      # train one policy per mirror pair of clusters; its twin gets it mirrored (needs env.mirror_left)
    num_envs: 256
    iterations: 300             # PPO iterations per policy
    seed: 0
    env: {...}                  # PointingEnvCfg fields (phase_input, embodiment, goal_gate, ...)
    runner: {...}               # num_steps_per_env, save_interval
    algorithm: {...}            # PPO keyword arguments, and amp_cfg: {...} (rsl_amp.AMPConfig fields)
    actor: {...}                # rsl-rl MLPModel kwargs (hidden_dims, activation, obs_normalization, distribution_cfg)
    critic: {...}
    update_threads: 2           # torch threads for the update (collection always uses 1)
    lr_final_fraction: 1.0      # PPO's learning rate decays linearly to this fraction of it by the last iteration (1: fixed)
    action_std_final: null      # the fixed action noise σ decays linearly from actor.distribution_cfg.init_std to this by the last iteration (null: fixed)
    input_noise_final: null     # the discriminator's instance noise decays linearly from amp_cfg.input_noise to this by the last iteration (null: fixed)
    validate_every: 0           # iterations between validations; the best is kept as policy.pt (0: the last)
    validation_targets: 64      # gestures per validation (experiments/validation.py)
    validation_region_fraction: null  # share of them drawn uniformly from the policy's dispatch region (null: env.target_region_fraction's)
    init_from: null             # warm start: a trained policy's run folder (or a model_*.pt); its kept actor, critic and discriminator start every policy (null: from scratch)

An unknown key at any level is an error that names it. ``--set a.b=value`` overrides (value parsed
as YAML). :func:`resolve` returns the full rsl-rl train_cfg of every policy of the experiment.
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from experiments.amp_config import DEFAULTS, task_ids, train_cfg  # noqa: F401  (re-exported)
from experiments.errors import ExperimentError  # noqa: F401  (re-exported: experiments.config.ExperimentError)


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
    from experiments.kinds import experiment_kind

    model = raw.pop("model", "amp")
    return experiment_kind(model, where=str(path)).load(raw, str(path))
