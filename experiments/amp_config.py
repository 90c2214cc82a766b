"""The AMP experiment's keys: defaults, the strict check that names a bad key or value, and what an
AMP experiment resolves to (its tasks and each policy's rsl-rl train_cfg). The keys are listed in
``experiments/config.py``."""

from __future__ import annotations

import copy
import functools
import inspect
import math

from experiments.errors import ExperimentError
from experiments.schema import NAME_PATTERN, dataclass_fields, strict_model, validate  # noqa: F401  (NAME_PATTERN re-exported)

DEFAULTS = {
    "name": None,
    "clusters": 1,
    "mirror_clusters": False,
    "num_envs": 256,
    "iterations": 300,
    "seed": 0,
    "env": {},
    "runner": {"num_steps_per_env": 16, "save_interval": 50},
    # only where we differ from rsl-rl's PPO defaults (5 epochs, entropy 0.01, lr 1e-3); the others
    # (4 mini-batches, clip 0.2, γ 0.99, λ 0.95, adaptive schedule, desired KL 0.01, …) are rsl-rl's own
    "algorithm": {"class_name": "rsl_amp:AMPPPO", "num_learning_epochs": 4, "entropy_coef": 0.0,
                  "learning_rate": 3e-4, "amp_cfg": {}},
    "actor": {"class_name": "MLPModel", "hidden_dims": [256, 128], "activation": "elu", "obs_normalization": True,
              "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3}},
    "critic": {"class_name": "MLPModel", "hidden_dims": [256, 128], "activation": "elu", "obs_normalization": True},
    "update_threads": 2,
    "lr_final_fraction": 1.0,
    "action_std_final": None,
    "input_noise_final": None,
    "validate_every": 0,
    "validation_targets": 64,
    "validation_region_fraction": None,
    "init_from": None,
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


SECTIONS = ("env", "runner", "algorithm", "actor", "critic")


@functools.lru_cache(maxsize=1)
def experiment_model():
    """The typed schema of an AMP experiment (after defaults are merged): every section and value."""
    from typing import Any, Literal

    import pydantic
    from rsl_rl.algorithms import PPO

    from pointing_task.config import PointingEnvCfg
    from rsl_amp import AMPConfig

    ppo = {n: (p.annotation, p.default) for n, p in inspect.signature(PPO.__init__).parameters.items()
           if n in _ppo_keys() and p.annotation is not inspect.Parameter.empty}
    amp = strict_model("amp_cfg", dataclass_fields(AMPConfig, skip=("amp_dim", "amp_steps")))
    algorithm = strict_model("algorithm", {**ppo, "class_name": (str, ...), "amp_cfg": (amp, ...)})
    model = strict_model("model", {"class_name": (str, ...), "hidden_dims": (list[pydantic.PositiveInt], ...),
                                     "activation": (str, "elu"), "obs_normalization": (bool, True),
                                     "distribution_cfg": (dict[str, Any] | None, None)})
    runner = strict_model("runner", {"num_steps_per_env": (pydantic.PositiveInt, ...),
                                      "save_interval": (pydantic.PositiveInt, ...)})
    env = strict_model("env", dataclass_fields(PointingEnvCfg))
    return strict_model("experiment", {
        "name": (pydantic.constr(pattern=NAME_PATTERN), ...), "clusters": (Literal[1, 3, 8, "natural"], ...),
        "mirror_clusters": (bool, ...),
        "num_envs": (pydantic.PositiveInt, ...), "iterations": (pydantic.PositiveInt, ...),
        "seed": (pydantic.NonNegativeInt, ...), "env": (env, ...), "runner": (runner, ...),
        "algorithm": (algorithm, ...), "actor": (model, ...), "critic": (model, ...),
        "update_threads": (pydantic.PositiveInt, ...),
        "lr_final_fraction": (pydantic.confloat(gt=0.0, le=1.0), ...),
        "action_std_final": (pydantic.confloat(gt=0.0, le=1.0) | None, ...),
        "input_noise_final": (pydantic.confloat(ge=0.0, le=10.0) | None, ...),
        "validate_every": (pydantic.NonNegativeInt, ...),
        "validation_targets": (pydantic.PositiveInt, ...),
        "validation_region_fraction": (pydantic.confloat(ge=0.0, le=1.0) | None, ...),
        "init_from": (str | None, ...)})


def load_amp_experiment(raw: dict, where: str) -> dict:
    """The AMP experiment dict: defaults merged, every key, type and value checked (``raw`` without
    ``model``)."""
    for section in SECTIONS:
        if section in raw and not isinstance(raw[section], dict):
            raise ExperimentError(f"{where}: {section} must be a mapping, got {raw[section]!r}")
    if "amp_cfg" in raw.get("algorithm", {}) and not isinstance(raw["algorithm"]["amp_cfg"], dict):
        raise ExperimentError(f"{where}: algorithm.amp_cfg must be a mapping, got {raw['algorithm']['amp_cfg']!r}")
    exp = _merge(DEFAULTS, raw, "", set(DEFAULTS))
    exp["runner"] = _merge(DEFAULTS["runner"], raw.get("runner", {}), "runner.", RUNNER_KEYS)
    exp["algorithm"] = _merge(DEFAULTS["algorithm"], raw.get("algorithm", {}), "algorithm.", _ppo_keys())
    for model in ("actor", "critic"):
        exp[model] = _merge(DEFAULTS[model], raw.get(model, {}), f"{model}.", MODEL_KEYS)
    if not exp["name"] or not isinstance(exp["name"], str):
        raise ExperimentError(f"{where}: 'name' (a string) is required")
    validate(experiment_model(), exp, where)
    if exp["lr_final_fraction"] < 1.0 and exp["algorithm"].get("schedule", "adaptive") != "fixed":
        raise ExperimentError(f"{where}: lr_final_fraction < 1 needs algorithm.schedule: fixed (the adaptive "
                              "schedule sets the learning rate itself)")
    if exp["action_std_final"] is not None and exp["actor"]["distribution_cfg"].get("learn_std", True):
        raise ExperimentError(f"{where}: action_std_final needs actor.distribution_cfg.learn_std: false (a "
                              "learned σ is PPO's to set)")
    from pointing_task.registry import TaskError, make_env_cfg
    from rsl_amp import AMPConfig

    try:
        AMPConfig.from_dict({**exp["algorithm"]["amp_cfg"], "amp_dim": 1})  # checks its keys and choices
        env_cfg = make_env_cfg("Pointing-All-v0", **exp["env"])  # checks the env overrides
    except (ValueError, TaskError) as e:
        raise ExperimentError(f"{where}: {e}") from None
    if exp["mirror_clusters"]:
        if not env_cfg.mirror_left:
            raise ExperimentError(f"{where}: mirror_clusters needs env.mirror_left: true (a cluster's mirror is "
                                  "the same problem only when left-hand episodes are shown mirrored)")
        if _partners(exp) is None:
            raise ExperimentError(f"{where}: mirror_clusters: the {exp['clusters']}-cluster partition of the "
                                  "dataset is not mirror-symmetric (some cluster's mirror images are not one "
                                  "cluster); train every cluster (mirror_clusters: false)")
    exp["model"] = "amp"
    return exp


def learning_rate_at(exp: dict, iteration: int) -> float:
    """The PPO learning rate of ``iteration`` (0-based): ``algorithm.learning_rate`` decayed linearly to
    ``lr_final_fraction`` of it at the experiment's last iteration (1.0: fixed)."""
    lr = float(exp["algorithm"]["learning_rate"])
    return lr * (1.0 - (1.0 - float(exp["lr_final_fraction"])) * _schedule_progress(exp, iteration))


def _schedule_progress(exp: dict, iteration: int) -> float:
    """How far ``iteration`` (0-based) is through the experiment, 0 at the first, 1 at the last and after."""
    last = max(int(exp["iterations"]) - 1, 1)
    return min(max(iteration, 0), last) / last


def action_std_at(exp: dict, iteration: int) -> float:
    """The policy's fixed action noise σ for the rollout of ``iteration`` (0-based):
    ``actor.distribution_cfg.init_std`` decayed linearly to ``action_std_final`` at the experiment's
    last iteration (None: fixed)."""
    start = float(exp["actor"]["distribution_cfg"].get("init_std", 1.0))
    if exp["action_std_final"] is None:
        return start
    return start + (float(exp["action_std_final"]) - start) * _schedule_progress(exp, iteration)


def input_noise_at(exp: dict, iteration: int) -> float:
    """The discriminator's instance noise (``amp_cfg.input_noise``) for the update of ``iteration``
    (0-based), decayed linearly to ``input_noise_final`` at the experiment's last iteration (None: fixed)."""
    start = float(exp["algorithm"]["amp_cfg"].get("input_noise", 0.0))
    if exp["input_noise_final"] is None:
        return start
    return start + (float(exp["input_noise_final"]) - start) * _schedule_progress(exp, iteration)


def apply_noise_schedules(runner, exp: dict, iteration: int) -> None:
    """Set the action noise (``action_std_final``) and the discriminator's instance noise
    (``input_noise_final``) of an rsl-rl runner for ``iteration``'s rollout and update; fixed ones
    are left as they are."""
    if exp["action_std_final"] is not None:
        set_action_std(runner, action_std_at(exp, iteration))
    if exp["input_noise_final"] is not None:
        runner.alg.amp_cfg.input_noise = input_noise_at(exp, iteration)


def set_action_std(runner, std: float) -> None:
    """Set the fixed σ of an rsl-rl runner's Gaussian actor (``learn_std: false``)."""
    dist = runner.alg.actor.distribution
    if getattr(dist, "std_type", "scalar") == "log":
        dist.log_std_param.data.fill_(math.log(std))
    else:
        dist.std_param.data.fill_(std)


def task_ids(exp: dict) -> list[str]:
    """The task of each policy: all clips, or one per cluster of the partition."""
    from pointing_task.run_folder import experiment_tasks

    return experiment_tasks(exp["clusters"], exp["env"].get("dataset"))


def _partners(exp: dict):
    """The partition's mirror partner of each cluster (``TargetClusters.mirror_partners``), or None."""
    from pointing_task.clusters import load_clusters

    dataset = exp["env"].get("dataset")
    clusters = load_clusters(dataset) if dataset else load_clusters()
    return clusters.mirror_partners("natural" if exp["clusters"] == "natural" else int(exp["clusters"]))


def mirror_twins(exp: dict) -> dict[str, str]:
    """{twin task: the task whose policy it is} with ``mirror_clusters``: of each mirror pair of
    clusters (k, partner k) the lower k trains and the other gets its policy, as the same problem
    mirrored (``pointing_task.symmetry``; ``experiments.train.write_mirror_twin``). Empty without."""
    if not exp.get("mirror_clusters") or str(exp["clusters"]) == "1":
        return {}
    tasks = task_ids(exp)
    partner = _partners(exp)
    return {tasks[k]: tasks[int(p)] for k, p in enumerate(partner) if p < k}


def trained_task_ids(exp: dict) -> list[str]:
    """The tasks whose policies are trained (:func:`task_ids` less the mirror twins)."""
    twins = mirror_twins(exp)
    return [t for t in task_ids(exp) if t not in twins]


def train_cfg(exp: dict) -> dict:
    """The rsl-rl train_cfg of one policy of the experiment."""
    return {"num_steps_per_env": exp["runner"]["num_steps_per_env"], "save_interval": exp["runner"]["save_interval"],
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": copy.deepcopy(exp["algorithm"]), "actor": copy.deepcopy(exp["actor"]),
            "critic": copy.deepcopy(exp["critic"]), "run_name": exp["name"]}
