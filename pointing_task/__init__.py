"""The pointing task: environment, rewards, clusters, registry and evaluation (built on ``motions``)."""

from motions.humanoid import build_model  # noqa: F401  (the task's model is the motions humanoid)
