"""The pointing task: environment, rewards, clusters, registry and evaluation (built on ``motions``).

Entry points::

    pointing_task.make_vec_env("Pointing-Cluster3-v0", 256, embodiment="full_body")  # rsl-rl VecEnv
    pointing_task.build_model("upper_body")                                            # its MjModel
    pointing_task.list_tasks()
    import pointing_task.gym_env; gymnasium.make("Pointing-Cluster3-v0")              # gymnasium

Importing the package does no work: the names above load their modules on first use, and the tasks
are registered (from the dataset's clusters.json, with gymnasium too) the first time the registry is
asked, or when ``pointing_task.gym_env`` is imported.
"""

import importlib

_LAZY = {"build_model": "pointing_task.model", "nearest_cluster": "pointing_task.clusters",
         **{name: "pointing_task.registry" for name in ("get_task", "list_tasks", "make_env_cfg", "make_vec_env",
                                                        "register_task")}}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pointing_task' has no attribute {name!r}")
