"""``pointing eval``: every instrument on every system, written to a folder of plain files.

Output folder (built in a temp folder, renamed into place when complete):

* ``metrics.json`` — dataset, grid and KDE facts, per-system summaries (grid accuracy, Spearman,
  referential table, naturalness, motion quality over the grid's gestures, timings), the training
  clips' motion quality (``clips_motion_quality``), the paper's numbers for reference;
* ``grid_<system>.csv`` — per grid point: x, y, z, density, r_pt, angle_deg, frame, held, retracted
  and the motion-quality measures (``naturalness.QUALITY_MEASURES``);
* ``referential_<system>.csv`` — per trial: target, distractors, fraction of observers correct per
  condition and ray;
* ``profiles.csv`` — time-normalised mean wrist-speed profiles (systems and GT);
* ``dataset_profiles.csv`` — the training clips' mean accuracy and wrist-speed profiles by hand;
* ``train_targets.csv``, ``test_targets.csv`` — for the report's 3-D plot.

A system trained with several seeds (``runs/<name>/seed<k>/``) is evaluated seed by seed
(``<name>@seed<k>``, under ``seed_runs``) and reported as their aggregate: means over seeds with
Student-t intervals over seeds (``pointing_task.evaluation.seeds``; ``seeds`` in metrics.json).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from motions.clip import replace_folder, staging_folder
from motions.dataset import DEFAULT_DATASET, check_can_create, load_dataset
from pointing_task.evaluation import paper
from pointing_task.evaluation.accuracy import cylinder_ranges, retracted, spherical_grid
from pointing_task.evaluation.defaults import GRID_PER_AXIS, OBSERVERS, REFERENTIAL_TARGETS
from pointing_task.evaluation.density import density_correlation, kde_density
from pointing_task.evaluation.naturalness import (QUALITY_MEASURES, frechet_ci95, gesture_quality, motion_quality,
                                                  naturalness)
from pointing_task.evaluation.referential import CONDITIONS, RAYS, play, sample_trials
from pointing_task.evaluation.seeds import aggregate, expand_seeds, mean_table
from pointing_task.evaluation.statistics import ci95, paired_comparisons, percentile
from pointing_task.evaluation.systems import Motion, load_system
from pointing_task.evaluation.verdicts import verdicts

METRICS = "metrics.json"
CHUNK = 100  # targets generated at a time (bounds memory: a motion is ~300 frames × 22 keypoints)


def _generate_accuracy(system, targets: np.ndarray, progress: Callable[[str], None] | None, label: str):
    """Each target's Accuracy, whether its gesture ended retracted (accuracy.retracted) and its motion
    quality (naturalness.gesture_quality)."""
    rows, back, quality = [], [], []
    step = len(targets) if system.kind == "physics" else CHUNK  # physics: every target a parallel env
    reports = progress is not None and hasattr(system, "progress")  # a physics system reports its rollouts
    if reports:
        system.progress = lambda message: progress(f"{label}: {message}")
    for start in range(0, len(targets), step):
        chunk = targets[start:start + step]
        for motion, target in zip(system.generate(chunk), chunk):
            rows.append(motion.accuracy(target))
            back.append(retracted(motion.pointing_arm()[1]))
            quality.append(gesture_quality(motion))
        if progress:
            progress(f"{label}: {min(start + step, len(targets))}/{len(targets)}")
    if reports:
        system.progress = None  # the referential game and the test targets are quick: no lines for them
    return rows, back, quality


def _dataset_profiles(ds) -> pd.DataFrame:
    """Mean normalised accuracy and wrist speed over the gesture, by actor hand (the paper's data figure)."""
    from motions.figures import actor_hand, gesture_profiles

    dominant = ds.manifest.get("config", {}).get("dominant_hand", "right")
    columns = {}
    for which in ("dominant", "non-dominant"):
        prof = [gesture_profiles(c) for c in ds.split("train") if not c.mirrored and actor_hand(c, dominant) == which]
        if prof:
            columns[f"accuracy_{which}"] = np.mean([p[0] for p in prof], axis=0)
            columns[f"speed_{which}"] = np.mean([p[1] for p in prof], axis=0)
    return pd.DataFrame(columns)


def check_out_folder(out: Path) -> None:
    """Refuse a file, or a non-empty folder that is not an evaluation folder."""
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out} exists and is a file; --out must be a folder")
    check_can_create(out)
    if out.exists() and any(out.iterdir()) and not (out / METRICS).is_file():
        raise FileExistsError(f"{out} is not an evaluation folder (no {METRICS}); choose an empty --out")


