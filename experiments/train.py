"""``pointing train EXP.yaml``: one AMP policy per task of the experiment, with rsl-rl's runner.

Run folder ``OUT/<name>/<task id>/``: ``config.yaml`` (the resolved experiment and train_cfg),
TensorBoard events and ``model_<it>.pt`` checkpoints (rsl-rl), ``policy.onnx`` (exported at the end),
``policy.pt`` (the kept iteration: the best validation score, experiments/validation.py; the last
iteration without validation), ``train.json`` (wall-clock, samples, commit, validations). ``--resume`` continues from a run folder's newest
checkpoint up to the experiment's ``iterations`` in all; checkpoints are atomic and carry the
validations, so a run killed at any moment (``kill -9`` included) resumes consistently, losing at
most one save interval. Collection runs on one torch thread, the update on ``update_threads``.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import logging
import os
import shutil
import sys
import time
import warnings
from pathlib import Path

import torch
import yaml

from experiments.amp_config import (apply_noise_schedules, learning_rate_at, mirror_twins, task_ids,
                                   trained_task_ids, train_cfg)
from experiments.errors import ExperimentError, git_commit
from experiments.schema import NAME_PATTERN
from experiments.validation import PolicyValidator
from pointing_task.run_folder import POLICY_FILE, RunFolder  # the one rule for what is evaluated


def use_update_threads(runner, threads: int, record: dict | None = None, on_update=None) -> None:
    """Run the algorithm's update on ``threads`` torch threads and everything else on one.

    The update is compute-bound and gains from two cores; rollout inference on two threads collapses
    10–50× when the other core is busy. ``record``, if given, receives each update's loss dict;
    ``on_update()`` is called after each update (once per iteration: validation, the progress bar).
    With ``rsl_amp.AMPPPO`` this uses its documented seam (``update_threads``, ``update_hooks``); a
    stock rsl-rl algorithm (the benchmarks' PPO) gets its ``update`` wrapped the same way.
    """
    def hook(losses: dict) -> None:
        if record is not None:
            record.update(losses)
        if on_update is not None:
            on_update()

    from rsl_amp import AMPPPO

    if isinstance(runner.alg, AMPPPO):
        runner.alg.update_threads = threads
        runner.alg.update_hooks.append(hook)
        return
    update = runner.alg.update

    def update_with_threads():
        torch.set_num_threads(threads)
        try:
            losses = update()
        finally:
            torch.set_num_threads(1)
        hook(losses)
        return losses

    runner.alg.update = update_with_threads


def learn_more(runner, iterations: int, continuing: bool, random_start: bool = False) -> None:
    """``runner.learn(iterations)`` after earlier iterations (or a loaded checkpoint) without repeating
    an index: rsl-rl's learn() starts at the last finished iteration, so move one past it first."""
    if continuing:
        runner.current_learning_iteration += 1
    runner.learn(iterations, init_at_random_ep_len=random_start)


DISCRIMINATOR_STATS = ("amp_acc_policy", "amp_acc_expert", "amp_logit_policy", "amp_logit_expert")
"""What train.json records of the discriminator at each validation (the mean over the iterations since
the one before): its accuracy on policy and on expert pairs and its mean logits on each (rsl_amp)."""



def save_policy(runner, path: Path, iteration: int) -> None:
    """Write the actor alone (what evaluation needs; ~1/6 of a full checkpoint) of ``iteration``,
    atomically. (The iteration is passed: inside an update rsl-rl's ``current_learning_iteration``
    still names the one before.)"""
    _write_actor(path, runner.alg.get_policy().state_dict(), iteration)


def ship_run(run: str | Path, dest: str | Path) -> list[Path]:
    """Copy the inference files (config.yaml, train.json, policy.pt, training curves) of every task of an
    experiment run folder (or of a MoGlow run) into ``dest``, replaced atomically: what ``experiments/policies/`` holds."""
    run = Path(run)
    folder = RunFolder(run)
    if folder.is_moglow:  # a MoGlow run: one model, no per-task folders
        if not folder.is_finished():
            raise ExperimentError(f"{run}: the MoGlow run is not finished (needs config.yaml, train.json, moglow.pt)")
        return _ship_files(run, Path(dest), {".": ("config.yaml", "train.json", "moglow.pt")})
    tasks = folder.expected_tasks()
    if not tasks:
        raise ExperimentError(f"{run}: no trained policies (no */config.yaml)")
    missing = folder.unfinished(tasks)
    if missing:
        raise ExperimentError(f"{run}: not finished: {', '.join(missing)} (needs config.yaml, train.json and "
                              f"{POLICY_FILE})")
    subs = [f"{seed.name}/" for seed in folder.seed_folders()] if folder.is_multi_seed() else [""]
    return _ship_files(run, Path(dest), {f"{sub}{t}": ("config.yaml", "train.json", POLICY_FILE)
                                         for sub in subs for t in tasks})


def _ship_files(run: Path, dest: Path, files: dict[str, tuple[str, ...]]) -> list[Path]:
    """Copy ``files`` ({subfolder: names}) and each subfolder's training curves (``curves.csv``, every
    5th step of its TensorBoard scalars) to ``dest`` atomically."""
    from motions.clip import replace_folder, staging_folder


    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(dest)
    try:
        from pointing_task.evaluation.report import CURVES, read_curves

        for sub, names in files.items():
            (tmp / sub).mkdir(parents=True, exist_ok=True)
            for name in names:
                shutil.copy2(run / sub / name, tmp / sub / name)
            if any((run / sub).glob("events.out.tfevents.*")):  # the training curves, compact, for the report
                read_curves(run / sub, every=5).to_csv(tmp / sub / CURVES, float_format="%.5g")
            elif (run / sub / CURVES).is_file():  # a shipped policy shipped again keeps its curves
                shutil.copy2(run / sub / CURVES, tmp / sub / CURVES)
        replace_folder(tmp, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return [(dest / sub).resolve() if sub == "." else dest / sub for sub in files]


def latest_checkpoint(run: Path) -> Path:
    from pointing_task.evaluation.policy import model_checkpoints

    ckpts = model_checkpoints(run)
    if not ckpts:
        raise ExperimentError(f"{run}: no model_*.pt checkpoint to resume from")
    return ckpts[-1]


def _training_runner_class():
    """rsl-rl's OnPolicyRunner with checkpoints that survive a kill (built lazily: rsl-rl is heavy)."""
    from rsl_rl.runners import OnPolicyRunner

    class TrainingRunner(OnPolicyRunner):
        """Checkpoints are written atomically (a temp file, then a rename) and carry the training's own
        state in ``infos["training"]`` (every validation so far, the kept one and its actor, the
        wall-clock), so a run killed at any moment resumes from its last checkpoint consistently. On a
        resume (``purge_from``), TensorBoard is told to drop what the killed process logged after it."""

        progress = None
        """() -> dict: the training state to store in each checkpoint."""
        purge_from: int | None = None
        """The first iteration the resumed run logs again (TensorBoard purges that step and later)."""

        def save(self, path: str, infos: dict | None = None) -> None:
            infos = {**(infos or {}), **({"training": self.progress()} if self.progress is not None else {})}
            tmp = f"{path}.tmp-{os.getpid()}"
            super().save(tmp, infos)
            os.replace(tmp, path)

        def learn(self, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
            if self.purge_from is not None:
                init = self.logger.init_logging_writer

                def init_and_purge() -> None:
                    init()
                    _purge_tensorboard(self.logger.writer, self.purge_from)

                self.logger.init_logging_writer = init_and_purge
            super().learn(num_learning_iterations, init_at_random_ep_len=init_at_random_ep_len)

    return TrainingRunner


def _purge_tensorboard(writer, step: int) -> None:
    """Mark a restart at ``step`` in a new events file: TensorBoard (and ``read_curves``) then drop the
    earlier files' events at ``step`` and after, as ``SummaryWriter(purge_step=step)`` does."""
    if writer is None or not hasattr(writer, "file_writer"):
        return
    from tensorboard.compat.proto.event_pb2 import Event, SessionLog

    writer.file_writer.add_event(Event(step=step, file_version="brain.Event:2"))
    writer.file_writer.add_event(Event(step=step, session_log=SessionLog(status=SessionLog.START)))


class _Progress:
    """What a task's training has found so far: every validation, the kept one (and its actor), the
    wall-clock of earlier processes; stored in each checkpoint and restored on resume."""

    def __init__(self, state: dict | None = None):
        state = state or {}
        self.validations: list[dict] = list(state.get("validations", []))
        self.kept: dict = dict(state.get("kept", {}))
        self.kept_actor: dict | None = state.get("kept_actor")
        self.earlier_seconds: float = float(state.get("seconds", 0.0))
        self.init_checkpoint: str | None = state.get("init_checkpoint")  # init_from's, kept across a resume
        self.started = time.perf_counter()

    def seconds(self) -> float:
        return self.earlier_seconds + time.perf_counter() - self.started

    def state(self) -> dict:
        return {"validations": self.validations, "kept": self.kept, "kept_actor": self.kept_actor,
                "seconds": self.seconds(), "init_checkpoint": self.init_checkpoint}


def _resume(runner, run: Path, device: str = "cpu") -> _Progress:
    """Load the newest checkpoint of ``run`` into ``runner``; restore the training state it carries and
    a ``policy.pt`` consistent with it (the kill may have come after a new best that the checkpoint
    does not know of); remove temp files a kill left."""
    for stale in run.glob("model_*.pt.tmp-*"):
        stale.unlink(missing_ok=True)
    infos = runner.load(str(latest_checkpoint(run)), map_location=device) or {}
    progress = _Progress(infos.get("training"))
    if progress.kept_actor is not None:
        policy = run / POLICY_FILE
        current = torch.load(policy, weights_only=False)["iter"] if policy.exists() else None
        if current != progress.kept["iteration"]:
            _write_actor(policy, progress.kept_actor, progress.kept["iteration"])
    runner.purge_from = runner.current_learning_iteration + 1
    return progress


def init_source(value: str, run: Path) -> Path:
    """Where ``init_from`` points for the policy trained into ``run``: an existing checkpoint or run
    folder as given, or an experiment's name: that experiment's one trained policy beside this one, of
    the same seed (``<out>/<value>/<task>``, or ``<out>/<value>/seed<k>/<task>`` when ``run`` is in a
    seed folder: experiments/fanout.py's layout)."""
    import re

    path = Path(value)
    if path.exists():
        return path
    if not re.fullmatch(NAME_PATTERN, value):  # a name has no "/"
        raise ExperimentError(f"init_from {value}: no such checkpoint or run folder")
    seed_root = run.parent
    seeded = re.fullmatch(r"seed\d+", seed_root.name) is not None
    base = seed_root.parent.parent / value / seed_root.name if seeded else seed_root.parent / value
    tasks = sorted(d for d in base.iterdir() if (d / "train.json").is_file()) if base.is_dir() else []
    if len(tasks) != 1:
        out = base.parent.parent if seeded else base.parent
        raise ExperimentError(f"init_from {value}: needs that experiment's one finished policy in {base} "
                              f"(found {len(tasks)}); train it first: pointing train experiments/{value}.yaml "
                              f"--out {out}" + (" --seeds N" if seeded else ""))
    return tasks[0]


def warm_start(runner, source: str | Path, device: str = "cpu") -> Path:
    """Start ``runner``'s networks from a trained policy (``init_from``): its actor, critic (with their
    observation normalisers), discriminator and AMP normaliser, not its optimisers or iteration count.
    ``source`` is a ``model_*.pt`` checkpoint, or a policy's run folder: then the checkpoint at (or
    first after) its kept iteration, with the kept actor of its ``policy.pt``. Returns the checkpoint."""
    from pointing_task.evaluation.policy import checkpoint_iteration, model_checkpoints

    source = Path(source)
    kept = None  # the kept policy.pt of a run folder: {"actor_state_dict", "iter", ...}
    if source.is_dir():
        ckpts = model_checkpoints(source)
        if not ckpts:
            raise ExperimentError(f"init_from {source}: no model_*.pt checkpoint in the folder")
        policy = source / POLICY_FILE
        kept = torch.load(policy, weights_only=False, map_location=device) if policy.exists() else None
        after = [c for c in ckpts if kept is not None and checkpoint_iteration(c) >= kept["iter"]]
        ckpt = after[0] if after else ckpts[-1]
    elif source.is_file():
        ckpt = source
    else:
        raise ExperimentError(f"init_from {source}: no such checkpoint or run folder")
    try:
        runner.load(str(ckpt), load_cfg={"actor": True, "critic": True, "discriminator": True}, map_location=device)
        if kept is not None:
            runner.alg.get_policy().load_state_dict(kept["actor_state_dict"])
    except (RuntimeError, KeyError) as e:  # another observation layout or network shape
        raise ExperimentError(f"init_from {ckpt}: does not fit this experiment's networks ({e})") from None
    return ckpt


def _write_actor(path: Path, actor_state: dict, iteration: int) -> None:
    """A ``policy.pt``: the actor's state dict and its iteration, written atomically."""
    from motions.clip import atomic_write_bytes

    buf = io.BytesIO()
    actor_state = {k: v.detach().cpu() for k, v in actor_state.items()}  # loadable where there is no GPU
    torch.save({"actor_state_dict": actor_state, "iter": int(iteration), "infos": None}, buf)
    atomic_write_bytes(Path(path), buf.getvalue())


def iterations_done(run: Path) -> int:
    """Iterations a task folder has trained (its newest checkpoint's plus one; 0 without one)."""
    from pointing_task.evaluation.policy import checkpoint_iteration, model_checkpoints

    ckpts = model_checkpoints(run)
    return checkpoint_iteration(ckpts[-1]) + 1 if ckpts else 0


def _quiet(verbose: bool):
    """rsl-rl's model dumps, per-iteration tables and the ONNX exporter's messages: shown with
    ``verbose``, else dropped (the progress bar on stderr and the summary line stay)."""
    if verbose:
        return contextlib.nullcontext()
    stack = contextlib.ExitStack()
    stack.enter_context(contextlib.redirect_stdout(stack.enter_context(open(os.devnull, "w"))))
    stack.enter_context(warnings.catch_warnings())
    warnings.simplefilter("ignore")
    onnx = logging.getLogger("torch.onnx")  # the exporter logs "torchvision is not installed" lines
    level = onnx.level
    onnx.setLevel(logging.ERROR)
    stack.callback(onnx.setLevel, level)
    return stack


def train_task(exp: dict, task_id: str, run: Path, resume: bool = False, verbose: bool = False,
               bar: bool = True, device: str = "cpu") -> dict:
    """Train (or continue) one policy up to ``exp["iterations"]`` in all; return its train.json facts
    (``bar``: the per-iteration progress bar on stderr; fan-out workers go without; ``device``: where
    the learner runs, ``"cpu"`` or ``"cuda"``; the env, validation and saved policies stay on the CPU)."""
    with _quiet(verbose):
        return _train_task(exp, task_id, run, resume, bar, device)


def _train_task(exp: dict, task_id: str, run: Path, resume: bool, show_bar: bool = True,
                device: str = "cpu") -> dict:
    from tqdm import tqdm

    from pointing_task import make_vec_env

    torch.manual_seed(exp["seed"])
    env = make_vec_env(task_id, exp["num_envs"], seed=exp["seed"], **exp["env"])
    cfg = train_cfg(exp)
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.yaml").write_text(yaml.safe_dump({"experiment": exp, "task": task_id, "train_cfg": cfg,
                                                     "env_cfg": env.cfg.__dict__}, sort_keys=False))
    runner = _training_runner_class()(env, copy.deepcopy(cfg), log_dir=str(run), device=device)
    progress = _resume(runner, run, device) if resume else _Progress()
    if not resume and exp["init_from"]:
        progress.init_checkpoint = str(warm_start(runner, init_source(exp["init_from"], run), device))
    runner.progress = progress.state
    first = runner.current_learning_iteration + 1 if resume else 0
    total = exp["iterations"] - first
    if total < 1:
        raise ExperimentError(f"{run}: already trained {first} iterations, the experiment's {exp['iterations']}; "
                              f"--set iterations=N (the total) to train further")
    commit = git_commit()
    validator = PolicyValidator(task_id, exp, exp["validation_targets"]) if exp["validate_every"] else None
    done = 0
    losses: dict = {}  # the latest update's loss dict (use_update_threads fills it)
    disc_sums: dict = {}  # the discriminator's statistics summed since the last validation
    disc_count = 0

    def set_learning_rate(iteration: int) -> None:
        """PPO's learning rate for the update of ``iteration`` (``lr_final_fraction``; fixed at 1.0)."""
        lr = learning_rate_at(exp, iteration)
        runner.alg.learning_rate = lr
        for group in runner.alg.optimizer.param_groups:
            group["lr"] = lr

    if exp["lr_final_fraction"] < 1.0:
        set_learning_rate(first)
    apply_noise_schedules(runner, exp, first)  # the noise of the next rollout and update (a resumed run's too)

    def after_update() -> None:
        """Tick the bar; every validate_every iterations score the policy and keep the best
        (experiments/validation.py), with the discriminator's mean statistics since the last validation."""
        nonlocal done, disc_sums, disc_count
        done += 1
        iteration = first + done - 1
        bar.update(1)
        if exp["lr_final_fraction"] < 1.0:
            set_learning_rate(iteration + 1)
        apply_noise_schedules(runner, exp, iteration + 1)
        for key in DISCRIMINATOR_STATS:
            if key in losses:
                disc_sums[key] = disc_sums.get(key, 0.0) + float(losses[key])
        disc_count += 1
        if validator is None or (iteration + 1) % exp["validate_every"]:
            return
        disc = {key: value / disc_count for key, value in disc_sums.items()}
        disc_sums, disc_count = {}, 0
        scores = {"iteration": iteration, **validator(runner), **disc}
        runner.alg.train_mode()  # get_inference_policy() switched to eval mode; learning goes on
        progress.validations.append(scores)
        if runner.logger.writer is not None:
            for key in ("score", "mean_r_pt", "retracted_fraction", "wrist_accel_rms_mps2"):
                runner.logger.writer.add_scalar(f"Validation/{key}", scores[key], iteration)
            runner.logger.writer.flush()  # the curves on disk keep up with the validations
        if not progress.kept or scores["score"] > progress.kept["score"]:
            progress.kept = scores
            progress.kept_actor = {k: v.detach().cpu().clone() for k, v in runner.alg.get_policy().state_dict().items()}
            save_policy(runner, run / POLICY_FILE, iteration)
        bar.set_postfix(r_pt=f"{scores['mean_r_pt']:.3f}", back=f"{scores['retracted_fraction']:.2f}",
                        kept=progress.kept["iteration"])

    # one learn() call per process: rsl-rl opens a new TensorBoard events file at every call
    with tqdm(total=exp["iterations"], initial=first, desc=task_id, unit="it", file=sys.stderr,
              disable=not show_bar) as bar:
        use_update_threads(runner, exp["update_threads"], record=losses, on_update=after_update)
        learn_more(runner, total, continuing=resume, random_start=not resume)
    runner.export_policy_to_onnx(str(run), "policy.onnx")
    if not progress.kept:  # no validation: the last iteration
        save_policy(runner, run / POLICY_FILE, runner.current_learning_iteration)
    iterations = runner.current_learning_iteration + 1
    facts = {"task": task_id, "iterations": iterations, "seconds": progress.seconds(),
             "samples": iterations * exp["num_envs"] * exp["runner"]["num_steps_per_env"], "commit": commit,
             "kept_iteration": progress.kept.get("iteration", runner.current_learning_iteration),
             "kept": progress.kept, "validations": progress.validations}
    if exp["init_from"]:  # the checkpoint it started from (a resumed run: from the checkpoints' state)
        facts["init_checkpoint"] = progress.init_checkpoint
    (run / "train.json").write_text(json.dumps(facts, indent=1) + "\n")
    write_twins(exp, task_id, run)
    return facts


