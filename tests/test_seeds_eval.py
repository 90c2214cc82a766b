"""Seeds in the evaluation (issue 19): a multi-seed run is evaluated seed by seed and reported as
the seeds' aggregate, its intervals over seeds."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pointing_task.evaluation.seeds import _mean_tree, aggregate
from pointing_task.evaluation.statistics import seed_interval

ROOT = Path(__file__).resolve().parent.parent


def test_seed_interval_hand_computed():
    lo, hi = seed_interval([1.0, 2.0, 3.0])  # mean 2, sd 1, t(0.975, 2) = 4.3027
    assert lo == pytest.approx(2 - 4.30265 / np.sqrt(3), abs=1e-4) and hi == pytest.approx(2 + 4.30265 / np.sqrt(3), abs=1e-4)
    assert seed_interval([0.5]) == [0.5, 0.5]


def test_the_aggregate_is_the_seeds_mean_with_intervals_over_seeds():
    a = {"kind": "physics", "grid": {"mean_r_pt": 0.5, "ci95": {"mean_r_pt": [0.49, 0.51]}},
         "referential_overall": {"forearm": {"mean": 0.4, "ci95": [0.3, 0.5]}},
         "kde_correlation": {"spearman_r": 0.2, "p_value": 0.01, "ci95": [0.1, 0.3]}, "about": {"run": "r/seed0"}}
    b = {"kind": "physics", "grid": {"mean_r_pt": 0.6, "ci95": {"mean_r_pt": [0.59, 0.61]}},
         "referential_overall": {"forearm": {"mean": 0.6, "ci95": [0.5, 0.7]}},
         "kde_correlation": {"spearman_r": 0.4, "p_value": 0.02, "ci95": [0.3, 0.5]}, "about": {"run": "r/seed1"}}
    tree = _mean_tree([a, b])
    assert tree["grid"]["mean_r_pt"] == pytest.approx(0.55)
    assert tree["grid"]["ci95"]["mean_r_pt"] == pytest.approx(seed_interval([0.5, 0.6]))
    assert tree["referential_overall"]["forearm"]["ci95"] == pytest.approx(seed_interval([0.4, 0.6]))
    assert tree["kde_correlation"]["ci95"] == pytest.approx(seed_interval([0.2, 0.4]))
    summary, table = aggregate("x", {"x@seed0": a, "x@seed1": b}, ["x@seed0", "x@seed1"])
    assert summary["about"]["seeds"] == ["x@seed0", "x@seed1"] and summary["about"]["seed_runs"] == ["r/seed0", "r/seed1"]
    assert table["measures"]["grid r_pt"]["values"] == [0.5, 0.6]
    assert table["measures"]["grid r_pt"]["sd"] == pytest.approx(np.std([0.5, 0.6], ddof=1))
    assert summary["about"]["seed_policies"] == [{}, {}]  # neither seed recorded policies here


def test_the_training_table_counts_every_seeds_policies_and_a_twin_once():
    from pointing_task.evaluation.report import _training_table

    def policy(seconds, kept):
        return {"iterations": 100, "kept_iteration": kept, "samples": 1_000_000, "seconds": seconds, "commit": "abc"}

    twin = {"iterations": 100, "kept_iteration": 99, "samples": 0, "seconds": 0, "mirror_of": "A", "commit": "abc"}
    seeds = [{"A": policy(60, 99), "B": twin}, {"A": policy(120, 49), "B": twin}]
    metrics = {"systems": {"x": {"about": {"policies": seeds[0], "seed_policies": seeds}},
                           "y": {"about": {"policies": seeds[0]}}}}
    _, header, rows, _ = _training_table(metrics, ["x", "y"])
    x, y = (dict(zip(header, r)) for r in rows)
    assert x["policies"] == "2 (1 mirrored) × 2 seeds" and y["policies"] == "2 (1 mirrored)"
    assert x["iterations"] == "200" and x["kept"] == "99/49" and x["samples"] == "2.0 M" and x["train min"] == "3"
    assert y["iterations"] == "100" and y["kept"] == "99" and y["train min"] == "1"


def test_a_two_seed_run_is_evaluated_and_reported_over_its_seeds(tmp_path):
    def cli(*args, timeout=600):
        r = subprocess.run([sys.executable, "-m", "experiments.cli", *map(str, args)], capture_output=True, text=True,
                           timeout=timeout, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        return r

    cli("train", ROOT / "experiments" / "smoke.yaml", "--seeds", 2, "--workers", 2, "--out", "runs")
    cli("eval", "--systems", "gt_nn", "smoke", "--policy-run", "smoke=runs/smoke", "--out", "ev", "--grid-per-axis", 3,
        "--referential-targets", 4, "--observers", 2)
    m = json.loads((tmp_path / "ev" / "metrics.json").read_text())
    assert list(m["systems"]) == ["gt_nn", "smoke"] and sorted(m["seed_runs"]) == ["smoke@seed0", "smoke@seed1"]
    per_seed = [m["seed_runs"][f"smoke@seed{k}"]["grid"]["mean_r_pt"] for k in (0, 1)]
    assert m["systems"]["smoke"]["grid"]["mean_r_pt"] == pytest.approx(np.mean(per_seed))
    assert m["systems"]["smoke"]["grid"]["ci95"]["mean_r_pt"] == pytest.approx(seed_interval(per_seed))
    assert m["seeds"]["smoke"]["measures"]["grid r_pt"]["values"] == pytest.approx(per_seed)
    grids = [np.loadtxt(tmp_path / "ev" / f"grid_smoke@seed{k}.csv", delimiter=",", skiprows=1, usecols=4) for k in (0, 1)]
    mean = np.loadtxt(tmp_path / "ev" / "grid_smoke.csv", delimiter=",", skiprows=1, usecols=4)
    np.testing.assert_allclose(mean, np.mean(grids, axis=0), rtol=1e-6)  # r_pt per point: the seeds' mean
    assert {c["a"] for c in m["comparisons"]["grid_r_pt"]} | {c["b"] for c in m["comparisons"]["grid_r_pt"]} == {"gt_nn", "smoke"}
    cli("report", "ev", "--out", "report.pdf")
    text = subprocess.run(["pdftotext", str(tmp_path / "report.pdf"), "-"], capture_output=True, text=True).stdout
    assert "Seeds: mean ± sd over training seeds" in text and "smoke (2 seeds)" in text


def test_main_trains_seeds_and_reports_over_them(tmp_path):
    """``pointing main --seeds 2 --workers 2`` on a copied smoke experiment: both seeds trained side by
    side, evaluated as one system over its seeds, and a second call loads them instead of training."""
    import shutil

    shutil.copy(ROOT / "experiments" / "smoke.yaml", tmp_path / "tiny.yaml")
    args = [sys.executable, "-m", "experiments.cli", "main", "--experiments", str(tmp_path / "tiny.yaml"), "--seeds", "2",
            "--workers", "2", "--out", "runs", "--grid-per-axis", "3", "--referential-targets", "4", "--observers", "2"]
    r = subprocess.run(args, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "smoke: trained into runs/smoke" in r.stdout and "jobs 2/2 done" in r.stderr
    m = json.loads((tmp_path / "runs" / "eval" / "metrics.json").read_text())
    assert m["seeds"]["smoke"]["seeds"] == ["smoke@seed0", "smoke@seed1"] and "smoke" in m["systems"]
    assert (tmp_path / "runs" / "report.pdf").is_file()
    r = subprocess.run(args, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert r.returncode == 0 and "smoke: loaded runs/smoke" in r.stdout, r.stderr
