"""Training-target density at test points, and its rank correlation with accuracy (paper's table).

scipy ``gaussian_kde`` with Scott's rule on the training targets; the per-axis bandwidth reported is
√diag(kde.covariance) (σ_j · n^(−1/7)), the convention of :mod:`pointing_task.clusters`.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import gaussian_kde, spearmanr

PAPER_SPEARMAN = {
    # Deichler et al. 2023, Table: Spearman r between KDE density and accuracy (p < 0.05 marked *)
    "MoGlow": 0.718,
}


def kde_density(train_targets: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, dict]:
    """Density of the training targets at each point, and the per-axis bandwidth (x, y, z) in metres."""
    kde = gaussian_kde(np.asarray(train_targets, dtype=np.float64).T)
    bw = np.sqrt(np.diag(kde.covariance))
    return kde(np.asarray(points, dtype=np.float64).T), {"x": float(bw[0]), "y": float(bw[1]), "z": float(bw[2])}


def density_correlation(density: np.ndarray, accuracy: np.ndarray) -> dict:
    """Spearman r and p between density and accuracy (NaN-safe), with r's 95 % interval (Fisher z)."""
    from pointing_task.evaluation.statistics import spearman_ci95

    res = spearmanr(density, accuracy, nan_policy="omit")
    n = int(np.isfinite(accuracy).sum())
    return {"spearman_r": float(res.statistic), "p_value": float(res.pvalue), "n": n,
            "ci95": spearman_ci95(float(res.statistic), n)}
