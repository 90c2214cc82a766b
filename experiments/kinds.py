"""Experiment kinds: what an experiment YAML's ``model:`` selects, as one class each.

A kind knows how to **load** (check) its keys, **train** a run, tell whether a run folder is
**finished**, **ship** a run, and build the evaluation **system** of a run. Everything that used to
ask ``exp.get("model") == "moglow"`` asks the kind instead, and the experiments themselves are
discovered (:func:`discover_experiments`): a new YAML in ``experiments/`` is trained and evaluated
by ``pointing main --experiments NAME`` with no list to edit.

============  =====================================================================================
``amp``       PPO + AMP policies, one per task (``experiments/amp_config.py``, ``experiments/train.py``)
``moglow``    the MoGlow baseline, one model (``experiments/moglow_config.py``, ``experiments/moglow_train.py``)
============  =====================================================================================
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from experiments.errors import ExperimentError
from pointing_task.run_folder import SHIPPED_POLICIES, RunFolder

EXPERIMENTS_DIR = Path(__file__).resolve().parent
"""Where the shipped experiment YAMLs live (``recipes/`` below it holds shared bases, not experiments)."""
PAPER_EXPERIMENTS = ("amp_no_runtime", "amp_base", "amp_pfnn_1", "amp_pfnn_3", "amp_pfnn_8", "moglow")
"""What ``pointing main`` trains or loads and evaluates by default: the paper's systems."""


class ExperimentKind:
    """The interface (module docstring)."""

    model = ""

    def load(self, raw: dict, where: str) -> dict:
        """The checked experiment dict of a raw YAML mapping (``model`` removed)."""
        raise NotImplementedError

    def train(self, exp: dict, out: str | os.PathLike, resume: str | os.PathLike | None = None,
              verbose: bool = False, workers: int = 1, device: str = "cpu") -> list[dict]:
        """Train (or continue) the run ``out/<name>``; the train.json facts of what was trained
        (``verbose``: the learner's own per-iteration output too; ``workers``: its parts at a time,
        where it has several; ``device``: the learner's, ``"cpu"`` or ``"cuda"``, where it has one)."""
        raise NotImplementedError

    def finished(self, folder: str | os.PathLike, exp: dict) -> bool:
        """Whether ``folder`` holds this experiment finished (``pointing_task.run_folder``)."""
        raise NotImplementedError

    def interrupted(self, folder: str | os.PathLike, exp: dict) -> bool:
        """Whether ``folder`` holds an unfinished run of this very experiment with a checkpoint to
        resume from (training was killed or stopped)."""
        folder = Path(folder)
        return folder.is_dir() and not self.finished(folder, exp) and any(
            _same_experiment(config, exp) for config in self.resumable_configs(folder))

    def resumable_configs(self, folder: Path) -> list[Path]:
        """The config.yaml of each part of a run in ``folder`` that has a checkpoint."""
        raise NotImplementedError

    def ship(self, run: str | os.PathLike, dest: str | os.PathLike) -> list[Path]:
        from experiments.train import ship_run

        return ship_run(run, dest)

    def system(self, name: str, run: str | os.PathLike):
        """The evaluation system of a finished run."""
        from pointing_task.evaluation.systems import system_from_run

        return system_from_run(name, run)


class AMPExperiment(ExperimentKind):
    model = "amp"

    def load(self, raw: dict, where: str) -> dict:
        from experiments.amp_config import load_amp_experiment

        return load_amp_experiment(raw, where)

    def train(self, exp, out, resume=None, verbose=False, workers=1, device="cpu"):
        if workers > 1:  # the policies side by side (experiments/fanout.py)
            out = Path(resume).parent if resume is not None else Path(out)
            jobs, results = _fan_out(exp, out, 1, workers, resume is not None, device)
            return [results.get(j.name) or _train_json(j.run) for j in jobs]
        from experiments.train import train_experiment

        return train_experiment(exp, out, resume=resume, verbose=verbose, device=device)

    def finished(self, folder, exp):
        from experiments.amp_config import task_ids

        run = RunFolder(folder)
        return not run.is_moglow and run.is_finished(task_ids(exp))

    def resumable_configs(self, folder):
        return [task / "config.yaml" for task in sorted(folder.iterdir())
                if task.is_dir() and any(task.glob("model_*.pt"))]


