"""Where on the grid a system loses accuracy: its grid results by direction from the character.

The 1000-point grid is 10 azimuths × 10 elevations × 10 radii about the grid centre
(``pointing_task.evaluation.accuracy.spherical_grid``). This bins an evaluation folder's per-point
grid CSV (``grid_<system>.csv``, written by ``pointing eval``) by azimuth and elevation (equal-width
bins over the grid's range; each cell holds one direction's radii) and prints, per cell, the mean
r_pt of the system and of a reference system (default GT-NN), and the system's median hold speed.
For a multi-seed system that CSV holds each point's mean over the seeds (the evaluation writes it
so). It also prints the Spearman correlation over the points between r_pt and hold speed, and the
share of the system's shortfall below ``--level`` (default the paper's 0.62 for AMP-pfnn) that each
azimuth column carries.

    python benchmarks/grid_directions.py EVAL_DIR [--system amp_pfnn_8] [--reference gt_nn]
        [--bins 10] [--level 0.62] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

COLUMNS = ("x", "y", "z", "r_pt", "hold_speed_mps")


def direction_bins(points: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(azimuth bin, elevation bin) of each (N, 3) point about the grid centre, and each bin's mean
    angle in degrees (NaN if empty): ``bins`` equal-width bins over the points' azimuth and elevation
    ranges (the grid's 10 directions per axis fall one to a bin)."""
    from pointing_task.evaluation.accuracy import polar

    _, az, el = polar(np.asarray(points, dtype=np.float64))
    out = []
    for angle in (np.degrees(az), np.degrees(el)):
        lo, hi = float(angle.min()), float(angle.max())
        width = (hi - lo) / bins if hi > lo else 1.0
        index = np.clip(np.floor((angle - lo) / width).astype(int), 0, bins - 1)
        out += [index, np.array([angle[index == b].mean() if (index == b).any() else np.nan for b in range(bins)])]
    return out[0], out[2], out[1], out[3]


def cell_table(a_bin: np.ndarray, e_bin: np.ndarray, values: np.ndarray, bins: int, how: str = "mean") -> np.ndarray:
    """(bins elevations, bins azimuths) table of ``values`` per cell, NaN where a cell is empty."""
    table = np.full((bins, bins), np.nan)
    for i in range(bins):
        for j in range(bins):
            cell = values[(e_bin == i) & (a_bin == j)]
            if len(cell):
                table[i, j] = float(np.mean(cell) if how == "mean" else np.median(cell))
    return table


def shortfall_by_column(a_bin: np.ndarray, r_pt: np.ndarray, level: float, bins: int) -> np.ndarray:
    """Each azimuth column's share of Σ max(0, level − r_pt) over all points (zeros if there is none)."""
    short = np.maximum(level - np.asarray(r_pt, dtype=np.float64), 0.0)
    total = short.sum()
    return np.array([short[a_bin == j].sum() / total if total > 0 else 0.0 for j in range(bins)])


def load_grid(eval_dir: Path, system: str):
    """The system's grid points (DataFrame): ``grid_<system>.csv``, which for a multi-seed system the
    evaluation writes as each point's mean over the seeds' CSVs (``evaluation.seeds.mean_table``)."""
    import pandas as pd

    path = eval_dir / f"grid_{system}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist (run `pointing eval --systems {system} --out {eval_dir}`)")
    frame = pd.read_csv(path)
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"{path} lacks the column(s) {', '.join(missing)}")
    return frame[list(COLUMNS)]


def _print_table(title: str, table: np.ndarray, az: np.ndarray, el: np.ndarray, fmt: str) -> None:
    print(title)
    print("  el \\ az " + " ".join(f"{a:6.0f}" for a in az))
    for i in range(len(el) - 1, -1, -1):  # high targets first
        print(f"  {el[i]:7.0f} " + " ".join("     -" if np.isnan(v) else format(v, fmt).rjust(6) for v in table[i]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("eval_dir", help="a `pointing eval` output folder")
    parser.add_argument("--system", default="amp_pfnn_8")
    parser.add_argument("--reference", default="gt_nn")
    parser.add_argument("--bins", type=int, default=10)
    parser.add_argument("--level", type=float, default=0.62, help="the shortfall's level (paper: 0.62)")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    from scipy.stats import spearmanr

    eval_dir = Path(args.eval_dir)
    if args.bins < 1:
        print("error: --bins must be ≥ 1", file=sys.stderr)
        return 2
    try:
        grid = load_grid(eval_dir, args.system)
        ref = load_grid(eval_dir, args.reference)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not np.allclose(grid[["x", "y", "z"]].to_numpy(), ref[["x", "y", "z"]].to_numpy()):
        print(f"error: {args.system} and {args.reference} are not on the same grid points", file=sys.stderr)
        return 2
    a_bin, e_bin, az, el = direction_bins(grid[["x", "y", "z"]].to_numpy(), args.bins)
    r_pt, hold = grid["r_pt"].to_numpy(float), grid["hold_speed_mps"].to_numpy(float)
    tables = {"r_pt": cell_table(a_bin, e_bin, r_pt, args.bins),
              f"{args.reference}_r_pt": cell_table(a_bin, e_bin, ref["r_pt"].to_numpy(float), args.bins),
              "hold_speed_median_mps": cell_table(a_bin, e_bin, hold, args.bins, how="median")}
    ok = np.isfinite(r_pt) & np.isfinite(hold)
    rho, p = spearmanr(r_pt[ok], hold[ok])
    share = shortfall_by_column(a_bin, r_pt, args.level, args.bins)
    print(f"{args.system}, {len(grid)} points; mean r_pt {r_pt.mean():.3f}, "
          f"{args.reference} {ref['r_pt'].mean():.3f}")
    _print_table(f"mean r_pt of {args.system}", tables["r_pt"], az, el, ".3f")
    _print_table(f"mean r_pt of {args.reference}", tables[f"{args.reference}_r_pt"], az, el, ".3f")
    _print_table(f"median hold speed of {args.system}, m/s", tables["hold_speed_median_mps"], az, el, ".3f")
    print(f"Spearman r_pt ~ hold speed over the points: {rho:+.2f} (p {p:.1e}, n {int(ok.sum())})")
    print(f"share of the shortfall below {args.level} by azimuth column: "
          + " ".join(f"{a:.0f}°: {s:.2f}" for a, s in zip(az, share)))
    if args.out:
        from common import write_json

        write_json(args.out, {"eval_dir": str(eval_dir), "system": args.system,
                              "reference": args.reference, "azimuth_deg": [None if np.isnan(a) else a for a in az.tolist()],
                              "elevation_deg": [None if np.isnan(e) else e for e in el.tolist()],
                              "tables": {k: [[None if np.isnan(v) else v for v in row] for row in t.tolist()]
                                         for k, t in tables.items()},
                              "spearman_r_pt_hold_speed": {"rho": float(rho), "p": float(p), "n": int(ok.sum())},
                              "level": args.level, "shortfall_share_by_azimuth": share.tolist()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