def _evaluate_system(system, tmp: Path, grid: np.ndarray, density: np.ndarray, ref_targets: np.ndarray,
                     distractors: np.ndarray, test_targets: np.ndarray, gt_motions: list, seed: int,
                     observers: int, progress: Callable[[str], None] | None) -> tuple[dict, np.ndarray, np.ndarray, dict]:
    """One system's grid, referential game and naturalness: its CSVs go to ``tmp``; returns (its metrics
    with their bootstrap intervals, its mean speed profile, GT's, its per-item values for the paired
    comparisons)."""
    t0 = time.perf_counter()
    acc, back, quality = _generate_accuracy(system, grid, progress, f"{system.name} grid")
    t_grid = time.perf_counter() - t0
    r = np.array([a.r_pt for a in acc])
    angles = np.array([a.angle_deg for a in acc])
    pd.DataFrame({"x": grid[:, 0], "y": grid[:, 1], "z": grid[:, 2], "density": density, "r_pt": r,
                  "angle_deg": angles, "frame": [a.frame for a in acc],
                  "held": [a.held for a in acc], "retracted": back,
                  **{k: [q[k] for q in quality] for k in QUALITY_MEASURES}}).to_csv(
        tmp / f"grid_{system.name}.csv", index=False)
    t0 = time.perf_counter()
    ref_motions = system.generate(ref_targets)
    game = play(ref_motions, ref_targets, distractors, np.random.default_rng(seed + 1), observers)
    t_ref = time.perf_counter() - t0
    table = {k: {"mean": v["mean"], "sd": v["sd"], "sd_over_observers": v["sd_over_observers"]}
             for k, v in game.items()}
    ref_df = pd.DataFrame({**{f"target_{a}": ref_targets[:, i] for i, a in enumerate("xyz")},
                           **{f"distractor{j}_{a}": distractors[:, j, i] for j in range(2)
                              for i, a in enumerate("xyz")},
                           **{f"correct_{k.replace('/', '_')}": v["per_trial"] for k, v in game.items()}})
    ref_df.to_csv(tmp / f"referential_{system.name}.csv", index=False)
    if progress:
        progress(f"{system.name}: referential game done")
    test_motions = system.generate(test_targets)
    nat = naturalness(test_motions, gt_motions)
    nat["ci95"] = {"frechet_distance": frechet_ci95(test_motions, gt_motions)}
    profile, gt_profile = nat.pop("mean_profile"), nat.pop("gt_mean_profile")
    for key, value in game.items():
        table[key]["ci95"] = ci95(value["per_trial"], seed=seed)
    # per trial, both observer positions together (the paper's headline referential accuracy)
    overall = {ray: np.mean([game[f"{c}/{ray}"]["per_trial"] for c in CONDITIONS], axis=0) for ray in RAYS}
    summary = {
        "kind": system.kind,
        "about": system.describe(),
        "grid": {"mean_r_pt": float(r.mean()), "median_r_pt": float(np.median(r)),
                 "mean_angle_deg": float(angles.mean()), "median_angle_deg": float(np.median(angles)),
                 "held_fraction": float(np.mean([a.held for a in acc])),
                 "retracted_fraction": float(np.mean(back)),
                 "seconds": t_grid,
                 "ci95": {"mean_r_pt": ci95(r, seed=seed), "mean_angle_deg": ci95(angles, seed=seed),
                          "median_angle_deg": ci95(angles, np.median, seed=seed),
                          "retracted_fraction": ci95(np.asarray(back, dtype=float), seed=seed)}},
        "kde_correlation": density_correlation(density, r),
        "referential": table, "referential_seconds": t_ref,
        "referential_overall": {ray: {"mean": float(v.mean()), "ci95": ci95(v, seed=seed)} for ray, v in overall.items()},
        "naturalness": nat,
        "motion_quality": _quality_with_intervals(quality, seed),
    }
    paired = {"grid_r_pt": r, "grid_angle_deg": angles,
              "wrist_accel_rms_mps2": np.array([q["wrist_accel_rms_mps2"] for q in quality]),
              **{f"referential_{ray}": v for ray, v in overall.items()}}
    return summary, profile, gt_profile, paired


def _quality_with_intervals(quality: list[dict], seed: int) -> dict:
    """:func:`motion_quality` with a bootstrap 95 % interval of each summary (``ci95``: mean, median, p95)."""
    out = motion_quality(quality)
    for key, summary in out.items():
        v = np.array([q[key] for q in quality])
        summary["ci95"] = {"mean": ci95(v, seed=seed), "median": ci95(v, np.median, seed=seed),
                           "p95": ci95(v, percentile(95), seed=seed)}
    return out


COMPARED = ("grid_r_pt", "grid_angle_deg", "wrist_accel_rms_mps2") + tuple(f"referential_{ray}" for ray in RAYS)
"""The measures compared between every pair of systems (paired by grid point or referential trial)."""


def comparisons(paired: dict[str, dict]) -> dict:
    """{measure: paired_comparisons over the systems} from {system: {measure: per-item values}}."""
    return {m: paired_comparisons({name: values[m] for name, values in paired.items()}) for m in COMPARED}


