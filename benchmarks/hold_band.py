"""What the report's hold speed reads: how long each gesture stays near its reach, and how it moves there.

The report's hold speed (``naturalness.hold_speed``) is the median forward-difference speed of the
pointing wrist over the frames within 5 cm of its farthest distance from the start (the band). A
still hold gives a long band of slow frames; a gesture that rises, turns and comes straight back
gives a short band of frames moving in and out. Per system, over every fifth point of the 1000-point
grid, this prints the medians over the gestures of: the band's length (s); the wrist speed in the
band from differences over 1, 3 and 6 frames (equal for smooth motion, smaller at longer lags for a
zig-zag); and the net drift over the band (the distance between its first and last frame over its
duration), which a wrist that goes out and comes back keeps small however fast it moves; and the
pointing reward r_pt over the band, its mean beside its best frame. The paper's accuracy is the best
still frame, so a wrist that sweeps slowly through its reach scores the best direction it passes;
the band's mean is what a still hold keeps.

    python benchmarks/hold_band.py gt_nn NAME=RUN_FOLDER ... [--stride 5] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch

from motions.reward import pointing_reward
from pointing_task.evaluation.naturalness import HOLD_BAND_M

LAGS = (1, 3, 6)


def band_measures(wrist: np.ndarray, fps: float, elbow: np.ndarray | None = None,
                  target: np.ndarray | None = None) -> dict:
    """The band's measures of one (T, 3) pointing-wrist trajectory (see the module docstring); with the
    elbow's trajectory and the target, also the band's mean and best r_pt."""
    d = np.linalg.norm(wrist - wrist[0], axis=1)
    band = np.flatnonzero(d >= d.max() - HOLD_BAND_M)
    out = {"band_s": len(band) / fps,
           "drift_mps": float(np.linalg.norm(wrist[band[-1]] - wrist[band[0]]) / max((band[-1] - band[0]) / fps, 1 / fps))}
    for lag in LAGS:
        speed = np.linalg.norm(wrist[lag:] - wrist[:-lag], axis=1) * fps / lag
        rows = band[band < len(speed)]
        out[f"speed_lag{lag}_mps"] = float(np.median(speed[rows])) if len(rows) else 0.0
    if elbow is not None and target is not None:
        reward = pointing_reward(elbow[band], wrist[band], np.asarray(target, dtype=np.float64)[None])
        out["band_r_pt_mean"], out["band_r_pt_max"] = float(reward.mean()), float(reward.max())
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("systems", nargs="+", help="a registered system (gt_nn, ik) or NAME=RUN_FOLDER")
    parser.add_argument("--stride", type=int, default=5, help="every k-th grid point (default 5: 200 points)")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from motions.dataset import load_dataset
    from pointing_task.evaluation.accuracy import spherical_grid
    from pointing_task.evaluation.systems import load_system

    grid = spherical_grid(load_dataset().targets("train"))[::args.stride]
    table = {}
    for spec in args.systems:
        name, _, run = spec.partition("=")
        motions = load_system(name, **({"run": run} if run else {})).generate(grid)
        rows = [band_measures(wrist, m.fps, elbow, target)
                for m, target in zip(motions, grid) for elbow, wrist in [m.pointing_arm()]]
        table[name] = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
        t = table[name]
        speeds = " / ".join(f"{t[f'speed_lag{lag}_mps']:.3f}" for lag in LAGS)
        print(f"{name:12s} band {t['band_s']:.2f} s, speed in it {speeds} m/s (lags {LAGS}), net drift "
              f"{t['drift_mps']:.3f} m/s, r_pt in it {t['band_r_pt_mean']:.3f} mean, {t['band_r_pt_max']:.3f} best")
    if args.out:
        from common import write_json

        write_json(args.out, {"systems": args.systems, "grid_points": len(grid), "medians": table})
    return 0


if __name__ == "__main__":
    sys.exit(main())
