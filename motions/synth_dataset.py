"""Build the synthetic dataset folder (train + test, each mirrored) and its calibration report."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.stats import gaussian_kde

from motions.dataset import check_output_folder, write_dataset
from motions.generator import GENERATOR_VERSION, PointingGenerator, SynthConfig, jsonable
from motions.mirror import mirror_clip

PAPER_SCOTT_BANDWIDTH = {"lateral": 0.80, "height": 0.36, "depth": 0.35}
"""Per-axis Scott bandwidth of the paper's 104 training targets, metres (Deichler et al. 2023)."""


def scott_bandwidth(targets: np.ndarray) -> dict[str, float]:
    """Per-axis bandwidth of scipy's ``gaussian_kde`` (Scott's rule): √diag of the kernel covariance.

    scipy's kernel covariance is the data covariance times n^(−2/(d+4)); axes: x depth, y lateral,
    z height.
    """
    kde = gaussian_kde(np.asarray(targets, dtype=np.float64).T)  # bw_method=None is Scott's rule
    bw = np.sqrt(np.diag(kde.covariance))
    return {"depth": float(bw[0]), "lateral": float(bw[1]), "height": float(bw[2])}


def calibration_report(train_clips) -> dict:
    """The numbers the generator is calibrated against (reported in the manifest and the CLI)."""
    targets = np.array([c.target for c in train_clips])
    bw = scott_bandwidth(targets)
    hands = [c.hand for c in train_clips]
    peak_r = np.array([c.params["peak_r_pt"] for c in train_clips])
    speeds = np.array([c.params["peak_wrist_speed_mps"] for c in train_clips])
    align = np.array([c.params["alignment_angle_deg"] for c in train_clips])
    return {
        "num_train_clips": len(train_clips),
        "hands": {"left": hands.count("left"), "right": hands.count("right")},
        "scott_bandwidth_m": bw,
        "paper_scott_bandwidth_m": PAPER_SCOTT_BANDWIDTH,
        "bandwidth_ratio_to_paper": {k: bw[k] / PAPER_SCOTT_BANDWIDTH[k] for k in bw},
        "target_ranges_m": {axis: [float(targets[:, i].min()), float(targets[:, i].max())]
                            for i, axis in enumerate("xyz")},
        "peak_r_pt": {"mean": float(peak_r.mean()), "min": float(peak_r.min()), "max": float(peak_r.max())},
        "alignment_angle_deg_at_mid_hold": {"mean": float(align.mean()), "min": float(align.min()),
                                            "max": float(align.max())},
        "peak_wrist_speed_mps": {"mean": float(speeds.mean()), "min": float(speeds.min()),
                                 "max": float(speeds.max())},
    }


def synthesize_dataset(
    out: str | os.PathLike,
    seed: int = 0,
    config: SynthConfig = SynthConfig(),
    progress: Callable[[int, int], None] | None = None,
    extra_files: Callable[[list], dict[str, bytes]] | None = None,
) -> dict:
    """Generate, mirror and write the dataset; return its manifest.

    The originals are ``train_000 … train_051`` (and ``test_000 …``); each has a ``_mirror`` twin.
    ``extra_files(entries)`` may add files computed from the clips (the CLI adds the task layer's
    target clusters); they are written inside the same atomic folder write.
    """
    check_output_folder(out)  # before minutes of work, not after
    rng = np.random.default_rng(seed)
    generator = PointingGenerator(config)
    drawn = generator.sample_targets(rng)
    num_train = config.num_left + config.num_right
    entries = []
    for i, (target, hand, facts) in enumerate(drawn):
        split, index = ("train", i) if i < num_train else ("test", i - num_train)
        clip = generator.make_clip(target, hand, facts, rng)
        clip.params["seed"] = seed
        name = f"{split}_{index:03d}"
        entries.append((f"{name}.npz", clip, split, {"mirror_of": None}))
        entries.append((f"{name}_mirror.npz", mirror_clip(clip), split, {"mirror_of": f"{name}.npz"}))
        if progress:
            progress(i + 1, len(drawn))
    train = [c for _, c, s, _ in entries if s == "train"]
    manifest = {
        "format": "pointing-amp-dataset",
        "format_version": 1,
        "source": "synthetic",
        "note": "SYNTHETIC pointing motions from pointing-amp's procedural generator; not motion capture, "
                "not the data of Deichler et al. (2023).",
        "generator": GENERATOR_VERSION,
        "seed": seed,
        "config": jsonable(dataclasses.asdict(config)),
        "calibration": calibration_report(train),
    }
    write_dataset(Path(out), entries, manifest, extra_files(entries) if extra_files else None)
    return {**manifest, "clips": [e[0] for e in entries]}


