"""``pointing train experiments/moglow.yaml``: the MoGlow baseline, trained by exact likelihood.

Experiment keys (an unknown key at any level is an error naming it)::

    name: moglow
    model: moglow                 # selects this trainer
    steps: 2000                   # Adam steps
    batch_size: 32
    seed: 0
    learning_rate: 1.0e-3         # Noam: linear warm-up, then ∝ step^-0.5, floored at min_learning_rate
    warmup_steps: 500
    min_learning_rate: 1.0e-4
    validate_every: 200           # steps between validations: the one validator of every learner
                                  # (experiments/validation.py) scores gestures synthesised, as the evaluation
                                  # system does, for targets around the training clips' targets; the best is kept
    validation_targets: 64        # gestures per validation
    patience: 0                   # stop after this many validations without a new best (0: never)
    threads: 2                    # torch threads
    temperature: 1.0              # sampling temperature of the evaluation system
    moglow: {...}                 # moglow.model.MoGlowConfig fields (flow_steps, hidden, history, ...)
    windows: {...}                # moglow.data.WindowSpec fields

Run folder ``OUT/<name>/``: ``config.yaml``, TensorBoard events, ``checkpoint.pt`` (everything a
resume needs: model, optimiser, step, RNG, best), ``moglow.pt`` (the best validation step: weights,
config and data facts; what evaluation loads) and ``train.json`` (steps, time, the kept step's scores, every validation, commit). The NLL of the
test clips' windows is logged at each validation as a diagnostic of overfitting (``test_nll_bits``);
it never picks the kept step.
Gradients are clipped by value (5) and then by norm (100), as in the reference code.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import sys
import time
from pathlib import Path

import torch
import yaml

from experiments.errors import ExperimentError, git_commit
from experiments.moglow_config import MOGLOW_DEFAULTS, load_moglow_experiment  # noqa: F401  (re-exported)
from moglow.checkpoint import CHECKPOINT, MODEL_FILE, save_model_file  # the format lives in moglow/

def noam_lr(step: int, lr: float, warmup: int, min_lr: float) -> float:
    """lr·√warmup·min(step·warmup^−1.5, step^−0.5) (peak ``lr`` at ``warmup``), floored at ``min_lr`` after it."""
    step = max(step, 1)
    value = lr * math.sqrt(warmup) * min(step * warmup ** -1.5, step ** -0.5)
    return max(value, min_lr) if step > warmup else value


def _dataset(exp: dict):
    from motions.dataset import DEFAULT_DATASET, load_dataset

    return load_dataset(exp["dataset"] or DEFAULT_DATASET)


@dataclasses.dataclass
class _State:
    """What a resume restores: the model, its optimiser, the batch sampler's RNG and the bookkeeping."""

    model: torch.nn.Module
    opt: torch.optim.Optimizer
    gen: torch.Generator
    step: int = 0
    seconds: float = 0.0
    kept: dict = dataclasses.field(default_factory=dict)
    validations: list = dataclasses.field(default_factory=list)

    def save(self, path: Path) -> None:
        from motions.clip import atomic_write_bytes

        buf = io.BytesIO()
        torch.save({"model": self.model.state_dict(), "optimizer": self.opt.state_dict(),
                    "generator": self.gen.get_state(), "step": self.step, "kept": self.kept,
                    "validations": self.validations, "seconds": self.seconds}, buf)
        atomic_write_bytes(path, buf.getvalue())

    def restore(self, path: Path) -> None:
        ck = torch.load(path, weights_only=False)
        self.model.load_state_dict(ck["model"])
        self.opt.load_state_dict(ck["optimizer"])
        self.gen.set_state(ck["generator"])
        self.step, self.seconds = ck["step"], ck["seconds"]
        self.kept, self.validations = ck.get("kept", {}), ck.get("validations", [])


def _start(exp: dict, run: Path, resume: bool):
    """(training data, held-out test windows, the state to train) of a new or resumed run."""
    from motions.clip import atomic_write_bytes
    from moglow.data import WindowSpec, build_data, validation_windows
    from moglow.model import MoGlow, MoGlowConfig

    if resume and not (run / CHECKPOINT).exists():
        raise ExperimentError(f"{run}: no {CHECKPOINT} to resume from")
    ds = _dataset(exp)
    spec = WindowSpec(**exp["windows"])
    data = build_data(ds.split("train"), spec)
    cfg = MoGlowConfig(**exp["moglow"])
    if data.poses.shape[1] < cfg.history + cfg.lookahead + 1:
        raise ExperimentError(f"windows of {data.poses.shape[1]} frames are too short for the history and look-ahead")
    model = MoGlow(cfg, seed=exp["seed"])
    opt = torch.optim.Adam(model.parameters(), lr=exp["learning_rate"], betas=(0.9, 0.999), eps=1e-8)
    state = _State(model, opt, torch.Generator().manual_seed(exp["seed"]))
    if resume:
        state.restore(run / CHECKPOINT)
    run.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(run / "config.yaml", yaml.safe_dump({"experiment": exp, "moglow": dataclasses.asdict(cfg),
                                                            "windows": dataclasses.asdict(spec)},
                                                           sort_keys=False).encode())
    test = tuple(torch.from_numpy(a) for a in validation_windows(data, ds.split("test")))
    return ds, data, test, state


