"""Which checkpoint of a cluster policy's training would each target set have kept: every saved
``model_<it>.pt`` of a task folder scored (the validator's gesture score, experiments/validation.py)
on two target sets side by side:

* ``region``: targets drawn uniformly from the half-cylinder (the paper's test sampler) whose nearest
  training target is in the policy's cluster, i.e. where evaluation sends this policy; never the grid;
* ``grid``: the 1000-point evaluation grid's points of the cluster (what the report measures).

It answers whether a validation on the dispatch region would pick a checkpoint that points better
on the grid than the kept one (the training validation draws a clip's target ± half the target box).

    python benchmarks/checkpoint_scores.py RUN/seed0/Pointing-K8-Cluster1-v0 [--from 999] [--region 128]
        [--out benchmarks/results/checkpoint_scores_X.json]

One line per checkpoint as it is scored; the Spearman correlation of the two and each one's pick at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", help="a task folder of a `pointing train` run, with its model_<it>.pt checkpoints")
    parser.add_argument("--from", dest="first", type=int, default=0, help="first checkpoint iteration to score")
    parser.add_argument("--region", type=int, default=128, help="region targets")
    parser.add_argument("--seed", type=int, default=123, help="seed of the region targets")
    parser.add_argument("--out")
    args = parser.parse_args(argv)

    import numpy as np
    import torch
    import yaml
    from scipy import stats

    from experiments.validation import PEAK_SPEED_LIMIT, clips_peak_speed, gesture_scores
    from motions.dataset import load_dataset
    from pointing_task.clusters import nearest_cluster
    from pointing_task.evaluation.accuracy import cylinder_ranges, sample_cylinder, spherical_grid
    from pointing_task.evaluation.policy import (checkpoint_iteration, load_actor, model_checkpoints, rollout_motions,
                                                 task_env)
    from pointing_task.registry import make_env_cfg

    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "1")))
    run = Path(args.run)
    if not (run / "config.yaml").is_file():
        sys.exit(f"{run}: not a task folder of a `pointing train` run (no config.yaml)")
    config = yaml.safe_load((run / "config.yaml").read_text())
    cfg = make_env_cfg(config["task"])
    checkpoints = [c for c in model_checkpoints(run) if checkpoint_iteration(c) >= args.first]
    if not checkpoints:
        sys.exit(f"{run}: no model_<it>.pt checkpoint from iteration {args.first} on")
    train = load_dataset(cfg.dataset).split("train")
    targets = np.array([c.target for c in train])
    label = (lambda p: nearest_cluster(p, cfg.num_clusters) == cfg.cluster) if cfg.cluster is not None \
        else (lambda p: np.ones(len(p), dtype=bool))
    grid = spherical_grid(targets)
    pool = sample_cylinder(20000, cylinder_ranges(targets), np.random.default_rng(args.seed))
    sets = {"region": pool[label(pool)][:args.region], "grid": grid[label(grid)]}
    peak = PEAK_SPEED_LIMIT * clips_peak_speed(train)
    envs = {name: task_env(run, len(t)) for name, t in sets.items()}
    rows = []
    for ck in checkpoints:
        row = {"checkpoint": checkpoint_iteration(ck)}
        for name, t in sets.items():
            s = gesture_scores(rollout_motions(load_actor(run, envs[name], ck), envs[name], t), t, peak)
            row.update({f"{name}_score": s["score"], f"{name}_r_pt": s["mean_r_pt"],
                        f"{name}_median_deg": s["median_angle_deg"]})
        rows.append(row)
        print(json.dumps({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
    region = np.array([r["region_score"] for r in rows])
    grid_r = np.array([r["grid_r_pt"] for r in rows])
    summary = {"run": str(run), "task": config["task"], "region_targets": len(sets["region"]),
               "grid_points": len(sets["grid"]), "checkpoints": rows,
               "spearman_region_grid": float(stats.spearmanr(region, grid_r)[0]) if len(rows) > 2 else None,
               "region_pick": rows[int(region.argmax())]["checkpoint"], "grid_best": rows[int(grid_r.argmax())]["checkpoint"]}
    print(f"{len(rows)} checkpoints: Spearman(region score, grid r_pt) {summary['spearman_region_grid']}; "
          f"the region's pick {summary['region_pick']} (grid r_pt {grid_r[region.argmax()]:.4f}), "
          f"the grid's best {summary['grid_best']} ({grid_r.max():.4f})")
    if args.out:
        tmp = Path(args.out).with_suffix(".tmp")
        tmp.write_text(json.dumps(summary, indent=1))
        tmp.replace(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