COMPARE_RTOL = 1e-9
"""Relative tolerance of :func:`compare_datasets` (absolute too, for values near 0): the generator's
floating point differs in the last bits between CPUs (a clip's duration 0.9262280523432237 on one,
…240 on another: 1e-14), never by this much unless the generator itself changed."""


def _close(a, b, rtol: float) -> bool:
    """Equal, numbers within ``rtol``, recursively through JSON-like values and arrays."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], rtol) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_close(x, y, rtol) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str) or a is None or b is None:
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return bool(np.isclose(a, b, rtol=rtol, atol=rtol, equal_nan=True))
    return a == b


def _npz_difference(a: Path, b: Path, rtol: float) -> str | None:
    with np.load(a) as x, np.load(b) as y:
        if sorted(x.files) != sorted(y.files):
            return f"arrays {sorted(x.files)} against {sorted(y.files)}"
        for key in sorted(x.files):
            u, v = x[key], y[key]
            if u.shape != v.shape or u.dtype.kind != v.dtype.kind:
                return f"{key}: shape {u.shape} {u.dtype} against {v.shape} {v.dtype}"
            if u.dtype.kind in "fc":  # a float32 array's last bit is 1e-7: its tolerance is 8 of them
                tol = max(rtol, 8 * float(np.finfo(u.dtype).eps))
                if not np.allclose(u, v, rtol=tol, atol=tol, equal_nan=True):
                    return f"{key}: differs by up to {float(np.nanmax(np.abs(u - v))):.3g}"
            elif u.dtype.kind == "U" and u.ndim == 0:  # a JSON document (the clip's params)
                try:
                    same = _close(json.loads(str(u)), json.loads(str(v)), rtol)
                except ValueError:
                    same = str(u) == str(v)
                if not same:
                    return f"{key}: differs"
            elif not np.array_equal(u, v):
                return f"{key}: differs"
    return None


def compare_datasets(a: str | os.PathLike, b: str | os.PathLike, rtol: float = COMPARE_RTOL) -> list[str]:
    """What differs between two dataset folders, one line per file (empty: the same): the same file
    names; clips (.npz) with the same arrays, numbers within ``rtol`` (float32 arrays within 8 units
    of their last place, ~1e-6); JSON files with the same
    content, numbers within ``rtol``; any other file byte for byte."""
    a, b = Path(a), Path(b)
    for folder in (a, b):
        if not folder.is_dir():
            raise FileNotFoundError(f"{folder}: no such dataset folder")
    names = {p.name for p in a.iterdir() if not p.name.startswith(".")}
    others = {p.name for p in b.iterdir() if not p.name.startswith(".")}
    out = [f"{n}: only in {a}" for n in sorted(names - others)] + [f"{n}: only in {b}" for n in sorted(others - names)]
    for name in sorted(names & others):
        x, y = a / name, b / name
        if x.read_bytes() == y.read_bytes():
            continue
        if name.endswith(".npz"):
            why = _npz_difference(x, y, rtol)
        elif name.endswith(".json"):
            try:
                why = None if _close(json.loads(x.read_text()), json.loads(y.read_text()), rtol) else "differs"
            except ValueError:
                why = "differs"
        else:
            why = "differs"
        if why:
            out.append(f"{name}: {why}")
    return out
