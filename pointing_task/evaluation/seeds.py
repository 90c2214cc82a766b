"""Several training seeds of one system in the evaluation (issue 19): ``runs/<name>/seed<k>/``.

A system whose run folder holds ``seed<k>`` folders (``pointing train --seeds N``) is evaluated seed
by seed, as ``<name>@seed<k>``; then ``<name>`` itself becomes the seeds' aggregate:

* every number of its summary is the **mean over seeds**, and every 95 % interval is the Student-t
  interval of that mean over the seeds (:func:`~pointing_task.evaluation.statistics.seed_interval`),
  so the report's verdicts and tables treat the seed as the unit;
* its per-point tables (``grid_<name>.csv``, ``referential_<name>.csv``) and mean speed profile are
  the seeds' per-point means, and its per-item values in the paired comparisons are too;
* the per-seed summaries stay in ``metrics.json`` under ``seed_runs``, and ``seeds[<name>]`` lists
  each headline measure's mean, sd and per-seed values (the report's seeds table).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pandas as pd

from pointing_task.evaluation.statistics import seed_interval
from pointing_task.run_folder import RunFolder

SEPARATOR = "@"
HEADLINES = {
    "grid r_pt": ("grid", "mean_r_pt"), "median angle (°)": ("grid", "median_angle_deg"),
    "retracted": ("grid", "retracted_fraction"), "Spearman r": ("kde_correlation", "spearman_r"),
    "referential (forearm)": ("referential_overall", "forearm", "mean"),
    "Fréchet": ("naturalness", "frechet_distance"),
    "accel median (m/s²)": ("motion_quality", "wrist_accel_rms_mps2", "median"),
    "peak p95 (m/s)": ("motion_quality", "peak_wrist_speed_mps", "p95"),
    "peak accel p95 (m/s²)": ("motion_quality", "peak_wrist_accel_mps2", "p95"),
    "hold speed median (m/s)": ("motion_quality", "hold_speed_mps", "median"),
    "free arm p95 (m)": ("motion_quality", "free_arm_excursion_m", "p95"),
    "rest gap p95 (m)": ("motion_quality", "rest_gap_m", "p95"),
}
"""The measures of the report's seeds table: name → path in a system's summary."""


def expand_seeds(systems: list[str], options: dict, run_of) -> tuple[list[tuple[str, dict]], dict[str, list[str]]]:
    """([(system name, its load options)], {name: its seed systems}): each multi-seed run becomes one
    system per seed. ``run_of(name, options)`` is the run folder the name would load (or None)."""
    out, seeds = [], {}
    for name in systems:
        opts = dict(options.get(name, {}))
        run = run_of(name, opts)
        folders = RunFolder(run).seed_folders() if run is not None else []
        if not folders:
            out.append((name, opts))
            continue
        seeds[name] = []
        for folder in folders:
            seed_name = f"{name}{SEPARATOR}{folder.name}"
            out.append((seed_name, {**opts, "run": str(folder)}))
            seeds[name].append(seed_name)
    return out, seeds


def _mean_tree(trees: list):
    """The per-seed summaries' mean, leaf by leaf; intervals re-made over the seeds."""
    first = trees[0]
    if isinstance(first, bool) or not isinstance(first, (dict, int, float, list)):
        return copy.deepcopy(first)
    if isinstance(first, (int, float)):
        return float(np.mean(trees))
    if isinstance(first, list):
        return copy.deepcopy(first)  # intervals: re-made by the parent from the seeds' values
    out = {k: _mean_tree([t[k] for t in trees]) for k in first if all(isinstance(t, dict) and k in t for t in trees)}
    ci = first.get("ci95")
    if isinstance(ci, dict):  # {"mean_r_pt": [lo, hi], ...}: intervals of sibling values
        out["ci95"] = {k: seed_interval([t[k] for t in trees]) for k in ci if all(k in t for t in trees)}
    elif isinstance(ci, list):  # {"mean": m, "ci95": [lo, hi]} or a correlation's {"spearman_r", "ci95"}
        key = "mean" if "mean" in first else "spearman_r" if "spearman_r" in first else None
        if key is not None:
            out["ci95"] = seed_interval([t[key] for t in trees])
    return out


def _value(summary: dict, path: tuple) -> float:
    node = summary
    for key in path:
        node = node[key]
    return float(node)


def aggregate(name: str, summaries: dict[str, dict], seed_names: list[str]) -> tuple[dict, dict]:
    """(the aggregate system's summary, the seeds table entry) of ``name`` from its seeds' summaries."""
    trees = [summaries[n] for n in seed_names]
    summary = _mean_tree(trees)
    summary["about"] = {**copy.deepcopy(trees[0].get("about", {})), "seeds": seed_names,
                        "seed_runs": [t.get("about", {}).get("run") for t in trees],
                        "seed_policies": [copy.deepcopy(t.get("about", {}).get("policies", {})) for t in trees]}
    table = {}
    for label, path in HEADLINES.items():
        try:
            values = [_value(t, path) for t in trees]
        except (KeyError, TypeError, ValueError):
            continue
        table[label] = {"mean": float(np.mean(values)), "sd": float(np.std(values, ddof=1)) if len(values) > 1 else 0.0,
                        "values": values, "ci95": seed_interval(values)}
    return summary, {"seeds": seed_names, "measures": table}


def mean_table(paths: list[Path], out: Path) -> None:
    """Write the per-row mean of CSVs with the same rows (the seeds' grid or referential tables)."""
    frames = [pd.read_csv(p) for p in paths]
    numeric = frames[0].select_dtypes(include=["number", "bool"]).columns  # booleans become fractions
    mean = frames[0].copy()
    mean[numeric] = np.mean([f[numeric].to_numpy(dtype=float) for f in frames], axis=0)
    mean.to_csv(out, index=False)