class MoGlowExperiment(ExperimentKind):
    model = "moglow"

    def load(self, raw, where):
        from experiments.moglow_config import load_moglow_experiment

        return load_moglow_experiment({**raw, "model": self.model}, where)

    def train(self, exp, out, resume=None, verbose=False, workers=1, device="cpu"):  # one model
        if device != "cpu":
            raise ExperimentError(f"{exp['name']}: MoGlow trains on the CPU here; --device {device} is for AMP")
        from experiments.moglow_train import train_moglow

        return [train_moglow(exp, out, resume=resume)]

    def finished(self, folder, exp):
        run = RunFolder(folder)
        return run.is_moglow and run.is_finished()

    def resumable_configs(self, folder):
        from moglow.checkpoint import CHECKPOINT

        return [folder / "config.yaml"] if (folder / CHECKPOINT).exists() else []


def _train_json(run: Path) -> dict:
    import json

    return json.loads((run / "train.json").read_text())


def _same_experiment(config: Path, exp: dict) -> bool:
    """Whether a run's config.yaml was written for ``exp`` (as YAML stores it)."""
    import yaml

    try:
        saved = yaml.safe_load(config.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(saved, dict) and saved.get("experiment") == yaml.safe_load(yaml.safe_dump(exp, sort_keys=False))


KINDS = {kind.model: kind for kind in (AMPExperiment(), MoGlowExperiment())}


def experiment_kind(model: str | dict, where: str = "") -> ExperimentKind:
    """The kind of a ``model:`` value, or of a loaded experiment dict."""
    if isinstance(model, dict):
        model = model.get("model", "amp")
    if model not in KINDS:
        raise ExperimentError(f"{where + ': ' if where else ''}model must be one of {sorted(KINDS)}, got {model!r}")
    return KINDS[model]


def discover_experiments(folder: str | os.PathLike = EXPERIMENTS_DIR) -> dict[str, Path]:
    """{name: path} of every experiment YAML directly in ``folder`` (file stem = experiment name)."""
    return {p.stem: p for p in sorted(Path(folder).glob("*.yaml"))}


def experiment_path(name_or_path: str) -> Path:
    """An experiment given by name (``experiments/<name>.yaml``) or by a path to a YAML file."""
    if name_or_path.endswith((".yaml", ".yml")) or os.sep in name_or_path:
        path = Path(name_or_path)
        if not path.is_file():
            raise ExperimentError(f"{path}: no such experiment file")
        return path
    known = discover_experiments()
    if name_or_path not in known:
        raise ExperimentError(f"no experiment {name_or_path!r} in {EXPERIMENTS_DIR}; available: {', '.join(known)}")
    return known[name_or_path]


def _fan_out(exp: dict, out: str | os.PathLike, seeds: int, workers: int, only_pending: bool,
             device: str = "cpu") -> tuple[list, dict]:
    """Every (policy × seed) job of the experiment under ``out`` (``only_pending``: those not finished,
    resumed from their checkpoints), ``workers`` at a time; (all the jobs, {job name: facts} of those
    run). A failed job is an :class:`ExperimentError` naming each."""
    from experiments.fanout import pending, plan_jobs, run_jobs

    jobs = plan_jobs(exp, out, seeds)
    todo = pending(jobs, exp) if only_pending else jobs
    if not todo:
        return jobs, {}
    results, failures = run_jobs(exp, todo, workers, resume=only_pending, device=device)
    _raise_failures(f"{exp['name']}: ", failures, len(todo))
    return jobs, results


def _raise_failures(prefix: str, failures: dict[str, str], total: int) -> None:
    """An :class:`ExperimentError` naming each failed job with its error's first line, if any failed."""
    if failures:
        raise ExperimentError(f"{prefix}{len(failures)} of {total} jobs failed: " +
                              "; ".join(f"{name}: {error.splitlines()[0]}" for name, error in failures.items()))


def train_pooled(exps: list[dict], out: str | os.PathLike, workers: int, seeds: int = 1,
                 device: str = "cpu") -> list[str]:
    """``pointing main --train --workers W``: every (policy × seed) job of every AMP experiment in
    ``exps`` in one pool of W workers, the longest (most iterations) first, so that no worker waits
    behind one experiment's last policy (a one-policy variant alone would leave W − 1 workers idle).
    An experiment warm-started from another of ``exps`` (``init_from: <name>``) trains in a later wave,
    once that one's policies are in. An interrupted run of the same experiment continues from its
    checkpoints. The names of the experiments trained; a failed job is an :class:`ExperimentError`
    naming each."""
    amp = [exp for exp in exps if experiment_kind(exp).model == "amp"]
    names = {exp["name"] for exp in amp}
    done: set[str] = set()
    while len(done) < len(amp):  # waves: an experiment warm-started from another (init_from) after it
        wave = [exp for exp in amp if exp["name"] not in done and init_dependency(exp, names) in done | {None}]
        if not wave:
            raise ExperimentError("init_from: the experiments start from each other in a cycle: "
                                  + ", ".join(sorted(names - done)))
        _train_wave(wave, out, workers, seeds, device)
        done |= {exp["name"] for exp in wave}
    return [exp["name"] for exp in amp]


def with_init_sources(exps: list[dict], load) -> tuple[list[dict], list[str]]:
    """``exps`` with, before them, every experiment of ``experiments/`` that one of them starts from
    (``init_from: <name>``) and that is not among them, recursively, each read by ``load(path)``
    (``experiments.config.load_experiment``, which imports this module); (all of them, the added
    names). ``pointing main --train`` trains the added ones (in ``out``) and evaluates only the given ones."""
    known = discover_experiments()
    out, added = list(exps), []
    names = {exp["name"] for exp in out}
    todo = list(exps)
    while todo:
        init = todo.pop().get("init_from")
        if init in known and init not in names:
            source = load(known[init])
            out.insert(0, source)
            added.insert(0, init)
            names.add(init)
            todo.append(source)
    return out, added


def init_dependency(exp: dict, names: set[str]) -> str | None:
    """The experiment among ``names`` whose trained policy ``exp`` starts from (``init_from``), if any."""
    init = exp.get("init_from")
    return init if init in names and init != exp["name"] else None


def _train_wave(amp: list[dict], out: str | os.PathLike, workers: int, seeds: int, device: str) -> None:
    from experiments.fanout import pending, plan_jobs, run_pooled

    work = []
    for exp in amp:
        kind = experiment_kind(exp)
        jobs = plan_jobs(exp, out, seeds)
        if seeds == 1 and kind.interrupted(Path(out) / exp["name"], exp):
            print(f"{exp['name']}: resuming the interrupted run in {Path(out) / exp['name']}", file=sys.stderr,
                  flush=True)
            work += [(exp, job, True) for job in pending(jobs, exp)]
        else:
            work += [(exp, job, False) for job in jobs]
    work.sort(key=lambda item: -int(item[0]["iterations"]))  # stable: each experiment's policies in order
    if work:
        print(f"{len(work)} AMP job(s) of {len({e['name'] for e, _, _ in work})} experiment(s) on {workers} "
              f"local worker(s)", file=sys.stderr, flush=True)
        _, failures = run_pooled(work, workers, device=device)
        _raise_failures("", failures, len(work))


def _train_or_load_seeds(exp: dict, out: str | os.PathLike, train: bool, workers: int, seeds: int) -> tuple[Path, bool]:
    """:func:`train_or_load` of an AMP experiment with several seeds: the jobs of ``out/<name>/seed<k>/``
    that are not finished (all of them with ``train``) run, checkpointed ones resumed."""
    _, results = _fan_out(exp, out, seeds, workers, only_pending=not train)
    return Path(out) / exp["name"], bool(results)


def train_or_load(exp: dict, out: str | os.PathLike, shipped: str | os.PathLike | None = None,
                  train: bool = False, workers: int = 1, seeds: int = 1) -> tuple[Path, bool]:
    """The run folder of the experiment and whether it was trained now: ``out/<name>`` if finished
    there, else the shipped folder (default ``experiments/policies/<name>``) if finished, else train
    into ``out/<name>`` (always when ``train``). An interrupted run of the same experiment in
    ``out/<name>`` is resumed from its checkpoints, not started again. ``workers``: policies trained
    side by side (experiments/fanout.py); ``seeds`` > 1: an AMP experiment's seeds in
    ``out/<name>/seed<k>/``, trained where missing, or the shipped policies if they have that many
    seeds and nothing of the experiment is in ``out``."""
    kind = experiment_kind(exp)
    local = Path(out) / exp["name"]
    shipped = Path(shipped) if shipped is not None else SHIPPED_POLICIES / exp["name"]
    if seeds > 1 and kind.model == "amp":
        if not train and not local.exists() and len(RunFolder(shipped).seed_folders()) == seeds \
                and kind.finished(shipped, exp):
            return shipped, False  # the shipped policies have these seeds
        return _train_or_load_seeds(exp, out, train, workers, seeds)
    if kind.interrupted(local, exp):
        print(f"{exp['name']}: resuming the interrupted run in {local}", file=sys.stderr, flush=True)
        kind.train(exp, out, resume=local, workers=workers)
        return local, True
    if not train:
        for folder in (local, shipped):
            if kind.finished(folder, exp):
                return folder, False
    kind.train(exp, out, workers=workers)
    return local, True
