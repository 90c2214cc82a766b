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
    validate_every: 200           # validation on the test clips: NLL of their windows, and r_pt of gestures
                                  # synthesised for their targets (as the evaluation system does)
    select_by: val_r_pt           # which of the two picks the kept step: val_r_pt or val_nll
    patience: 0                   # stop after this many validations without a new best (0: never)
    threads: 2                    # torch threads
    temperature: 1.0              # sampling temperature of the evaluation system
    moglow: {...}                 # moglow.model.MoGlowConfig fields (flow_steps, hidden, history, ...)
    windows: {...}                # moglow.data.WindowSpec fields

Run folder ``OUT/<name>/``: ``config.yaml``, TensorBoard events, ``checkpoint.pt`` (everything a
resume needs: model, optimiser, step, RNG, best), ``moglow.pt`` (the best validation step: weights,
config and data facts; what evaluation loads) and ``train.json`` (steps, time, NLLs, commit).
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

import numpy as np
import torch
import yaml

from experiments.errors import ExperimentError, git_commit
from experiments.moglow_config import MOGLOW_DEFAULTS, SELECT_BY, load_moglow_experiment  # noqa: F401
from moglow.checkpoint import CHECKPOINT, MODEL_FILE, save_model_file  # the format lives in moglow/

def noam_lr(step: int, lr: float, warmup: int, min_lr: float) -> float:
    """lr·√warmup·min(step·warmup^−1.5, step^−0.5) (peak ``lr`` at ``warmup``), floored at ``min_lr`` after it."""
    step = max(step, 1)
    value = lr * math.sqrt(warmup) * min(step * warmup ** -1.5, step ** -0.5)
    return max(value, min_lr) if step > warmup else value


def _dataset(exp: dict):
    from motions.dataset import DEFAULT_DATASET, load_dataset

    return load_dataset(exp["dataset"] or DEFAULT_DATASET)


