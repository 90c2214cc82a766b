"""``mirror_clusters``: one policy per mirror pair of clusters, its twin cluster served by it mirrored."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from experiments.amp_config import mirror_twins, trained_task_ids
from experiments.config import ExperimentError, load_experiment
from motions.mirror import mirror_points, mirror_qpos
from pointing_task.clusters import Partition, TargetClusters, load_clusters

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "experiments" / "smoke.yaml"


def _clusters(targets, labels) -> TargetClusters:
    targets, labels = np.asarray(targets, float), np.asarray(labels)
    centres = np.array([targets[labels == k].mean(axis=0) for k in range(labels.max() + 1)])
    part = Partition("3", 1.0, "meanshift", labels, centres)
    return TargetClusters(tuple(f"c{i}" for i in range(len(labels))), targets, {}, {"3": part})


def test_mirror_partners_of_hand_made_partitions():
    # right (−y), middle (y = 0 and its mirror ±0.1), left (+y): 0 ↔ 2, 1 is its own mirror
    targets = [[2, -1, 1], [2, -1.2, 1.5], [2, 0.1, 2], [2, -0.1, 2], [2, 1, 1], [2, 1.2, 1.5]]
    assert _clusters(targets, [0, 0, 1, 1, 2, 2]).mirror_partners("3").tolist() == [2, 1, 0]
    # the middle pair split between clusters: cluster 1's mirrors fall in cluster 2
    assert _clusters(targets, [0, 0, 1, 2, 2, 2]).mirror_partners("3") is None
    # a target whose mirror is not a training target (1.2 → −1.3)
    off = [[2, -1, 1], [2, -1.3, 1.5], [2, 0.1, 2], [2, -0.1, 2], [2, 1, 1], [2, 1.2, 1.5]]
    assert _clusters(off, [0, 0, 1, 1, 2, 2]).mirror_partners("3") is None


def test_shipped_partitions_mirror_pairs():
    clusters = load_clusters()
    assert clusters.mirror_partners(8).tolist() == [7, 6, 5, 4, 3, 2, 1, 0]
    assert clusters.mirror_partners(1).tolist() == [0]
    assert clusters.mirror_partners(3) is None  # MeanShift put a few y = 0 targets' mirrors apart (39 / 32 / 33)


def test_mirror_clusters_trains_the_lower_of_each_pair_and_refuses_what_it_cannot_share():
    exp = load_experiment(ROOT / "experiments" / "amp_pfnn_8.yaml", ["mirror_clusters=true"])
    assert trained_task_ids(exp) == [f"Pointing-K8-Cluster{k}-v0" for k in range(4)]
    assert mirror_twins(exp) == {f"Pointing-K8-Cluster{7 - k}-v0": f"Pointing-K8-Cluster{k}-v0" for k in range(4)}
    with pytest.raises(ExperimentError, match="not mirror-symmetric"):
        load_experiment(ROOT / "experiments" / "amp_pfnn_3.yaml", ["mirror_clusters=true"])
    with pytest.raises(ExperimentError, match="mirror_left"):
        load_experiment(ROOT / "experiments" / "amp_pfnn_8.yaml", ["mirror_clusters=true", "env.mirror_left=false"])
    base = load_experiment(ROOT / "experiments" / "amp_base.yaml", ["mirror_clusters=true"])
    assert mirror_twins(base) == {} and trained_task_ids(base) == ["Pointing-All-v0"]


@pytest.fixture(scope="module")
def mirrored_run(tmp_path_factory):
    from experiments.train import train_experiment

    out = tmp_path_factory.mktemp("mirror")
    exp = load_experiment(SMOKE, ["clusters=8", "mirror_clusters=true", "iterations=1", "validate_every=0",
                                  "env.mirror_left=true"])
    facts = train_experiment(exp, out)
    return exp, out / exp["name"], facts


def test_a_mirrored_run_trains_four_policies_and_is_finished_with_eight(mirrored_run):
    from experiments.kinds import experiment_kind

    exp, run, facts = mirrored_run
    assert [f["task"] for f in facts] == [f"Pointing-K8-Cluster{k}-v0" for k in range(4)]
    assert experiment_kind(exp).finished(run, exp)
    for k in range(4):
        src, twin = run / f"Pointing-K8-Cluster{k}-v0", run / f"Pointing-K8-Cluster{7 - k}-v0"
        assert (twin / "policy.pt").read_bytes() == (src / "policy.pt").read_bytes()
        t = json.loads((twin / "train.json").read_text())
        assert t["mirror_of"] == src.name and t["task"] == twin.name and t["seconds"] == 0 and t["samples"] == 0
        import yaml

        config = yaml.safe_load((twin / "config.yaml").read_text())
        assert config["task"] == twin.name and config["env_cfg"]["cluster"] == 7 - k
        assert not any(twin.glob("model_*.pt"))  # nothing to resume: it trains with its source


def test_a_twin_points_at_the_mirrored_target_as_its_source_does(mirrored_run):
    from pointing_task.evaluation.policy import PolicySystem

    _, run, _ = mirrored_run
    clusters = load_clusters()
    t = clusters.train_targets[clusters.partition(8).labels == 1][:2] + [0.05, 0.03, -0.04]
    targets = np.concatenate([t, mirror_points(t)])
    assert clusters.nearest_cluster(targets, 8).tolist() == [1, 1, 6, 6]  # source, source, twin, twin
    motions = PolicySystem(run).generate(targets)
    for a, b in zip(motions[:2], motions[2:]):
        assert a.hand != b.hand and a.qpos.shape == b.qpos.shape
        np.testing.assert_allclose(b.qpos, mirror_qpos(a.qpos), atol=1e-4)


def test_a_twin_lost_in_a_kill_is_written_by_the_resume(mirrored_run, tmp_path):
    from experiments.fanout import pending, plan_jobs

    exp, run, _ = mirrored_run
    copy = tmp_path / exp["name"]
    shutil.copytree(run, copy)
    shutil.rmtree(copy / "Pointing-K8-Cluster5-v0")  # the twin of cluster 2
    jobs = plan_jobs(exp, tmp_path, seeds=1)
    assert [j.task for j in jobs] == [f"Pointing-K8-Cluster{k}-v0" for k in range(4)]
    assert pending(jobs, exp) == []  # nothing to train, and the twin is back
    assert (copy / "Pointing-K8-Cluster5-v0" / "policy.pt").read_bytes() == \
        (copy / "Pointing-K8-Cluster2-v0" / "policy.pt").read_bytes()
