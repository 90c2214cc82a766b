"""The pointing task: environment, rewards, clusters, registry and evaluation (built on ``motions``).

Entry points::

    pointing_task.make_vec_env("Pointing-Cluster3-v0", 256, embodiment="full_body")  # rsl-rl VecEnv
    pointing_task.build_model("upper_body")                                            # its MjModel
    pointing_task.list_tasks()
    gymnasium.make("Pointing-Cluster3-v0")            # after importing pointing_task
"""

from pointing_task.clusters import nearest_cluster
from pointing_task.model import build_model
from pointing_task.registry import get_task, list_tasks, make_env_cfg, make_vec_env, register_task

__all__ = ["build_model", "get_task", "list_tasks", "make_env_cfg", "make_vec_env", "nearest_cluster",
           "register_task"]

list_tasks()  # registers the tasks, with gymnasium too, so gymnasium.make works after the import
