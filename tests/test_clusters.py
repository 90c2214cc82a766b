import json
import shutil

import numpy as np
import pytest

from pointing_task.clusters import (CLUSTERS_FILE, ClusterError, compute_clusters, load_clusters, nearest_cluster,
                                    write_clusters)


def _blobs():
    rng = np.random.default_rng(0)
    centres = np.array([[2.0, -3.0, 1.5], [2.0, 0.0, 1.5], [2.0, 3.0, 1.5]])
    return np.concatenate([c + 0.05 * rng.normal(size=(10, 3)) for c in centres])


def test_three_separated_blobs():
    targets = _blobs()
    c = compute_clusters([f"c{i}" for i in range(30)], targets)
    # Scott lateral bandwidth ≈ σ_y · n^(−1/7) = 2.49 · 30^(−1/7) ≈ 1.53 m < the 3 m blob spacing
    assert c.scott_bandwidth_m["lateral"] == pytest.approx(np.std(targets[:, 1], ddof=1) * 30 ** (-1 / 7))
    natural = c.partition("natural")
    assert natural.num_clusters == 3 and natural.method == "meanshift"
    # ordered right (−y) to left (+y)
    assert natural.labels[:10].tolist() == [0] * 10 and natural.labels[20:].tolist() == [2] * 10
    assert c.partition(1).num_clusters == 1 and c.partition(3).num_clusters == 3
    assert c.partition(8).num_clusters == 8 and set(c.partition(8).labels.tolist()) == set(range(8))
    # nearest training target decides (paper): a point near the left blob → cluster 2
    assert c.nearest_cluster(np.array([[2.2, 2.5, 1.0], [2.0, -2.9, 1.5]])).tolist() == [2, 0]
    with pytest.raises(ClusterError):
        c.partition(5)
    with pytest.raises(ClusterError):
        compute_clusters(list("abcde"), targets[::6], requested=(8,))  # 5 targets cannot make 8 clusters
    with pytest.raises(ClusterError, match="at least 4"):
        compute_clusters(["a", "b"], targets[:2])


def test_shipped_clusters(shipped):
    clusters = load_clusters(shipped.root)
    assert (shipped.root / CLUSTERS_FILE).is_file()
    for key, k in (("1", 1), ("3", 3), ("8", 8)):
        part = clusters.partition(key)
        assert part.num_clusters == k and np.bincount(part.labels).sum() == 104
    natural = clusters.partition("natural")
    assert natural.num_clusters >= 3
    assert natural.bandwidth_m == pytest.approx(clusters.scott_bandwidth_m["lateral"], abs=1e-6)
    azimuth = np.arctan2(natural.centres[:, 1], natural.centres[:, 0])
    assert np.all(np.diff(azimuth) >= -1e-9)
    train = shipped.targets("train")
    assert nearest_cluster(train[5]) == natural.labels[5]
    assert nearest_cluster(train[:7], num_clusters=8).tolist() == clusters.partition(8).labels[:7].tolist()


def test_missing_and_stale_clusters_file(shipped, tmp_path):
    ds = tmp_path / "ds"
    shutil.copytree(shipped.root, ds)
    (ds / CLUSTERS_FILE).unlink()
    computed = load_clusters(ds)  # computed in memory when absent
    assert computed.partition(8).num_clusters == 8
    path = write_clusters(ds)
    assert path.read_bytes() == (shipped.root / CLUSTERS_FILE).read_bytes()
    doc = json.loads(path.read_text())
    doc["train_clips"] = doc["train_clips"][::-1]
    path.write_text(json.dumps(doc))
    with pytest.raises(ClusterError, match="other training clips"):
        load_clusters(ds)
    path.write_text("{not json")
    with pytest.raises(ClusterError, match="not a valid clusters file"):
        load_clusters(ds)