def _learn(state: _State, exp: dict, poses: torch.Tensor, ctrl: torch.Tensor) -> tuple[float, float]:
    """One Adam step at the Noam learning rate of the state's step; (loss bits/frame, learning rate)."""
    state.step += 1
    lr = noam_lr(state.step, exp["learning_rate"], exp["warmup_steps"], exp["min_learning_rate"])
    for group in state.opt.param_groups:
        group["lr"] = lr
    idx = torch.randint(len(poses), (exp["batch_size"],), generator=state.gen)
    loss = state.model.nll_bits_per_frame(poses[idx], ctrl[idx], generator=state.gen)
    if not torch.isfinite(loss):
        raise RuntimeError(f"MoGlow loss is {float(loss)} at step {state.step}; lower the learning rate")
    state.opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_value_(state.model.parameters(), 5.0)
    torch.nn.utils.clip_grad_norm_(state.model.parameters(), 100.0)
    state.opt.step()
    return float(loss.detach()), lr


def _validate(state: _State, exp: dict, meta, validator, test) -> dict:
    """The validator's scores of the current sampler, and the test windows' NLL (a diagnostic only)."""
    from pointing_task.evaluation.moglow import MoGlowSystem

    state.model.eval()
    with torch.no_grad():
        test_nll = float(state.model.nll_bits_per_frame(*test))
        scores = validator(MoGlowSystem(state.model, meta, exp["temperature"], seed=0))
    state.model.train()
    torch.set_num_threads(exp["threads"])
    return {"step": state.step, **scores, "test_nll_bits": test_nll}


def train_moglow(exp: dict, out: str | Path, resume: str | Path | None = None,
                 progress: bool = True) -> dict:
    """Train (or continue) the MoGlow baseline; return its train.json facts."""
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from experiments.validation import SystemValidator
    from motions.clip import atomic_write_bytes

    run = Path(resume) if resume is not None else Path(out) / exp["name"]
    torch.set_num_threads(exp["threads"])
    ds, data, test, state = _start(exp, run, resume is not None)
    validator = SystemValidator(ds.split("train"), exp["validation_targets"], seed=exp["seed"] + 1)
    poses, ctrl = torch.from_numpy(data.poses), torch.from_numpy(data.controls)
    writer = SummaryWriter(log_dir=str(run))
    state.model.train()
    stopped = None
    start = time.perf_counter() - state.seconds
    loss_sum, loss_n = 0.0, 0
    with tqdm(total=exp["steps"], initial=state.step, desc="moglow", unit="step", file=sys.stderr,
              disable=not progress) as bar:
        while state.step < exp["steps"]:
            loss, lr = _learn(state, exp, poses, ctrl)
            loss_sum, loss_n = loss_sum + loss, loss_n + 1
            bar.update(1)
            if state.step % exp["validate_every"] and state.step != exp["steps"]:
                continue
            scores = {**_validate(state, exp, data.meta, validator, test), "train_nll_bits": loss_sum / loss_n}
            state.seconds = time.perf_counter() - start
            state.validations.append(scores)
            for key in ("score", "mean_r_pt", "retracted_fraction", "train_nll_bits", "test_nll_bits"):
                writer.add_scalar(f"Validation/{key}", scores[key], state.step)
            writer.add_scalar("Train/learning_rate", lr, state.step)
            writer.flush()
            bar.set_postfix(train=f"{scores['train_nll_bits']:.2f}", r_pt=f"{scores['mean_r_pt']:.3f}",
                            score=f"{scores['score']:.3f}")
            loss_sum, loss_n = 0.0, 0
            if not state.kept or scores["score"] > state.kept["score"]:
                state.kept = scores
                save_model_file(run / MODEL_FILE, state.model, data.meta, exp["temperature"], state.step,
                                scores["test_nll_bits"])
            state.save(run / CHECKPOINT)
            if exp["patience"] and state.step - state.kept["step"] >= exp["patience"] * exp["validate_every"]:
                stopped = state.step
                break
    writer.close()
    facts = {"task": "moglow", "steps": state.step, "stopped_early": stopped is not None, "seconds": state.seconds,
             "best_step": state.kept["step"], "kept": state.kept, "validations": state.validations,
             "parameters": sum(p.numel() for p in state.model.parameters()),
             "train_windows": int(len(poses)), "test_windows": int(len(test[0])),
             "samples": state.step * exp["batch_size"], "commit": git_commit()}
    atomic_write_bytes(run / "train.json", (json.dumps(facts, indent=1) + "\n").encode())
    return facts