def write_twins(exp: dict, task_id: str, run: Path) -> None:
    """With ``mirror_clusters``: give each mirror twin of ``task_id`` the trained policy of ``run``."""
    for twin, source in mirror_twins(exp).items():
        if source == task_id:
            write_mirror_twin(run, run.parent / twin, twin)


def write_mirror_twin(source: Path, dest: Path, twin_task: str) -> None:
    """The task folder of a mirror twin (``mirror_clusters``): the source's kept ``policy.pt``, its
    ``config.yaml`` for the twin's task, and its ``train.json`` marked ``mirror_of`` (with no time or
    samples of its own: the report's sums count the training once). The twin's env shows each
    episode to the policy mirrored where the source's did not and the other way round
    (``mirror_left``), so the one network solves both clusters. Written to a staging folder, then
    renamed into place."""
    from motions.clip import replace_folder, staging_folder
    from pointing_task.registry import make_env_cfg

    config = yaml.safe_load((source / "config.yaml").read_text())
    config = {**config, "task": twin_task, "mirror_of": config["task"],
              "env_cfg": {**config["env_cfg"], "cluster": make_env_cfg(twin_task).cluster}}
    facts = json.loads((source / "train.json").read_text())
    facts = {**facts, "task": twin_task, "mirror_of": facts["task"], "seconds": 0.0, "samples": 0}
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(dest)
    try:
        shutil.copy2(source / POLICY_FILE, tmp / POLICY_FILE)
        (tmp / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        (tmp / "train.json").write_text(json.dumps(facts, indent=1) + "\n")
        replace_folder(tmp, dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def train_experiment(exp: dict, out: str | Path, resume: str | Path | None = None, verbose: bool = False,
                     device: str = "cpu") -> list[dict]:
    """Train every policy of the experiment under ``out/<name>/``. ``resume`` (the experiment folder, or
    one task's) continues each unfinished policy from its newest checkpoint up to ``iterations`` in all:
    a policy that has them is kept as it is, one with no checkpoint yet starts."""
    root = Path(out) / exp["name"]
    tasks = trained_task_ids(exp)  # a mirror twin is written by its source's training
    if resume is None:
        return [train_task(exp, t, root / t, verbose=verbose, device=device) for t in tasks]
    resume = Path(resume)
    if resume.name in tasks:
        return [train_task(exp, resume.name, resume, resume=True, verbose=verbose, device=device)]
    if not resume.is_dir():
        raise ExperimentError(f"{resume}: no such run folder to resume")
    todo = [t for t in tasks if iterations_done(resume / t) < exp["iterations"]
            or not RunFolder(resume).is_finished([t])]
    for t in tasks:  # killed between a policy and its twin: write the twin
        if t not in todo and not RunFolder(resume).is_finished(task_ids(exp)):
            write_twins(exp, t, resume / t)
    if not todo:
        raise ExperimentError(f"{resume}: every policy has trained the experiment's {exp['iterations']} iterations; "
                              f"--set iterations=N (the total) to train further")
    facts = []
    for t in tasks:
        if t in todo:
            facts.append(train_task(exp, t, resume / t, resume=iterations_done(resume / t) > 0, verbose=verbose,
                                    device=device))
        else:
            facts.append(json.loads((resume / t / "train.json").read_text()))
    return facts
