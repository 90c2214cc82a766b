"""The run folder: what is finished, and that evaluation loads the kept policy.pt only."""

import os
import shutil
from pathlib import Path

import pytest

from pointing_task.evaluation.systems import SHIPPED_POLICIES, default_policy_run
from pointing_task.run_folder import RunFolder, RunNotFinished, experiment_tasks


def _copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("curves.csv"))
    return dst


def test_a_shipped_run_is_finished_and_loads_its_kept_policy(tmp_path):
    run = RunFolder(SHIPPED_POLICIES / "amp_pfnn_3")
    assert run.expected_tasks() == experiment_tasks(3) == [f"Pointing-K3-Cluster{k}-v0" for k in range(3)]
    assert run.is_finished() and not run.is_moglow and run.unfinished() == []
    assert run.checkpoint("Pointing-K3-Cluster1-v0").name == "policy.pt"
    moglow = RunFolder(SHIPPED_POLICIES / "moglow")
    assert moglow.is_moglow and moglow.is_finished() and moglow.checkpoint().name == "moglow.pt"


def test_a_run_still_training_is_not_finished_and_not_evaluated(tmp_path, monkeypatch):
    run = _copy_run(SHIPPED_POLICIES / "amp_pfnn_3", tmp_path / "runs" / "amp_pfnn_3")
    monkeypatch.chdir(tmp_path)
    assert default_policy_run("amp_pfnn_3") == Path("runs") / "amp_pfnn_3"  # finished here: used
    # cluster 2 has started (config.yaml) but has neither train.json nor its kept policy.pt yet
    os.remove(run / "Pointing-K3-Cluster2-v0" / "train.json")
    os.remove(run / "Pointing-K3-Cluster2-v0" / "policy.pt")
    (run / "Pointing-K3-Cluster2-v0" / "model_50.pt").write_bytes(b"a training checkpoint")
    folder = RunFolder(run)
    assert not folder.is_finished() and folder.unfinished() == ["Pointing-K3-Cluster2-v0"]
    assert default_policy_run("amp_pfnn_3") == SHIPPED_POLICIES / "amp_pfnn_3"  # the unfinished run is not picked
    with pytest.raises(RunNotFinished, match="not finished"):
        folder.checkpoint("Pointing-K3-Cluster2-v0")  # never the newest model_<it>.pt
    from pointing_task.evaluation.policy import PolicySystem

    with pytest.raises(RunNotFinished, match="Pointing-K3-Cluster2-v0"):
        PolicySystem(run)
    # a cluster that never started is missing too
    shutil.rmtree(run / "Pointing-K3-Cluster2-v0")
    assert folder.unfinished() == ["Pointing-K3-Cluster2-v0"] and not folder.is_finished()


def test_shipping_an_unfinished_run_names_what_is_missing(tmp_path):
    from experiments.config import ExperimentError
    from experiments.train import ship_run

    run = _copy_run(SHIPPED_POLICIES / "amp_pfnn_3", tmp_path / "amp_pfnn_3")
    os.remove(run / "Pointing-K3-Cluster0-v0" / "policy.pt")
    with pytest.raises(ExperimentError, match="not finished: Pointing-K3-Cluster0-v0"):
        ship_run(run, tmp_path / "shipped")
    assert not (tmp_path / "shipped").exists()