def train_moglow(exp: dict, out: str | Path, resume: str | Path | None = None,
                 progress: bool = True) -> dict:
    """Train (or continue) the MoGlow baseline; return its train.json facts."""
    from torch.utils.tensorboard import SummaryWriter
    from tqdm import tqdm

    from motions.clip import atomic_write_bytes
    from moglow.model import MoGlow, MoGlowConfig
    from moglow.data import WindowSpec, build_data, validation_windows

    run = Path(resume) if resume is not None else Path(out) / exp["name"]
    if resume is not None and not (run / CHECKPOINT).exists():
        raise ExperimentError(f"{run}: no {CHECKPOINT} to resume from")
    torch.set_num_threads(exp["threads"])
    ds = _dataset(exp)
    spec = WindowSpec(**exp["windows"])
    data = build_data(ds.split("train"), spec)
    val_poses, val_ctrl = validation_windows(data, ds.split("test"))
    cfg = MoGlowConfig(**exp["moglow"])
    if data.poses.shape[1] < cfg.history + cfg.lookahead + 1:
        raise ExperimentError(f"windows of {data.poses.shape[1]} frames are too short for the history and look-ahead")
    model = MoGlow(cfg, seed=exp["seed"])
    opt = torch.optim.Adam(model.parameters(), lr=exp["learning_rate"], betas=(0.9, 0.999), eps=1e-8)
    gen = torch.Generator().manual_seed(exp["seed"])
    step, best, seconds = 0, {"val_nll_bits": float("inf"), "val_r_pt": 0.0, "score": -float("inf"), "step": 0}, 0.0
    if resume is not None:
        ck = torch.load(run / CHECKPOINT, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        gen.set_state(ck["generator"])
        step, best, seconds = ck["step"], ck["best"], ck["seconds"]
        best.setdefault("val_r_pt", 0.0)  # checkpoints from before validation by accuracy
        best.setdefault("score", -best["val_nll_bits"])
    run.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(run / "config.yaml", yaml.safe_dump({"experiment": exp, "moglow": dataclasses.asdict(cfg),
                                                            "windows": dataclasses.asdict(spec)},
                                                           sort_keys=False).encode())
    poses, ctrl = torch.from_numpy(data.poses), torch.from_numpy(data.controls)
    vp, vc = torch.from_numpy(val_poses), torch.from_numpy(val_ctrl)
    writer = SummaryWriter(log_dir=str(run))

    from pointing_task.evaluation.moglow import MoGlowSystem

    test_targets = np.array([c.target for c in ds.split("test")])

    def validate() -> tuple[float, float]:
        """(validation NLL bits/frame, mean r_pt of gestures synthesised for the test targets)."""
        model.eval()
        with torch.no_grad():
            v = float(model.nll_bits_per_frame(vp, vc))
            motions = MoGlowSystem(model, data.meta, exp["temperature"], seed=0).generate(test_targets)
        model.train()
        torch.set_num_threads(exp["threads"])
        return v, float(np.mean([m.accuracy(t).r_pt for m, t in zip(motions, test_targets)]))

    def score(nll: float, r_pt: float) -> float:  # larger is better
        return r_pt if exp["select_by"] == "val_r_pt" else -nll

    def save_checkpoint() -> None:
        buf = io.BytesIO()
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "generator": gen.get_state(),
                    "step": step, "best": best, "seconds": seconds}, buf)
        atomic_write_bytes(run / CHECKPOINT, buf.getvalue())

    model.train()
    stopped = None
    start = time.perf_counter() - seconds
    loss_sum, loss_n = 0.0, 0
    with tqdm(total=exp["steps"], initial=step, desc="moglow", unit="step", file=sys.stderr,
              disable=not progress) as bar:
        while step < exp["steps"]:
            step += 1
            lr = noam_lr(step, exp["learning_rate"], exp["warmup_steps"], exp["min_learning_rate"])
            for group in opt.param_groups:
                group["lr"] = lr
            idx = torch.randint(len(poses), (exp["batch_size"],), generator=gen)
            loss = model.nll_bits_per_frame(poses[idx], ctrl[idx], generator=gen)
            if not torch.isfinite(loss):
                raise RuntimeError(f"MoGlow loss is {float(loss)} at step {step}; lower the learning rate")
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_value_(model.parameters(), 5.0)
            torch.nn.utils.clip_grad_norm_(model.parameters(), 100.0)
            opt.step()
            loss_sum, loss_n = loss_sum + float(loss.detach()), loss_n + 1
            bar.update(1)
            if step % exp["validate_every"] == 0 or step == exp["steps"]:
                val, val_r_pt = validate()
                seconds = time.perf_counter() - start
                writer.add_scalar("Loss/train_nll_bits", loss_sum / loss_n, step)
                writer.add_scalar("Loss/val_nll_bits", val, step)
                writer.add_scalar("Eval/val_r_pt", val_r_pt, step)
                writer.add_scalar("Train/learning_rate", lr, step)
                writer.flush()
                bar.set_postfix(train=f"{loss_sum / loss_n:.2f}", val=f"{val:.2f}", r_pt=f"{val_r_pt:.3f}")
                loss_sum, loss_n = 0.0, 0
                if score(val, val_r_pt) > best["score"]:
                    best = {"val_nll_bits": val, "val_r_pt": val_r_pt, "score": score(val, val_r_pt), "step": step}
                    save_model_file(run / MODEL_FILE, model, data.meta, exp["temperature"], step, val)
                save_checkpoint()
                if exp["patience"] and step - best["step"] >= exp["patience"] * exp["validate_every"]:
                    stopped = step
                    break
    writer.close()
    params = sum(p.numel() for p in model.parameters())
    facts = {"task": "moglow", "steps": step, "stopped_early": stopped is not None, "seconds": seconds,
             "best_step": best["step"],
             "best_val_nll_bits": best["val_nll_bits"], "best_val_r_pt": best["val_r_pt"],
             "select_by": exp["select_by"], "parameters": params,
             "train_windows": int(len(poses)), "val_windows": int(len(vp)),
             "samples": step * exp["batch_size"], "commit": git_commit()}
    atomic_write_bytes(run / "train.json", (json.dumps(facts, indent=1) + "\n").encode())
    return facts

