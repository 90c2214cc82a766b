"""Fan-out: every (policy × seed) of an AMP experiment as an independent job, on a local process
pool or on a Ray cluster (``pointing train EXP.yaml --seeds N --workers W [--ray ADDRESS]``).

* **Jobs.** Seed k trains with the experiment's ``seed + k`` into ``<out>/<name>/seed<k>/<task>/``;
  with one seed the run keeps its one-seed layout, ``<out>/<name>/<task>/``. A job is the
  ordinary one-policy training (:func:`experiments.train.train_task`), checkpoints and keep-best
  included, so a killed fan-out resumes job by job (``--resume``: finished jobs are kept, the rest
  continue from their checkpoints or start).
* **Threads.** W workers on C cores get ``max(1, C // W)`` threads each, for torch (collection and
  the update) and the physics (``env.nthread``), so that workers × threads ≤ cores; 2-core machines oversubscribed
  with 2 torch threads per process ran 20× slower (README).
* **Local** workers are spawned processes (``concurrent.futures``, the ``spawn`` start method:
  torch and MuJoCo state is not forked). **Ray** (``--ray auto`` or ``--ray ADDRESS``; the optional
  extra ``pip install -e ".[ray]"``) runs each job as a task asking for its threads as CPUs; the
  cluster's scheduler places them (docs/scaling.md). Either way the jobs share nothing but the run
  folder, and the parent prints one line per job done (``jobs 3/16 done``).
* **Failures.** A job that raises is reported by name with its error; the others finish; the
  command's exit status is the number of failed jobs.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import sys
import traceback
from pathlib import Path
from typing import Callable

from experiments.errors import ExperimentError


@dataclasses.dataclass(frozen=True)
class Job:
    """One policy of one seed."""

    task: str
    seed_index: int
    run: Path
    """The task's run folder."""

    @property
    def name(self) -> str:
        return f"seed{self.seed_index}/{self.task}"


def seed_root(out: str | os.PathLike, exp: dict, seed_index: int, seeds: int) -> Path:
    """The folder of one seed's policies: ``out/<name>/seed<k>`` (``out/<name>`` with one seed)."""
    root = Path(out) / exp["name"]
    return root if seeds == 1 else root / f"seed{seed_index}"


def plan_jobs(exp: dict, out: str | os.PathLike, seeds: int) -> list[Job]:
    """Every (seed, task) job of the experiment, seeds outermost."""
    from experiments.amp_config import trained_task_ids

    if seeds < 1:
        raise ExperimentError(f"--seeds must be at least 1, got {seeds}")
    return [Job(task, k, seed_root(out, exp, k, seeds) / task) for k in range(seeds)
            for task in trained_task_ids(exp)]  # a mirror twin comes with its source's job


def job_experiment(exp: dict, job: Job, threads: int) -> dict:
    """The experiment as the job trains it: its seed, no more update threads than it has, and that
    many physics threads (``env.nthread``; 0, every core, would oversubscribe)."""
    exp = copy.deepcopy(exp)
    exp["seed"] = int(exp["seed"]) + job.seed_index
    exp["update_threads"] = max(1, min(int(exp["update_threads"]), threads))
    exp["env"] = {**exp["env"], "nthread": threads}
    return exp


