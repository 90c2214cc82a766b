"""A training killed with SIGKILL at an arbitrary moment resumes from its last checkpoint with the
policy, the discriminator, its optimiser and the normalisers, and its train.json and TensorBoard
curves come out as one consistent run (experiments/train.py)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch

ITERATIONS, SAVE, VALIDATE = 30, 5, 3
SETS = ["--set", f"iterations={ITERATIONS}", "--set", f"runner.save_interval={SAVE}",
        "--set", f"validate_every={VALIDATE}"]


def _steps(run: Path, tag: str, files=None) -> list[int]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    if files is None:
        events = EventAccumulator(str(run))
    else:
        events = EventAccumulator(str(files))
    events.Reload()
    return [e.step for e in events.Scalars(tag)] if tag in events.Tags()["scalars"] else []


def _newest_checkpoint(run: Path) -> int:
    its = [int(p.stem.split("_")[1]) for p in run.glob("model_*.pt")]
    return max(its) if its else -1


def _kill_after_unsaved_progress(proc: subprocess.Popen, run: Path, timeout: float = 300.0) -> int:
    """SIGKILL ``proc`` once its curves on disk go past its newest checkpoint (checked with the process
    stopped, so nothing moves in between); return that checkpoint's iteration."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the training finished before it could be killed"
        events = sorted(run.glob("events.out.tfevents.*"))
        if events and _newest_checkpoint(run) >= SAVE:
            os.kill(proc.pid, signal.SIGSTOP)
            newest = _newest_checkpoint(run)
            logged = _steps(run, "Loss/amp_disc", events[0])
            if logged and max(logged) > newest:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait()
                return newest
            os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("no moment with logged progress past the newest checkpoint")


def test_training_killed_with_sigkill_resumes_consistently(tmp_path):
    from experiments.config import load_experiment
    from experiments.train import _resume, _training_runner_class, train_cfg
    from pointing_task import make_vec_env

    smoke = Path(__file__).parent.parent / "experiments" / "smoke.yaml"
    cmd = [sys.executable, "-m", "experiments.cli", "train", str(smoke), "--out", str(tmp_path), *SETS]
    run = tmp_path / "smoke" / "Pointing-All-v0"
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    newest = _kill_after_unsaved_progress(proc, run)
    assert proc.returncode == -signal.SIGKILL and not (run / "train.json").exists()  # unfinished
    lost = max(_steps(run, "Loss/amp_disc")) - newest
    assert 0 < lost <= SAVE  # what the killed process logged past its last checkpoint: at most one interval

    # the resume loads everything the checkpoint holds
    exp = load_experiment(smoke, SETS[1::2])
    env = make_vec_env("Pointing-All-v0", exp["num_envs"], seed=exp["seed"], **exp["env"])
    runner = _training_runner_class()(env, train_cfg(exp), log_dir=None, device="cpu")
    progress = _resume(runner, run)
    saved = torch.load(run / f"model_{newest}.pt", weights_only=False)
    assert runner.current_learning_iteration == newest
    for mine, key in ((runner.alg.discriminator, "discriminator_state_dict"),
                      (runner.alg.amp_normalizer, "amp_normalizer_state_dict"),
                      (runner.alg.actor, "actor_state_dict"), (runner.alg.critic, "critic_state_dict")):
        for name, value in mine.state_dict().items():
            assert torch.equal(value, saved[key][name]), (key, name)
    disc_opt = runner.alg.disc_optimizer.state_dict()["state"]
    assert disc_opt and all(torch.equal(s["exp_avg"], saved["discriminator_optimizer_state_dict"]["state"][i]["exp_avg"])
                            for i, s in disc_opt.items())
    assert [v["iteration"] for v in progress.validations] == list(range(VALIDATE - 1, newest + 1, VALIDATE))

    # `pointing main` would resume this run (train_or_load), but not one of a different experiment
    from experiments.kinds import experiment_kind

    kind = experiment_kind(exp)
    assert kind.interrupted(tmp_path / "smoke", exp)
    assert not kind.interrupted(tmp_path / "smoke", {**exp, "seed": exp["seed"] + 1})

    r = subprocess.run(cmd + ["--resume", str(tmp_path / "smoke")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    facts = json.loads((run / "train.json").read_text())
    assert facts["iterations"] == ITERATIONS
    # one run: every validation once, in order; the kept one is the best and is what policy.pt holds
    assert [v["iteration"] for v in facts["validations"]] == list(range(VALIDATE - 1, ITERATIONS, VALIDATE))
    best = max(facts["validations"], key=lambda v: v["score"])
    assert facts["kept"] == best and facts["kept_iteration"] == best["iteration"]
    assert torch.load(run / "policy.pt", weights_only=False)["iter"] == best["iteration"]
    # the curves: each iteration once (what the killed process logged past its checkpoint is purged)
    assert _steps(run, "Loss/amp_disc") == list(range(ITERATIONS))
    assert _steps(run, "Validation/score") == list(range(VALIDATE - 1, ITERATIONS, VALIDATE))
    assert not list(run.glob("*.tmp-*"))
    assert kind.finished(tmp_path / "smoke", exp) and not kind.interrupted(tmp_path / "smoke", exp)