def _run_of(name: str, options: dict):
    """The run folder a trained system's name loads (None for the registered, untrained systems)."""
    from pointing_task.evaluation.systems import _SYSTEMS, default_policy_run

    if name in _SYSTEMS:
        return None
    return options.get("run") or default_policy_run(name)


def _aggregate_seeds(seeds_of: dict[str, list[str]], summaries: dict, profiles: dict, paired: dict,
                     tmp: Path) -> tuple[dict, dict]:
    """Turn each multi-seed system's seeds into its aggregate (pointing_task.evaluation.seeds), in place;
    returns ({seed system: summary}, {system: seeds table})."""
    seed_runs, table = {}, {}
    for base, names in seeds_of.items():
        summaries[base], table[base] = aggregate(base, summaries, names)
        for n in names:
            seed_runs[n] = summaries.pop(n)
        paired[base] = {m: np.mean([paired[n][m] for n in names], axis=0) for m in paired[names[0]]}
        for n in names:
            del paired[n]
        profiles[base] = np.mean([profiles[n] for n in names], axis=0)
        for kind in ("grid", "referential"):
            mean_table([tmp / f"{kind}_{n}.csv" for n in names], tmp / f"{kind}_{base}.csv")
    return seed_runs, table


def evaluate(systems: Sequence[str], out: str | os.PathLike, dataset: str | os.PathLike = DEFAULT_DATASET,
             grid_per_axis: int = GRID_PER_AXIS, referential_targets: int = REFERENTIAL_TARGETS,
             observers: int = OBSERVERS, seed: int = 0,
             system_options: dict | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Evaluate systems and write the output folder; return the metrics dict."""
    out = Path(out)
    check_out_folder(out)
    expanded, seeds_of = expand_seeds(list(systems), system_options or {}, _run_of)  # seed<k> runs: one per seed
    built = [load_system(name, **opts) for name, opts in expanded]  # fail early
    ds = load_dataset(dataset)
    train = ds.targets("train")
    test_clips = ds.split("test")
    grid = spherical_grid(train, grid_per_axis)
    density, bandwidth = kde_density(train, grid)
    ranges = cylinder_ranges(train)
    ref_targets, distractors = sample_trials(referential_targets, ranges, np.random.default_rng(seed))
    gt_motions = [Motion.from_clip(c) for c in test_clips]
    test_targets = np.array([c.target for c in test_clips])

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(out)
    try:
        pd.DataFrame(train, columns=list("xyz")).to_csv(tmp / "train_targets.csv", index=False)
        pd.DataFrame(test_targets, columns=list("xyz")).to_csv(tmp / "test_targets.csv", index=False)
        summaries, profiles = {}, {}
        paired = {}
        for system in built:
            summaries[system.name], profiles[system.name], profiles["gt"], paired[system.name] = _evaluate_system(
                system, tmp, grid, density, ref_targets, distractors, test_targets, gt_motions, seed, observers,
                progress)
        seed_runs, seeds_table = _aggregate_seeds(seeds_of, summaries, profiles, paired, tmp)
        summaries = {name: summaries[name] for name in systems}  # the order asked for; seeds: their aggregate
        pd.DataFrame(profiles).to_csv(tmp / "profiles.csv", index=False)
        _dataset_profiles(ds).to_csv(tmp / "dataset_profiles.csv", index=False)
        metrics = {
            "format": "pointing-amp-eval", "format_version": 1,
            "dataset": {"root": str(ds.root), "source": ds.manifest.get("source"), "note": ds.manifest.get("note"),
                        "num_train": int(len(train)), "num_test": int(len(test_clips))},
            "grid": {"points": int(len(grid)), "per_axis": grid_per_axis, "centre_m": [0.0, 0.0, 1.40],
                     "limits_m": {a: [float(grid[:, i].min()), float(grid[:, i].max())] for i, a in enumerate("xyz")},
                     "train_limits_m": {a: [float(train[:, i].min()), float(train[:, i].max())]
                                        for i, a in enumerate("xyz")}},
            "kde_bandwidth_m": bandwidth,
            "referential": {"targets": referential_targets, "observers": observers, "conditions": list(CONDITIONS),
                            "rays": list(RAYS), "cylinder": ranges, "seed": seed},
            "clips_motion_quality": motion_quality([gesture_quality(Motion.from_clip(c)) for c in ds.split("train")]),
            "systems": summaries,
            "comparisons": comparisons(paired),
            "paper": {"grid_mean_accuracy": paper.GRID_MEAN_ACCURACY, "spearman_kde": paper.SPEARMAN_KDE,
                      "referential_vr": paper.REFERENTIAL_VR, "kde_bandwidth_m": paper.SCOTT_BANDWIDTH},
        }
        if seeds_of:
            metrics["seeds"], metrics["seed_runs"] = seeds_table, seed_runs
        metrics["verdicts"] = verdicts(metrics)  # without a study: naturalness by the objective proxy
        (tmp / METRICS).write_text(json.dumps(metrics, indent=1) + "\n")
        replace_folder(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return metrics


def print_progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
