"""A per-cluster system's grid results split by the cluster each grid point is sent to.

The evaluation sends every target to the policy of its nearest training target's cluster
(``pointing_task.clusters.nearest_cluster``); this splits an evaluation folder's per-point grid CSV
(``grid_<system>.csv``, written by ``pointing eval``) the same way and prints, per cluster: the
number of grid points, the mean r_pt, the retracted fraction and the median rest gap and hold speed.
With ``--run`` (the system's run folder, or one seed folder of it), each cluster's line also has
its policy's kept iteration and validation score from train.json. A weak cluster policy shows as one
cluster's line, where the grid mean only shows a lower number.

    python benchmarks/cluster_breakdown.py EVAL_DIR [--system amp_pfnn_8] [--clusters 8] [--run RUN]
        [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

MEASURES = ("r_pt", "retracted", "rest_gap_m", "hold_speed_mps")


def breakdown(grid, labels: np.ndarray, num_clusters: int) -> list[dict]:
    """Per cluster 0..num_clusters−1 of ``labels`` (one per row of the ``grid`` DataFrame): its points,
    mean r_pt, retracted fraction, median rest gap (m) and hold speed (m/s); NaN where it has none."""
    rows = []
    for k in range(num_clusters):  # pandas gives NaN for an empty cluster's mean and median
        part = grid[labels == k]
        rows.append({"cluster": k, "points": int(len(part)), "mean_r_pt": float(part["r_pt"].mean()),
                     "retracted_fraction": float(part["retracted"].astype(bool).mean()),
                     "rest_gap_median_m": float(part["rest_gap_m"].median()),
                     "hold_speed_median_mps": float(part["hold_speed_mps"].median())})
    return rows


def kept_validations(run: Path, num_clusters: int) -> dict[int, dict]:
    """{cluster: its task's train.json kept iteration and validation score} of a run folder's
    ``Pointing-K<k>-Cluster<c>-v0`` tasks (a mirrored twin without its own train.json is left out)."""
    out = {}
    for task in sorted(run.glob(f"Pointing-K{num_clusters}-Cluster*-v0")):
        match = re.search(r"Cluster(\d+)-v0$", task.name)
        doc = task / "train.json"
        if match and doc.is_file():
            facts = json.loads(doc.read_text())
            out[int(match.group(1))] = {"kept_iteration": facts.get("kept_iteration"),
                                        "validation_score": facts.get("kept", {}).get("score")}
    return out


def cluster_count(system: str) -> int | None:
    """The cluster count a system's name ends in (``amp_pfnn_8``, or one seed's ``amp_pfnn_8@seed1``;
    an evaluation names each seed's grid CSV so), or None."""
    found = re.search(r"(\d+)(@seed\d+)?$", system)
    return int(found.group(1)) if found else None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("eval_dir", help="a `pointing eval` output folder")
    parser.add_argument("--system", default="amp_pfnn_8")
    parser.add_argument("--clusters", type=int, help="the partition (default: the number in the system's name)")
    parser.add_argument("--run", help="the system's run folder (or one seed folder): adds each policy's kept validation")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    import pandas as pd

    from pointing_task.clusters import nearest_cluster

    path = Path(args.eval_dir) / f"grid_{args.system}.csv"
    if not path.is_file():
        print(f"error: {path} does not exist (run `pointing eval --systems {args.system} --out {args.eval_dir}`)",
              file=sys.stderr)
        return 2
    k = args.clusters if args.clusters is not None else cluster_count(args.system)
    if k is None:
        print(f"error: --clusters is needed: {args.system!r} does not end in its cluster count", file=sys.stderr)
        return 2
    grid = pd.read_csv(path)
    missing = [c for c in ("x", "y", "z", *MEASURES) if c not in grid.columns]
    if missing:
        print(f"error: {path} lacks the column(s) {', '.join(missing)}", file=sys.stderr)
        return 2
    labels = np.asarray(nearest_cluster(grid[["x", "y", "z"]].to_numpy(float), k))
    rows = breakdown(grid, labels, k)
    kept = kept_validations(Path(args.run), k) if args.run else {}
    for row in rows:
        row.update(kept.get(row["cluster"], {}))
        extra = "" if "validation_score" not in row else (
            f"; kept iteration {row['kept_iteration']}, validation score {row['validation_score']:.3f}")
        print(f"cluster {row['cluster']}: {row['points']} points, r_pt {row['mean_r_pt']:.3f}, retracted "
              f"{row['retracted_fraction']:.2f}, rest gap {row['rest_gap_median_m'] * 100:.1f} cm, hold "
              f"{row['hold_speed_median_mps']:.3f} m/s{extra}")
    if args.out:
        from common import write_json

        write_json(args.out, {"eval_dir": str(args.eval_dir), "system": args.system, "clusters": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
