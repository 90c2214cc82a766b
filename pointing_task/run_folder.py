"""One training run on disk, and the one rule for what of it is evaluated.

A run folder (``runs/<experiment>/``, or a shipped ``experiments/policies/<experiment>/``) holds either

* an **AMP** experiment: one task folder per policy, ``<task>/config.yaml`` (written when its
  training starts), ``<task>/train.json`` (written when it ends) and ``<task>/policy.pt`` (the kept
  iteration's actor, written at each new best validation); or
* a **MoGlow** model: ``config.yaml``, ``train.json`` and ``moglow.pt`` at its top.

A run is **finished** when every policy its experiment names has all three files (MoGlow: all three
at the top). Evaluation, ``pointing main`` and ``pointing ship`` use finished runs only, and an AMP
policy is always evaluated from its kept ``policy.pt``, never from the newest ``model_<it>.pt``
(those are training checkpoints, for ``--resume``). This module imports nothing above
``pointing_task``: training, evaluation and the CLI all use it.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml

SHIPPED_POLICIES = Path(__file__).resolve().parents[1] / "experiments" / "policies"
"""The trained policies that come with the repository (``experiments/policies/<experiment>/``)."""
CONFIG_FILE = "config.yaml"
FACTS_FILE = "train.json"
POLICY_FILE = "policy.pt"
"""The inference-only checkpoint of a trained AMP policy: the kept iteration's actor."""
MOGLOW_FILE = "moglow.pt"
"""A MoGlow run's model (weights, metadata and sampling temperature)."""


class RunNotFinished(FileNotFoundError):
    """A run folder (or one of its policies) that training has not finished."""


class RunFolder:
    """A run folder (module docstring)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r})"

    @property
    def is_moglow(self) -> bool:
        """Whether this is a MoGlow run (a model at the top, no task folders)."""
        return (self.path / MOGLOW_FILE).exists() or self._top_config().get("model") == "moglow"

    def _top_config(self) -> dict:
        config = self.path / CONFIG_FILE
        if not config.is_file():
            return {}
        try:
            data = yaml.safe_load(config.read_text()) or {}
        except yaml.YAMLError:
            return {}
        return (data.get("experiment") or data) if isinstance(data, dict) else {}

    def task_folders(self) -> dict[str, Path]:
        """{task id: folder} of every policy whose training has started (it has a config.yaml)."""
        return {p.parent.name: p.parent for p in sorted(self.path.glob(f"*/{CONFIG_FILE}"))}

    def is_multi_seed(self) -> bool:
        """Whether this is a multi-seed run: ``seed<k>`` folders and no task folder of its own."""
        return bool(self.seed_folders()) and not self.task_folders()

    def primary(self) -> Path:
        """The folder a single system loads: the first seed's of a multi-seed run, else this one."""
        return self.seed_folders()[0] if self.is_multi_seed() else self.path

    def expected_tasks(self) -> list[str] | None:
        """The task ids the run's experiment trains (from a task's recorded config; a multi-seed run's
        first seed), or None if no policy has started."""
        if self.is_multi_seed():
            return RunFolder(self.primary()).expected_tasks()
        folders = self.task_folders()
        if not folders:
            return None
        config = yaml.safe_load((next(iter(folders.values())) / CONFIG_FILE).read_text())
        exp = config["experiment"]
        return experiment_tasks(exp["clusters"], exp.get("env", {}).get("dataset"))

    def policy_finished(self, task: str) -> bool:
        folder = self.path / task
        return all((folder / f).is_file() for f in (CONFIG_FILE, FACTS_FILE, POLICY_FILE))

    def seed_folders(self) -> list[Path]:
        """The ``seed<k>`` folders of a multi-seed run (``pointing train --seeds N``), by k; empty for a
        one-seed run."""
        seeds = [p for p in self.path.glob("seed*") if p.is_dir() and p.name[4:].isdigit()]
        return sorted(seeds, key=lambda p: int(p.name[4:]))

    def is_finished(self, tasks: list[str] | None = None) -> bool:
        """Whether every policy of ``tasks`` (default: the experiment's) is finished, or the MoGlow
        model is."""
        if self.is_moglow:
            return all((self.path / f).is_file() for f in (CONFIG_FILE, FACTS_FILE, MOGLOW_FILE))
        if self.is_multi_seed():  # every seed
            return all(RunFolder(seed).is_finished(tasks) for seed in self.seed_folders())
        tasks = tasks if tasks is not None else self.expected_tasks()
        return bool(tasks) and all(self.policy_finished(t) for t in tasks)

    def unfinished(self, tasks: list[str] | None = None) -> list[str]:
        """The policies of ``tasks`` (default: the experiment's) that are not finished (``seed<k>/<task>``
        in a multi-seed run)."""
        if self.is_multi_seed():
            return [f"{seed.name}/{t}" for seed in self.seed_folders() for t in RunFolder(seed).unfinished(tasks)]
        tasks = tasks if tasks is not None else (self.expected_tasks() or [])
        return [t for t in tasks if not self.policy_finished(t)]

    def checkpoint(self, task: str | None = None) -> Path:
        """What evaluation loads: the kept ``policy.pt`` of ``task`` (AMP; ``None`` when this folder is
        itself a task folder), or the MoGlow model. Raises :class:`RunNotFinished` if absent."""
        if self.is_moglow:
            path = self.path / MOGLOW_FILE
        else:
            path = (self.path / task if task else self.path) / POLICY_FILE
        if not path.is_file():
            raise RunNotFinished(f"{path.parent}: not finished (no {path.name}); training is still running or was "
                                 "interrupted (`pointing train EXP --resume RUN` continues it)")
        return path


def experiment_tasks(clusters, dataset: str | os.PathLike | None = None) -> list[str]:
    """The task id of each policy of an experiment with ``clusters`` (1, 3, 8 or "natural")."""
    from pointing_task.clusters import load_clusters
    from pointing_task.registry import cluster_task_id

    if str(clusters) == "1":
        return ["Pointing-All-v0"]
    num = "natural" if clusters == "natural" else int(clusters)
    part = (load_clusters(dataset) if dataset else load_clusters()).partition(num)
    return [cluster_task_id(k, num) for k in range(part.num_clusters)]
