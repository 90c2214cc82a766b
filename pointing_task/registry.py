"""Task registry: one record per task ID, each carrying its environment config factory.

IDs (independent of the learner; the version is bumped when observation or reward meaning changes):

* ``Pointing-All-v0``: every training clip (the 1-cluster partition).
* ``Pointing-Cluster<k>-v0``: cluster k of the natural MeanShift partition of the shipped dataset.
* ``Pointing-K<n>-Cluster<k>-v0``: cluster k of the n-cluster partition (n = 3, 8: the paper's
  AMP-pfnn ablation; n = 1 is ``Pointing-All-v0``).

The same IDs are registered with gymnasium (single environments, :mod:`pointing_task.gym_env`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable

from pointing_task.clusters import REQUESTED_COUNTS, load_clusters
from pointing_task.config import PointingEnvCfg

VERSION = "v0"


class TaskError(KeyError):
    """An unknown task ID or a bad override."""

    def __str__(self) -> str:  # KeyError quotes its message; this one is read by people
        return str(self.args[0])


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """A registered task."""

    task_id: str
    """The ID, e.g. ``Pointing-Cluster3-v0``."""
    description: str
    """One line for ``pointing tasks``."""
    make_cfg: Callable[[], PointingEnvCfg]
    """Returns a fresh default config of the task."""


_TASKS: dict[str, TaskSpec] = {}


def register_task(spec: TaskSpec) -> None:
    """Add a task; a duplicate ID is an error."""
    if spec.task_id in _TASKS:
        raise TaskError(f"task {spec.task_id!r} is already registered")
    _TASKS[spec.task_id] = spec


def cluster_task_id(cluster: int, num_clusters: int | str = "natural") -> str:
    """The task ID of one cluster of a partition."""
    if str(num_clusters) == "1":
        return f"Pointing-All-{VERSION}"
    if num_clusters == "natural":
        return f"Pointing-Cluster{cluster}-{VERSION}"
    return f"Pointing-K{num_clusters}-Cluster{cluster}-{VERSION}"


@functools.lru_cache(maxsize=None)
def _register_defaults() -> None:
    register_task(TaskSpec(f"Pointing-All-{VERSION}", "all training clips", PointingEnvCfg))
    clusters = load_clusters()
    for key in ("natural",) + tuple(str(k) for k in REQUESTED_COUNTS if k > 1):
        part = clusters.partition(key)
        num = "natural" if key == "natural" else int(key)
        for k in range(part.num_clusters):
            label = "natural MeanShift partition" if key == "natural" else f"{key}-cluster partition"
            register_task(TaskSpec(cluster_task_id(k, num), f"cluster {k} of the {label}",
                                   functools.partial(PointingEnvCfg, num_clusters=num, cluster=k)))
    _register_gymnasium()


def _register_gymnasium() -> None:
    import gymnasium

    for task_id in _TASKS:
        if task_id not in gymnasium.registry:
            gymnasium.register(id=task_id, entry_point="pointing_task.gym_env:PointingGymEnv",
                               kwargs={"task_id": task_id}, disable_env_checker=True)


def list_tasks() -> list[str]:
    """Every registered task ID, in registration order."""
    _register_defaults()
    return list(_TASKS)


def get_task(task_id: str) -> TaskSpec:
    """The record of a task ID."""
    _register_defaults()
    if task_id not in _TASKS:
        raise TaskError(f"unknown task {task_id!r}; `pointing tasks` lists the {len(_TASKS)} registered ones")
    return _TASKS[task_id]


def make_env_cfg(task_id: str, **overrides) -> PointingEnvCfg:
    """A fresh config of the task with fields replaced (an unknown field is an error naming it)."""
    cfg = get_task(task_id).make_cfg()
    fields = {f.name for f in dataclasses.fields(cfg)}
    for key in overrides:
        if key not in fields:
            raise TaskError(f"unknown override {key!r} for {task_id}; PointingEnvCfg fields: {sorted(fields)}")
    return dataclasses.replace(cfg, **overrides).check()


def make_vec_env(task_id: str, num_envs: int, **overrides):
    """The rsl-rl ``VecEnv`` of a task: ``make_vec_env("Pointing-Cluster3-v0", 256, embodiment="full_body")``."""
    from pointing_task.env import PointingVecEnv

    return PointingVecEnv(make_env_cfg(task_id, **overrides), num_envs)