def threads_per_worker(workers: int, cores: int | None = None) -> int:
    """Threads per worker so that workers × threads ≤ cores (at least 1)."""
    cores = cores or os.cpu_count() or 1
    return max(1, cores // max(1, workers))


def _set_threads(threads: int) -> None:
    """In a worker, before torch or MuJoCo do any work."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)
    import torch

    torch.set_num_threads(threads)


def run_job(exp: dict, job: Job, threads: int, resume: bool, device: str = "cpu") -> dict:
    """Train one job (in a worker); returns its train.json facts."""
    from experiments.train import iterations_done, train_task

    _set_threads(threads)
    exp = job_experiment(exp, job, threads)
    return train_task(exp, job.task, job.run, resume=resume and iterations_done(job.run) > 0, bar=False,
                      device=device)


def _job_or_error(exp: dict, job: Job, threads: int, resume: bool,
                  device: str = "cpu") -> tuple[dict | None, str | None]:
    """:func:`run_job`, with its failure as (None, one line + traceback) instead of raising (so that a
    pool or Ray returns it as a value and the other jobs go on)."""
    try:
        return run_job(exp, job, threads, resume, device), None
    except Exception as e:  # noqa: BLE001  (every failure is the job's, reported by name)
        return None, f"{type(e).__name__}: {e}\n{traceback.format_exc()}"


def pending(jobs: list[Job], exp: dict) -> list[Job]:
    """The jobs that still have iterations to train (``--resume``); a finished one whose mirror twin
    is missing (killed in between) gets its twin written here."""
    from experiments.amp_config import mirror_twins
    from experiments.train import iterations_done, write_twins
    from pointing_task.run_folder import RunFolder

    todo = [j for j in jobs if iterations_done(j.run) < exp["iterations"]
            or not RunFolder(j.run.parent).is_finished([j.task])]
    twins = mirror_twins(exp)
    for j in jobs:
        if j not in todo and not RunFolder(j.run.parent).is_finished([t for t, s in twins.items() if s == j.task]):
            write_twins(exp, j.task, j.run)
    return todo


def run_jobs(exp: dict, jobs: list[Job], workers: int, ray_address: str | None = None, resume: bool = False,
             report: Callable[[str], None] | None = None,
             device: str = "cpu") -> tuple[dict[str, dict], dict[str, str]]:
    """Run the jobs, ``workers`` at a time; ({job name: facts}, {job name: error}) once all are done
    (``device``: every job's learner, ``"cpu"`` or ``"cuda"``)."""
    return run_pooled([(exp, job, resume) for job in jobs], workers, ray_address, report, device,
                      label=lambda exp, job: job.name)


def run_pooled(work: list[tuple[dict, Job, bool]], workers: int, ray_address: str | None = None,
               report: Callable[[str], None] | None = None, device: str = "cpu",
               label: Callable[[dict, Job], str] | None = None) -> tuple[dict[str, dict], dict[str, str]]:
    """Run (experiment, job, resume) items of one or several experiments in one pool, ``workers`` at a
    time, in the order given (``pointing main --train`` gives the longest first, so that no worker
    idles behind one experiment's last job); results keyed by ``label`` (default
    ``<experiment>/<job name>``)."""
    if workers < 1:
        raise ExperimentError(f"--workers must be at least 1, got {workers}")
    report = report or (lambda line: print(line, file=sys.stderr, flush=True))
    label = label or (lambda exp, job: f"{exp['name']}/{job.name}")
    threads = threads_per_worker(workers)
    results: dict[str, dict] = {}
    failures: dict[str, str] = {}

    def done(name: str, outcome: tuple[dict | None, str | None]) -> None:
        facts, error = outcome
        if error is None:
            results[name] = facts
        else:
            failures[name] = error
        report(f"jobs {len(results) + len(failures)}/{len(work)} done ({name}: "
               + ("kept iteration {}".format(facts["kept_iteration"]) if error is None
                  else "FAILED, " + error.splitlines()[0]) + ")")

    if ray_address is not None:
        _run_on_ray(work, threads, ray_address, done, device, label)
    elif workers == 1:
        for exp, job, resume in work:
            done(label(exp, job), _job_or_error(exp, job, threads, resume, device))
    else:
        import concurrent.futures

        with local_pool(workers) as pool:
            futures = {pool.submit(_job_or_error, exp, job, threads, resume, device): label(exp, job)
                       for exp, job, resume in work}
            for future in concurrent.futures.as_completed(futures):
                try:
                    outcome = future.result()
                except Exception as e:  # noqa: BLE001  (the worker process itself died)
                    outcome = (None, f"{type(e).__name__}: the worker died ({e})")
                done(futures[future], outcome)
    return results, failures


def local_pool(workers: int):
    """A process pool of ``workers`` spawned workers that end when this process does: a parent killed
    by a signal runs no clean-up, and its workers would train on, unseen, on the cores of whatever
    runs next (session 24: two orphans of a stopped run halved a later run's speed for half an hour)."""
    import concurrent.futures
    import multiprocessing

    return concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                                  initializer=_die_with_parent, initargs=(os.getpid(),))


def _die_with_parent(parent: int, poll_s: float = 1.0) -> None:
    """In a pool worker: exit at once when the process that started the pool is gone (its parent
    is then no longer ``parent``)."""
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _run_on_ray(work: list[tuple[dict, Job, bool]], threads: int, address: str,
                done: Callable[[str, tuple], None], device: str, label: Callable[[dict, Job], str]) -> None:
    """Each job a Ray task with ``threads`` CPUs; ``address`` is ``auto``, ``local`` (start one on this
    machine) or a cluster's ``ray://host:port`` / ``host:port``."""
    try:
        import ray
    except ImportError:
        raise ExperimentError('--ray needs Ray: pip install -e ".[ray]" (docs/scaling.md)') from None
    if not ray.is_initialized():
        ray.init(address=None if address == "local" else address, log_to_driver=False,
                 runtime_env={"env_vars": {"OMP_NUM_THREADS": str(threads), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}})
    gpus = {"num_gpus": 1} if device == "cuda" else {}
    remote = ray.remote(num_cpus=threads, max_retries=0, **gpus)(_job_or_error)
    refs = {remote.remote(exp, job, threads, resume, device): label(exp, job) for exp, job, resume in work}
    while refs:
        ready, _ = ray.wait(list(refs), num_returns=1)
        name = refs.pop(ready[0])
        try:
            outcome = ray.get(ready[0])
        except Exception as e:  # noqa: BLE001  (the task's worker died)
            outcome = (None, f"{type(e).__name__}: the Ray task died ({e})")
        done(name, outcome)
