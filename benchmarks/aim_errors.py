"""Where does a policy's pointing error come from? Elevation against azimuth, per target azimuth.

Rolls a trained task folder's policy out on the 1000-point grid's points of its cluster (as
``time_to_accuracy.py`` does) and splits each gesture's error at its accuracy frame into the
forearm's elevation error and azimuth error (degrees, + = up / to the character's left), then groups
them by the target's azimuth. A policy that aims at the target has small errors of either sign in
every group; one that points in a fixed direction whatever the target shows errors that change sign
across the groups.

    python benchmarks/aim_errors.py RUN_TASK_FOLDER [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch


def forearm_errors(motions, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N,) total angle, elevation error and azimuth error (degrees) at each gesture's accuracy frame."""
    total, elevation, azimuth = [], [], []
    for motion, target in zip(motions, targets):
        acc = motion.accuracy(target)
        elbow, wrist = motion.pointing_arm()
        frame = max(acc.frame, 0)
        forearm, to_target = wrist[frame] - elbow[frame], target - wrist[frame]
        lift = lambda v: np.degrees(np.arcsin(v[2] / np.linalg.norm(v)))  # noqa: E731
        turn = np.degrees(np.arctan2(forearm[1], forearm[0]) - np.arctan2(to_target[1], to_target[0]))
        total.append(acc.angle_deg)
        elevation.append(lift(forearm) - lift(to_target))
        azimuth.append((turn + 180.0) % 360.0 - 180.0)
    return np.array(total), np.array(elevation), np.array(azimuth)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", help="a trained task folder (config.yaml and policy.pt or model_*.pt)")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    import yaml

    from motions.dataset import load_dataset
    from pointing_task.clusters import nearest_cluster
    from pointing_task.evaluation.accuracy import spherical_grid
    from pointing_task.evaluation.policy import load_policy, rollout_motions

    config = yaml.safe_load((Path(args.run) / "config.yaml").read_text())
    grid = spherical_grid(load_dataset().targets("train"))
    env_cfg = config["env_cfg"]
    if env_cfg.get("cluster") is None:
        points = grid
    else:
        points = grid[np.atleast_1d(nearest_cluster(grid, env_cfg["num_clusters"])) == env_cfg["cluster"]]
    policy, env = load_policy(args.run, len(points))
    total, elevation, azimuth = forearm_errors(rollout_motions(policy, env, points), points)
    target_azimuth = np.round(np.degrees(np.arctan2(points[:, 1], points[:, 0])), 1)
    rows = []
    print(f"{'target az°':>10s} {'n':>4s} {'angle°':>7s} {'elev err°':>10s} {'azim err° (mean ± sd)':>22s}")
    for az in np.unique(target_azimuth):
        s = target_azimuth == az
        rows.append({"target_azimuth_deg": float(az), "n": int(s.sum()), "angle_deg": float(total[s].mean()),
                     "elevation_error_deg": float(elevation[s].mean()), "azimuth_error_deg": float(azimuth[s].mean()),
                     "azimuth_error_sd_deg": float(azimuth[s].std())})
        print(f"{az:10.1f} {s.sum():4d} {total[s].mean():7.1f} {elevation[s].mean():10.1f} "
              f"{azimuth[s].mean():12.1f} ± {azimuth[s].std():4.1f}")
    print(f"all: angle {total.mean():.1f}°, elevation {elevation.mean():+.1f} ± {elevation.std():.1f}°, "
          f"azimuth {azimuth.mean():+.1f} ± {azimuth.std():.1f}°")
    if args.out:
        from motions.clip import atomic_write_bytes

        atomic_write_bytes(Path(args.out), (json.dumps({"run": args.run, "groups": rows}, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
