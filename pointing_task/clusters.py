"""Target clusters of a dataset: MeanShift on the training targets with a Scott-rule bandwidth (paper).

Convention (stated exactly, because "Scott's rule" means different numbers in different libraries):

* The per-axis Scott bandwidth is scipy's: ``gaussian_kde(targets.T)`` with its default
  ``bw_method="scott"``; h_j = √diag(kde.covariance)_j = σ_j · n^(−1/7) (σ_j with ddof=1, d=3). On the
  paper's data this is [0.80, 0.36, 0.35] m (lateral, height, depth); see
  :func:`motions.synth_dataset.scott_bandwidth`.
* The *natural* clustering is scikit-learn's ``MeanShift`` (flat kernel: a ball of radius h,
  ``cluster_all=True``) on the 3-D world targets, with the scalar bandwidth h = the widest per-axis
  Scott bandwidth (the lateral one). The paper's single "univariate" bandwidth, 0.78 m, is of that
  size and gave it 8 clusters.
* A requested count k (the paper's ablation: 1, 3, 8) is MeanShift at the bandwidth that yields k
  clusters, found by bisection on a bandwidth scale; if no bandwidth gives exactly k (the count can
  jump), the smallest clusters of the finer clustering are merged into the nearest centre until k
  remain. ``method`` in the saved partition says which happened.

Clusters are ordered by the azimuth of their centre, from the character's right (−y) to its left, so
``Pointing-Cluster0-v0`` is the rightmost. The assignment is saved with the dataset as
``clusters.json``; :func:`load_clusters` refuses a file that does not match the dataset's training clips.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from motions.clip import atomic_write_bytes
from motions.dataset import DEFAULT_DATASET, load_manifest

CLUSTERS_FILE = "clusters.json"
REQUESTED_COUNTS = (1, 3, 8)
"""Cluster counts computed besides the natural one (the paper's AMP-pfnn 1 / 3 / 8)."""
_BISECTION_STEPS = 40


class ClusterError(ValueError):
    """Clusters that cannot be computed or do not match their dataset."""


@dataclasses.dataclass(frozen=True)
class Partition:
    """One clustering of the training targets."""

    key: str
    """``"natural"`` or the requested count as a string (``"3"``)."""
    bandwidth_m: float
    """MeanShift (flat kernel) radius used, metres."""
    method: str
    """``"meanshift"`` (the count came out of MeanShift) or ``"meanshift+merge"``."""
    labels: np.ndarray
    """(n_train,) cluster of each training clip, in the dataset's training-clip order."""
    centres: np.ndarray
    """(k, 3) mean target of each cluster, world metres."""

    @property
    def num_clusters(self) -> int:
        return int(self.centres.shape[0])

    def clip_indices(self, cluster: int) -> np.ndarray:
        """Indices (into the training split) of the clips of one cluster."""
        if not 0 <= cluster < self.num_clusters:
            raise ClusterError(f"cluster {cluster} does not exist; this partition has {self.num_clusters} "
                               f"(0 … {self.num_clusters - 1})")
        return np.flatnonzero(self.labels == cluster)


@dataclasses.dataclass(frozen=True)
class TargetClusters:
    """Every partition of one dataset's training targets."""

    train_files: tuple[str, ...]
    """File names of the training clips, in dataset order (what the labels refer to)."""
    train_targets: np.ndarray
    """(n_train, 3) their targets, world metres."""
    scott_bandwidth_m: dict
    """Per-axis Scott bandwidth (depth, lateral, height), metres."""
    partitions: dict
    """Partition per key (``"natural"``, ``"1"``, ``"3"``, ``"8"``)."""

    def partition(self, num_clusters: int | str = "natural") -> Partition:
        """The natural partition or the one with ``num_clusters`` clusters."""
        key = str(num_clusters)
        if key not in self.partitions:
            raise ClusterError(f"no partition with {num_clusters!r} clusters; available: {sorted(self.partitions)}")
        return self.partitions[key]

    def nearest_cluster(self, targets: np.ndarray, num_clusters: int | str = "natural") -> np.ndarray:
        """Cluster of the training target nearest (Euclidean) to each target: (N, 3) → (N,) ints."""
        t = np.atleast_2d(np.asarray(targets, dtype=np.float64))
        if t.ndim != 2 or t.shape[1] != 3 or not np.all(np.isfinite(t)):
            raise ClusterError(f"targets must be finite (N, 3) world metres, got shape {t.shape}")
        d = np.linalg.norm(t[:, None, :] - self.train_targets[None], axis=-1)
        return self.partition(num_clusters).labels[np.argmin(d, axis=1)]

    def mirror_partners(self, num_clusters: int | str = "natural", tol_m: float = 1e-6) -> np.ndarray | None:
        """partner[k]: the cluster that holds the mirror image (y → −y) of every target of cluster k,
        or None where the partition is not mirror-symmetric (a target's mirror is not a training
        target, or one cluster's mirrors fall in two clusters). A self-symmetric cluster is its own
        partner. Under ``mirror_left`` the policies of k and partner[k] solve the same problem
        (:mod:`pointing_task.symmetry`), which ``mirror_clusters`` uses to train one of the two."""
        labels = self.partition(num_clusters).labels
        mirrored = self.train_targets * np.array([1.0, -1.0, 1.0])
        d = np.linalg.norm(mirrored[:, None, :] - self.train_targets[None], axis=-1)
        match = np.argmin(d, axis=1)
        if np.any(d[np.arange(len(match)), match] > tol_m):
            return None
        partner = np.full(int(labels.max()) + 1, -1, dtype=np.int64)
        for k in range(len(partner)):
            images = np.unique(labels[match[labels == k]])
            if len(images) != 1:
                return None
            partner[k] = images[0]
        return partner if np.array_equal(partner[partner], np.arange(len(partner))) else None


def _meanshift(targets: np.ndarray, bandwidth: float) -> np.ndarray:
    from sklearn.cluster import MeanShift

    return MeanShift(bandwidth=bandwidth, cluster_all=True).fit(targets).labels_


def _ordered(targets: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relabel 0…k−1 by centre azimuth (right to left), then height; return labels and centres."""
    ids = np.unique(labels)
    centres = np.array([targets[labels == i].mean(axis=0) for i in ids])
    azimuth = np.round(np.arctan2(centres[:, 1], centres[:, 0]), 9)
    order = np.lexsort((centres[:, 2], azimuth))
    remap = np.empty(ids.max() + 1, dtype=np.int64)
    remap[ids[order]] = np.arange(len(ids))
    return remap[labels], centres[order]


def _merge_to(targets: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    """Merge the smallest cluster into the one with the nearest centre until k remain."""
    labels = labels.copy()
    while len(np.unique(labels)) > k:
        ids, sizes = np.unique(labels, return_counts=True)
        centres = np.array([targets[labels == i].mean(axis=0) for i in ids])
        small = int(np.lexsort((ids, sizes))[0])  # smallest, ties by id: deterministic
        d = np.linalg.norm(centres - centres[small], axis=1)
        d[small] = np.inf
        labels[labels == ids[small]] = ids[int(np.argmin(d))]
    return labels


def _partition_with(targets: np.ndarray, k: int, base_bandwidth: float) -> tuple[np.ndarray, float, str]:
    """MeanShift labels with exactly k clusters (bisection on the bandwidth, merge as a last resort)."""
    if k == 1:
        return np.zeros(len(targets), dtype=np.int64), math.inf, "meanshift"
    lo, hi = 0.02, 50.0  # bandwidth scales: lo gives ≥ k clusters, hi gives 1
    lo_labels = _meanshift(targets, lo * base_bandwidth)
    for _ in range(_BISECTION_STEPS):
        mid = math.sqrt(lo * hi)
        labels = _meanshift(targets, mid * base_bandwidth)
        count = len(np.unique(labels))
        if count == k:
            return labels, mid * base_bandwidth, "meanshift"
        if count > k:
            lo, lo_labels = mid, labels
        else:
            hi = mid
    return _merge_to(targets, lo_labels, k), lo * base_bandwidth, "meanshift+merge"


def feasible_counts(num_train: int) -> tuple[int, ...]:
    """The :data:`REQUESTED_COUNTS` that ``num_train`` training targets can be split into (a small
    imported dataset has no 8-cluster partition; its K8 tasks say so)."""
    return tuple(k for k in REQUESTED_COUNTS if k <= num_train)


def compute_clusters(train_files: Sequence[str], train_targets: np.ndarray,
                     requested: Sequence[int] = REQUESTED_COUNTS) -> TargetClusters:
    """The natural partition and one per requested count (see the module docstring)."""
    targets = np.asarray(train_targets, dtype=np.float64)
    if targets.ndim != 2 or targets.shape[1] != 3 or len(targets) < 4:
        raise ClusterError(f"need at least 4 training targets of shape (n, 3) (a 3-D KDE), got {targets.shape}")
    from motions.synth_dataset import scott_bandwidth

    bw = scott_bandwidth(targets)
    base = max(bw.values())
    partitions = {}
    labels, centres = _ordered(targets, _meanshift(targets, base))
    partitions["natural"] = Partition("natural", base, "meanshift", labels, centres)
    for k in requested:
        if not 1 <= k <= len(targets):
            raise ClusterError(f"cannot make {k} clusters from {len(targets)} training targets")
        raw, bandwidth, method = _partition_with(targets, int(k), base)
        labels, centres = _ordered(targets, raw)
        partitions[str(k)] = Partition(str(k), bandwidth, method, labels, centres)
    return TargetClusters(tuple(train_files), targets, bw, partitions)


def _round(x) -> list:
    return np.round(np.asarray(x, dtype=np.float64), 6).tolist()


def clusters_json(clusters: TargetClusters) -> bytes:
    """Deterministic JSON text of the clusters (what ``clusters.json`` holds)."""
    doc = {
        "format": "pointing-amp-clusters",
        "format_version": 1,
        "method": "sklearn.cluster.MeanShift, flat kernel, cluster_all=True, on the 3-D training targets "
                  "(world metres); natural bandwidth = the widest per-axis Scott bandwidth of "
                  "scipy.stats.gaussian_kde (sqrt(diag(kde.covariance)) = sigma_j * n^(-1/7)); a requested "
                  "count k: the bandwidth that gives k (bisection), else merge the smallest clusters",
        "order": "clusters sorted by the azimuth of their centre, from the character's right (-y) to its left",
        "scott_bandwidth_m": {k: round(v, 6) for k, v in clusters.scott_bandwidth_m.items()},
        "train_clips": list(clusters.train_files),
        "partitions": {
            key: {
                "num_clusters": p.num_clusters,
                "bandwidth_m": None if math.isinf(p.bandwidth_m) else round(p.bandwidth_m, 6),
                "method": p.method,
                "sizes": np.bincount(p.labels, minlength=p.num_clusters).tolist(),
                "centres_m": _round(p.centres),
                "labels": p.labels.tolist(),
            } for key, p in clusters.partitions.items()
        },
    }
    return (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode()


def cluster_files(entries: Sequence[tuple]) -> dict[str, bytes]:
    """Extra dataset files for :func:`motions.dataset.write_dataset` entries: ``{"clusters.json": ...}``."""
    train = [(name, clip) for name, clip, split, *_ in entries if split == "train"]
    clusters = compute_clusters([n for n, _ in train], np.array([c.target for _, c in train]),
                                feasible_counts(len(train)))
    return {CLUSTERS_FILE: clusters_json(clusters)}


def _train_records(root: Path) -> tuple[list[str], np.ndarray]:
    manifest = load_manifest(root)
    recs = [r for r in manifest["clips"] if r["split"] == "train"]
    if any("target" not in r for r in recs):
        raise ClusterError(f"{root}: the manifest's training clips lack 'target'; rewrite the dataset")
    return [r["file"] for r in recs], np.array([r["target"] for r in recs], dtype=np.float64)


def write_clusters(root: str | os.PathLike) -> Path:
    """(Re)compute the clusters of an existing dataset folder and save ``clusters.json`` atomically."""
    root = Path(root)
    files, targets = _train_records(root)
    path = root / CLUSTERS_FILE
    atomic_write_bytes(path, clusters_json(compute_clusters(files, targets, feasible_counts(len(files)))))
    return path


def _from_json(doc: dict, targets: np.ndarray) -> TargetClusters:
    parts = {}
    for key, p in doc["partitions"].items():
        bw = math.inf if p["bandwidth_m"] is None else float(p["bandwidth_m"])
        parts[key] = Partition(key, bw, p["method"], np.asarray(p["labels"], dtype=np.int64),
                               np.asarray(p["centres_m"], dtype=np.float64))
    return TargetClusters(tuple(doc["train_clips"]), targets, dict(doc["scott_bandwidth_m"]), parts)


def load_clusters(root: str | os.PathLike = DEFAULT_DATASET) -> TargetClusters:
    """The dataset's saved clusters; computed in memory when the folder has no ``clusters.json``.

    Raises:
        ClusterError: the file is unreadable or was made for other training clips.
    """
    root = Path(root)
    files, targets = _train_records(root)
    path = root / CLUSTERS_FILE
    if not path.is_file():
        return compute_clusters(files, targets, feasible_counts(len(files)))
    try:
        doc = json.loads(path.read_text())
        clusters = _from_json(doc, targets)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ClusterError(f"{path}: not a valid clusters file ({e}); run `pointing data clusters {root}`") from None
    if list(clusters.train_files) != files or any(len(p.labels) != len(files) for p in clusters.partitions.values()):
        raise ClusterError(f"{path} was made for other training clips than {root}'s manifest lists; "
                           f"run `pointing data clusters {root}`")
    return clusters


def nearest_cluster(target: np.ndarray, num_clusters: int | str = "natural",
                    dataset: str | os.PathLike = DEFAULT_DATASET) -> np.ndarray | int:
    """Cluster of the nearest training target (paper): (3,) → int, or (N, 3) → (N,) ints."""
    t = np.asarray(target, dtype=np.float64)
    labels = load_clusters(dataset).nearest_cluster(t, num_clusters)
    return int(labels[0]) if t.ndim == 1 else labels
