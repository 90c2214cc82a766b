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


def _k3_seed() -> Path:
    """One seed's folder of the shipped amp_pfnn_3 (3 cluster policies), whichever layout it ships in."""
    return RunFolder(SHIPPED_POLICIES / "amp_pfnn_3").primary()


def test_a_shipped_run_is_finished_and_loads_its_kept_policy(tmp_path):
    assert RunFolder(SHIPPED_POLICIES / "amp_pfnn_3").is_finished()
    run = RunFolder(_k3_seed())
    assert run.expected_tasks() == experiment_tasks(3) == [f"Pointing-K3-Cluster{k}-v0" for k in range(3)]
    assert run.is_finished() and not run.is_moglow and run.unfinished() == []
    assert run.checkpoint("Pointing-K3-Cluster1-v0").name == "policy.pt"
    moglow = RunFolder(SHIPPED_POLICIES / "moglow")
    assert moglow.is_moglow and moglow.is_finished() and moglow.checkpoint().name == "moglow.pt"


def test_a_run_still_training_is_not_finished_and_not_evaluated(tmp_path, monkeypatch):
    run = _copy_run(_k3_seed(), tmp_path / "runs" / "amp_pfnn_3")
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

    run = _copy_run(_k3_seed(), tmp_path / "amp_pfnn_3")
    os.remove(run / "Pointing-K3-Cluster0-v0" / "policy.pt")
    with pytest.raises(ExperimentError, match="not finished: Pointing-K3-Cluster0-v0"):
        ship_run(run, tmp_path / "shipped")
    assert not (tmp_path / "shipped").exists()


def _multi_seed(tmp_path: Path, seeds: int = 2) -> Path:
    """A multi-seed run made of copies of the shipped amp_base policy (seed<k>/Pointing-All-v0)."""
    root = tmp_path / "runs" / "amp_base"
    src = RunFolder(SHIPPED_POLICIES / "amp_base").primary()
    for k in range(seeds):
        shutil.copytree(src, root / f"seed{k}")
    return root


def test_a_multi_seed_run_is_finished_when_every_seed_is_and_loads_its_first_seed_alone(tmp_path, monkeypatch):
    from pointing_task.evaluation.policy import PolicySystem

    root = _multi_seed(tmp_path)
    folder = RunFolder(root)
    assert folder.is_multi_seed() and folder.primary() == root / "seed0"
    assert folder.expected_tasks() == ["Pointing-All-v0"] and folder.is_finished() and folder.unfinished() == []
    system = PolicySystem(root)  # alone (pointing point, the study's stimuli): its first seed
    assert system.run == root / "seed0" and system.describe()["seed"] == "seed0"
    monkeypatch.chdir(tmp_path)
    assert default_policy_run("amp_base") == Path("runs") / "amp_base"  # a finished multi-seed run is used
    os.remove(root / "seed1" / "Pointing-All-v0" / "policy.pt")
    assert not folder.is_finished() and folder.unfinished() == ["seed1/Pointing-All-v0"]
    assert default_policy_run("amp_base") == SHIPPED_POLICIES / "amp_base"
    assert not RunFolder(_k3_seed()).is_multi_seed()  # one seed's folder


def test_shipping_a_multi_seed_run_keeps_its_seeds_and_curves(tmp_path):
    from experiments.train import ship_run

    root = _multi_seed(tmp_path)
    (root / "seed1" / "Pointing-All-v0" / "model_0.pt").write_bytes(b"a training checkpoint: not shipped")
    ship_run(root, tmp_path / "shipped")
    for k in range(2):
        task = tmp_path / "shipped" / f"seed{k}" / "Pointing-All-v0"
        assert sorted(p.name for p in task.iterdir()) == ["config.yaml", "curves.csv", "policy.pt", "train.json"]
    assert RunFolder(tmp_path / "shipped").is_finished()


def test_main_takes_shipped_seeds_when_they_are_the_seeds_asked_for(tmp_path):
    from experiments.config import load_experiment
    from experiments.kinds import train_or_load

    shipped = _multi_seed(tmp_path, seeds=2)
    exp = load_experiment(Path(__file__).parent.parent / "experiments" / "amp_base.yaml")
    assert train_or_load(exp, tmp_path / "out", shipped=shipped, seeds=2) == (shipped, False)
    assert train_or_load(exp, tmp_path / "out", shipped=shipped) == (shipped, False)  # one seed asked: all shown
