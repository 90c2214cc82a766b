"""What Fréchet distances real clips reach against the 20 held-out clips: the scale on which a
system's distance (and issue 14's "≤ 2× GT-NN's") is read.

The evaluation's Fréchet distance compares a system's gestures at the test clips' targets with those
clips (:mod:`pointing_task.evaluation.naturalness`). GT-NN's gestures are training clips, so its
distance is what 20 real clips of the same data reach when each is chosen for its target. This script
draws other sets of 20 real training clips and measures them the same way:

* ``unmatched``: ``--draws`` random sets of 20 training clips, whatever their targets;
* ``matched_k``: for each test target, one of its ``k`` nearest training clips (by target) at random,
  ``--draws`` times (k = 1 is GT-NN itself);
* ``all_train``: every training clip at once (a large sample: the finite-sample part is smallest).

    python benchmarks/frechet_floor.py [--draws 30] [--k 2 3 5] [--seed 0] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def percentiles(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"p5": float(np.percentile(v, 5)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "min": float(v.min()), "max": float(v.max())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=30, help="random sets per kind")
    ap.add_argument("--k", type=int, nargs="+", default=[2, 3, 5], help="nearest clips to draw from (matched_k)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", help="write the result here as JSON")
    args = ap.parse_args(argv)
    if args.draws < 1 or any(k < 1 for k in args.k):
        print("error: --draws and --k must be ≥ 1", file=sys.stderr)
        return 2

    from motions.dataset import DEFAULT_DATASET, load_dataset
    from pointing_task.evaluation.naturalness import frechet_distance, window_features
    from pointing_task.evaluation.systems import Motion

    ds = load_dataset(DEFAULT_DATASET)
    test, train = ds.split("test"), ds.split("train")
    gt = np.concatenate([window_features(Motion.from_clip(c)) for c in test])
    feats = [window_features(Motion.from_clip(c)) for c in train]
    train_targets = np.array([c.target for c in train])
    test_targets = np.array([c.target for c in test])
    nearest = np.argsort(np.linalg.norm(test_targets[:, None] - train_targets[None], axis=-1), axis=1)
    rng = np.random.default_rng(args.seed)

    def fd(picks) -> float:
        return frechet_distance(np.concatenate([feats[i] for i in picks]), gt)

    result = {"about": "python benchmarks/frechet_floor.py " + " ".join(argv if argv is not None else sys.argv[1:]),
              "test_clips": len(test), "train_clips": len(train), "gt_nn": fd(nearest[:, 0]),
              "all_train": fd(range(len(train)))}
    result["unmatched"] = percentiles([fd(rng.choice(len(train), len(test), replace=False)) for _ in range(args.draws)])
    print(f"GT-NN (each test target's nearest clip) {result['gt_nn']:.4f}; all {len(train)} training clips "
          f"{result['all_train']:.4f}")
    print(f"unmatched: {len(test)} random training clips, {args.draws} draws: " + _line(result["unmatched"]))
    for k in args.k:
        draws = [fd(nearest[np.arange(len(test)), rng.integers(0, k, len(test))]) for _ in range(args.draws)]
        result[f"matched_{k}"] = percentiles(draws)
        print(f"matched_{k}: one of each test target's {k} nearest clips, {args.draws} draws: "
              + _line(result[f"matched_{k}"]))
    if args.out:
        from common import write_json

        write_json(args.out, result)
    return 0


def _line(p: dict) -> str:
    return f"median {p['median']:.4f} (5–95 % {p['p5']:.4f}–{p['p95']:.4f}; {p['min']:.4f}–{p['max']:.4f})"


if __name__ == "__main__":
    sys.exit(main())
