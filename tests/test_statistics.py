"""The evaluation's intervals and tests, by hand (pointing_task/evaluation/statistics.py)."""

import numpy as np
import pytest

from pointing_task.evaluation.statistics import (ci95, holm, paired_comparisons, rank_biserial, signed_rank,
                                                 spearman_ci95)


def test_rank_biserial_by_hand():
    assert rank_biserial([1, 2, 3], [0, 0, 0]) == 1.0  # every difference positive
    assert rank_biserial([1, 2, -3], [0, 0, 0]) == 0.0  # ranks 1 + 2 against 3
    assert rank_biserial([1, -2, 3, 4], [0, 0, 0, 0]) == pytest.approx((8 - 2) / 10)
    assert rank_biserial([5, 5], [5, 5]) == 0.0  # no difference at all


def test_ci95_of_a_mean_covers_it_and_is_seeded():
    rng = np.random.default_rng(1)
    x = rng.normal(2.0, 1.0, 400)
    lo, hi = ci95(x)
    assert lo < x.mean() < hi
    # the percentile interval of a mean is about ±1.96 σ/√n (σ 1, n 400: ±0.098)
    assert hi - lo == pytest.approx(2 * 1.96 / 20, rel=0.15)
    assert ci95(x) == [lo, hi] and ci95(x, seed=1) != [lo, hi]
    assert ci95([3.0, 3.0, 3.0]) == [3.0, 3.0]  # no spread, no interval
    assert ci95([np.nan, 1.0, 1.0]) == [1.0, 1.0]


def test_paired_comparisons_holm_and_the_effect_direction():
    a = np.arange(1, 21, dtype=float)
    samples = {"high": a + 1.0, "low": a, "same": a.copy()}
    rows = {(r["a"], r["b"]): r for r in paired_comparisons(samples)}
    assert set(rows) == {("high", "low"), ("high", "same"), ("low", "same")}
    hl = rows[("high", "low")]
    assert hl["effect_size"] == 1.0 and hl["median_difference"] == 1.0 and hl["n"] == 20
    assert hl["p"] == pytest.approx(signed_rank(a + 1.0, a)[1])
    assert rows[("low", "same")]["p"] == 1.0 and rows[("low", "same")]["effect_size"] == 0.0
    # Holm over the three pairs: the two equal smallest p get ×3 and ×2 (then the running max), the 1 stays 1
    p = [r["p"] for r in rows.values()]
    np.testing.assert_allclose([r["p_holm"] for r in rows.values()], holm(p))
    assert hl["p_holm"] == pytest.approx(min(1.0, 3 * hl["p"]))
    with pytest.raises(ValueError, match="not paired"):
        paired_comparisons({"x": np.ones(3), "y": np.ones(4)})


def test_spearman_interval_by_hand():
    lo, hi = spearman_ci95(0.0, 1003)
    # z = 0, se = √(1 / 1000): ±1.96 · 0.0316 = ±0.062
    assert lo == pytest.approx(-0.06191, abs=1e-4) and hi == pytest.approx(0.06191, abs=1e-4)
    lo, hi = spearman_ci95(0.5, 103)
    assert lo < 0.5 < hi and hi - 0.5 < 0.5 - lo  # skewed towards 0 by Fisher's z


def test_verdict_rules_by_hand():
    from pointing_task.evaluation.verdicts import NOT_COMPARABLE, NOT_REPRODUCED, REPRODUCED, ordered, verdicts

    comp = [{"a": "x", "b": "y", "effect_size": 0.4, "p_holm": 0.001},
            {"a": "y", "b": "z", "effect_size": 0.3, "p_holm": 0.2}]
    assert ordered(comp, [("x", "y")])[0] == REPRODUCED
    assert ordered(comp, [("y", "x")])[0] == NOT_REPRODUCED  # the effect points the other way
    assert ordered(comp, [("y", "z")])[0] == NOT_REPRODUCED  # not significant
    assert ordered(comp, [("x", "w")])[0] == NOT_COMPARABLE

    def system(mean, ci):
        return {"grid": {"mean_r_pt": mean, "ci95": {"mean_r_pt": ci}},
                "kde_correlation": {"spearman_r": 0.0, "p_value": 0.5, "n": 100, "ci95": [-0.2, 0.2]},
                "referential_overall": {"forearm": {"mean": 0.95, "ci95": [0.9, 0.99]}},
                "naturalness": {"frechet_distance": 0.1, "ci95": {"frechet_distance": [0.05, 0.15]}}}

    metrics = {"systems": {"amp_pfnn_8": system(0.605, [0.595, 0.615]), "amp_base": system(0.55, [0.54, 0.56])},
               "comparisons": {}}
    rows = {r["claim"]: r for r in verdicts(metrics)}
    # 0.62 is within [0.595 − 0.02, 0.615 + 0.02]; 0.59 is not within [0.52, 0.58]
    assert rows["AMP-pfnn 8: mean r_pt"]["verdict"] == REPRODUCED
    assert rows["AMP base: mean r_pt"]["verdict"] == NOT_REPRODUCED
    assert rows["MoGlow: mean r_pt"]["verdict"] == NOT_COMPARABLE  # not evaluated
    # referential: the paper's 95.5 % ± 1.96·√(.955·.045/390) = [93.4, 97.6] overlaps ours [90, 99]
    assert rows["AMP-pfnn 8: accuracy"]["verdict"] == REPRODUCED
    assert rows["AMP base: accuracy"]["verdict"] == NOT_REPRODUCED  # 83.0 % [79.3, 86.7] against [90, 99]
    # density: the paper's AMP base r is −0.128 at p < 0.001, ours 0.0 at p 0.5: the significance differs
    assert rows["AMP base: Spearman r"]["verdict"] == NOT_REPRODUCED
