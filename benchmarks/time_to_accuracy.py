"""Learning evidence: train one cluster's AMP policy and record accuracy and style reward against
wall-clock (the evaluation module's metric on the cluster's grid points).

Every ``--eval-every`` minutes of training the deterministic policy is rolled out on the 1000-point
grid's points whose nearest training target lies in the cluster (paper's dispatch), and the mean raw
r_pt, its angle, the held fraction and the retracted fraction (the hand back within 10 cm of its
start at the end, as in every clip) are recorded, with the mean style reward of the last
iterations and the discriminator's accuracies. Evaluation time is not counted as training time.

    python benchmarks/time_to_accuracy.py experiments/amp_pfnn_8.yaml --task Pointing-K8-Cluster3-v0 \\
        --minutes 15 [--eval-every 2.5] [--out benchmarks/results/tta_amp_pfnn_8.json] [--set k=v ...] [--run DIR]

The final checkpoint and its config.yaml go to --run (a task folder that evaluation and
``benchmarks/discriminator_diagnosis.py`` load).
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiment")
    parser.add_argument("--task", required=True)
    parser.add_argument("--minutes", type=float, default=15.0)
    parser.add_argument("--eval-every", type=float, default=2.5)
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--run", default="/tmp/tta_run", help="where checkpoints go")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    from rsl_rl.runners import OnPolicyRunner

    from experiments.amp_config import apply_noise_schedules
    from experiments.config import load_experiment, train_cfg
    from experiments.train import learn_more, use_update_threads
    from experiments.validation import gesture_scores
    from motions.dataset import load_dataset
    from pointing_task import make_vec_env
    from pointing_task.clusters import nearest_cluster
    from pointing_task.evaluation.accuracy import spherical_grid
    from pointing_task.evaluation.policy import rollout_motions
    from pointing_task.registry import make_env_cfg

    exp = load_experiment(args.experiment, args.set)
    cfg = make_env_cfg(args.task, **exp["env"])
    grid = spherical_grid(load_dataset().targets("train"))
    if cfg.cluster is None:
        points = grid
    else:
        points = grid[np.atleast_1d(nearest_cluster(grid, cfg.num_clusters)) == cfg.cluster]
    torch.manual_seed(exp["seed"])
    env = make_vec_env(args.task, exp["num_envs"], seed=exp["seed"], **exp["env"])
    eval_env = make_vec_env(args.task, len(points), seed=1, **exp["env"])
    runner = OnPolicyRunner(env, copy.deepcopy(train_cfg(exp)), log_dir=None, device="cpu")
    if exp["init_from"]:  # a warm start, as training makes it (an experiment's name: beside --run)
        from experiments.train import init_source, warm_start

        run = Path(args.run) if args.run else Path("runs") / exp["name"] / args.task
        print(f"warm start from {warm_start(runner, init_source(exp['init_from'], run))}", file=sys.stderr)
    last: dict = {}
    use_update_threads(runner, exp["update_threads"], record=last)

    def evaluate():  # the gesture's structure too: is the hand back near its start at the end, as in the clips?
        return gesture_scores(rollout_motions(runner.get_inference_policy(), eval_env, points), points)

    curve, trained, samples, iterations = [], 0.0, 0, 0
    per_iteration = exp["num_envs"] * exp["runner"]["num_steps_per_env"]
    curve.append({"minutes": 0.0, "samples": 0, **evaluate()})
    print(json.dumps(curve[-1]), flush=True)
    next_eval = args.eval_every
    while trained < args.minutes:
        t0 = time.perf_counter()
        apply_noise_schedules(runner, exp, iterations)  # as training does, by iteration (the experiment's count)
        learn_more(runner, 10, continuing=iterations > 0, random_start=iterations == 0)
        trained += (time.perf_counter() - t0) / 60
        iterations += 10
        samples += 10 * per_iteration
        if trained >= next_eval or trained >= args.minutes:
            point = {"minutes": round(trained, 2), "samples": samples, **evaluate(),
                     "style_reward": last.get("amp_style_reward"), "task_reward": last.get("amp_task_reward"),
                     "disc_acc_policy": last.get("amp_acc_policy"), "disc_acc_expert": last.get("amp_acc_expert")}
            curve.append(point)
            print(json.dumps(point), flush=True)
            next_eval += args.eval_every
    Path(args.run).mkdir(parents=True, exist_ok=True)
    runner.save(str(Path(args.run) / f"model_{iterations}.pt"))  # a full checkpoint (discriminator too)
    from experiments.train import save_policy

    save_policy(runner, Path(args.run) / "policy.pt", iterations)  # what evaluation loads (pointing_task.run_folder)
    import yaml  # what evaluation.policy.load_policy and benchmarks/discriminator_diagnosis.py read

    (Path(args.run) / "config.yaml").write_text(yaml.safe_dump(
        {"experiment": exp, "task": args.task, "train_cfg": train_cfg(exp), "env_cfg": env.cfg.__dict__}, sort_keys=False))
    result = {"experiment": exp["name"], "task": args.task, "grid_points": int(len(points)),
              "set": args.set, "samples_per_s": samples / (trained * 60), "curve": curve}
    print(f"\n{'min':>6s} {'samples':>9s} {'r_pt':>6s} {'angle°':>7s} {'median°':>8s} {'held':>5s} {'back':>5s} "
          f"{'style':>6s} {'accel':>6s} {'peak95':>6s} {'free95':>6s} {'>5Hz':>5s} {'onset':>5s} {'D pol':>5s} {'D exp':>5s}")
    for p in curve:
        print(f"{p['minutes']:6.1f} {p['samples'] / 1e6:8.2f}M {p['mean_r_pt']:6.3f} {p['mean_angle_deg']:7.1f} "
              f"{p['median_angle_deg']:8.1f} {p['held_fraction']:5.2f} {p['retracted_fraction']:5.2f} "
              f"{p.get('style_reward') or 0:6.2f} {p['wrist_accel_rms_mps2']:6.1f} {p['peak_wrist_speed_p95_mps']:6.2f} "
              f"{p['free_arm_excursion_p95_m']:6.3f} {p['high_frequency_power']:5.2f} "
              f"{p.get('raise_onset_median_s', float('nan')):5.2f} {p.get('disc_acc_policy') or 0:5.2f} {p.get('disc_acc_expert') or 0:5.2f}")
    if args.out:
        from motions.clip import atomic_write_bytes

        atomic_write_bytes(Path(args.out), (json.dumps(result, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
