"""Fan-out (issue 19): every (policy × seed) as a job, on local worker processes or on Ray; failed
jobs named, the rest finished, --resume continuing only what is missing."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from experiments.config import load_experiment
from experiments.fanout import job_experiment, plan_jobs, threads_per_worker

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "experiments" / "smoke.yaml"


def _train(*args, cwd, timeout=600):
    return subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(SMOKE), "--out", "runs", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


def test_jobs_layout_seeds_and_threads(tmp_path):
    exp = load_experiment(SMOKE)
    one = plan_jobs(exp, tmp_path, seeds=1)
    assert [j.run for j in one] == [tmp_path / "smoke" / "Pointing-All-v0"]  # one seed: the one-seed layout
    two = plan_jobs(exp, tmp_path, seeds=2)
    assert [j.run for j in two] == [tmp_path / "smoke" / f"seed{k}" / "Pointing-All-v0" for k in (0, 1)]
    assert [j.name for j in two] == ["seed0/Pointing-All-v0", "seed1/Pointing-All-v0"]
    pfnn8 = load_experiment(ROOT / "experiments" / "amp_pfnn_8.yaml")
    jobs = plan_jobs(pfnn8, tmp_path, seeds=3)
    assert len(jobs) == 12 and len({j.run for j in jobs}) == 12  # 4 mirror pairs × 3 seeds (mirror_clusters)
    assert job_experiment(exp, two[1], threads=1)["seed"] == exp["seed"] + 1
    assert job_experiment(pfnn8, jobs[9], threads=1)["update_threads"] == 1 and pfnn8["update_threads"] == 2  # a copy
    assert job_experiment(pfnn8, jobs[9], threads=4)["update_threads"] == 2
    assert job_experiment(pfnn8, jobs[9], threads=4)["env"]["nthread"] == 4 and "nthread" not in pfnn8["env"]
    assert threads_per_worker(2, cores=2) == 1 and threads_per_worker(3, cores=16) == 5 and threads_per_worker(4, cores=2) == 1


def _kept_actor(run: Path) -> dict:
    return torch.load(run / "policy.pt", map_location="cpu", weights_only=False)


def test_two_seeds_on_two_local_workers_then_a_failed_job_and_resume(tmp_path):
    r = _train("--seeds", 2, "--workers", 2, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "2 job(s) of 2 (2 seed(s) × 1 policy) on 2 local worker(s), 1 thread(s) each" in r.stdout
    assert "jobs 2/2 done" in r.stderr
    runs = [tmp_path / "runs" / "smoke" / f"seed{k}" / "Pointing-All-v0" for k in (0, 1)]
    facts = [json.loads((run / "train.json").read_text()) for run in runs]
    assert all(f["iterations"] == 3 and f["kept"] for f in facts)  # kept by the validation path
    seeds = [yaml.safe_load((run / "config.yaml").read_text())["experiment"]["seed"] for run in runs]
    assert seeds[1] == seeds[0] + 1
    a, b = (_kept_actor(run)["actor_state_dict"] for run in runs)
    assert a.keys() == b.keys() and any(not torch.equal(a[k], b[k]) for k in a)  # two seeds, two policies

    # one seed's folder is blocked by a file: that job fails by name, the others still run
    blocked = tmp_path / "runs2" / "smoke" / "seed1"
    blocked.parent.mkdir(parents=True)
    blocked.write_text("not a folder")
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(SMOKE), "--out", "runs2", "--seeds", "2",
                        "--workers", "2"], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    assert "failed: seed1/Pointing-All-v0:" in r.stderr and "1 job(s) done, 1 failed" in r.stdout
    assert (tmp_path / "runs2" / "smoke" / "seed0" / "Pointing-All-v0" / "train.json").is_file()
    blocked.unlink()
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(SMOKE), "--seeds", "2", "--workers", "2",
                        "--resume", "runs2/smoke"], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "1 job(s) of 2" in r.stdout  # only the missing one
    assert (tmp_path / "runs2" / "smoke" / "seed1" / "Pointing-All-v0" / "train.json").is_file()


def test_the_same_through_ray_on_a_local_instance(tmp_path):
    pytest.importorskip("ray")
    r = _train("--seeds", 2, "--ray", "local", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "on Ray (local)" in r.stdout and "jobs 2/2 done" in r.stderr
    for k in (0, 1):
        facts = json.loads((tmp_path / "runs" / "smoke" / f"seed{k}" / "Pointing-All-v0" / "train.json").read_text())
        assert facts["iterations"] == 3 and facts["kept"]


def test_fanout_refuses_moglow_and_bad_counts(tmp_path):
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(ROOT / "experiments" / "moglow.yaml"),
                        "--seeds", "2"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "fan out AMP experiments" in r.stderr
    r = _train("--seeds", 0, cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and "--seeds must be at least 1" in r.stderr
    r = _train("--workers", 0, cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and "--workers must be at least 1" in r.stderr


def test_main_s_training_path_fans_the_policies_out(tmp_path):
    """``pointing main --train --workers W`` trains through ExperimentKind.train(workers=W): the
    experiment's policies as jobs, the one-seed layout, train.json facts back."""
    from experiments.kinds import experiment_kind

    exp = load_experiment(SMOKE, ["iterations=2"])
    facts = experiment_kind(exp).train(exp, tmp_path, workers=2)
    assert [f["task"] for f in facts] == ["Pointing-All-v0"] and facts[0]["iterations"] == 2
    assert (tmp_path / "smoke" / "Pointing-All-v0" / "policy.pt").is_file()
    assert experiment_kind(exp).finished(tmp_path / "smoke", exp)


def test_device_cuda_without_a_gpu_is_one_line(tmp_path):
    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU: the cuda path is checked by `pointing train --device cuda` itself")
    r = _train("--device", "cuda", cwd=tmp_path, timeout=120)
    assert r.returncode == 2 and "torch sees no CUDA device" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "runs").exists()


def test_device_cpu_is_the_learner_on_the_cpu(tmp_path):
    """--device cpu (the default, said explicitly) trains and keeps a policy whose tensors are on the CPU."""
    r = _train("--device", "cpu", "--set", "iterations=2", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    policy = torch.load(tmp_path / "runs" / "smoke" / "Pointing-All-v0" / "policy.pt", weights_only=False)
    assert all(v.device.type == "cpu" for v in policy["actor_state_dict"].values())


def test_main_pools_every_experiments_jobs_longest_first(tmp_path, monkeypatch):
    """``pointing main --train --workers W`` gives all AMP experiments' jobs to one pool, the ones with
    most iterations first (a one-policy variant must not leave the other workers idle); MoGlow is not
    pooled, and with nothing trained yet no job resumes."""
    import experiments.fanout as fanout
    from experiments.kinds import train_pooled

    seen = {}

    def fake_pool(work, workers, device="cpu"):
        seen["work"], seen["workers"] = work, workers
        return {}, {}

    monkeypatch.setattr(fanout, "run_pooled", fake_pool)
    smoke = load_experiment(SMOKE)
    pfnn3 = load_experiment(ROOT / "experiments" / "amp_pfnn_3.yaml")
    base = load_experiment(ROOT / "experiments" / "amp_base.yaml")
    moglow = load_experiment(ROOT / "experiments" / "moglow.yaml")
    names = train_pooled([smoke, pfnn3, moglow, base], tmp_path, workers=2)
    assert names == ["smoke", "amp_pfnn_3", "amp_base"] and seen["workers"] == 2
    order = [(e["name"], j.task) for e, j, _ in seen["work"]]
    assert pfnn3["iterations"] > base["iterations"] > smoke["iterations"]  # 2000 per cluster, 1400, 3
    assert order == [("amp_pfnn_3", j.task) for j in plan_jobs(pfnn3, tmp_path, 1)] + \
        [("amp_base", j.task) for j in plan_jobs(base, tmp_path, 1)] + [("smoke", "Pointing-All-v0")]
    assert not any(resume for _, _, resume in seen["work"])
    assert seen["work"][1][1].run == tmp_path / "amp_pfnn_3" / "Pointing-K3-Cluster1-v0"


def test_main_train_two_experiments_on_two_workers(tmp_path):
    """The pooled path end to end: two tiny experiments, one job each, side by side, both evaluated."""
    for name in ("tiny_a", "tiny_b"):
        raw = yaml.safe_load(SMOKE.read_text())
        raw["name"] = name
        (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(raw))
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "main", "--train", "--workers", "2", "--experiments",
                        "tiny_a.yaml", "tiny_b.yaml", "--out", "runs", "--grid-per-axis", "3",
                        "--referential-targets", "4", "--observers", "2"],
                       capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "2 AMP job(s) of 2 experiment(s) on 2 local worker(s)" in r.stderr and "jobs 2/2 done" in r.stderr
    assert "tiny_a: trained into runs/tiny_a" in r.stdout and "tiny_b: trained into runs/tiny_b" in r.stdout
    metrics = json.loads((tmp_path / "runs" / "eval" / "metrics.json").read_text())
    assert {"tiny_a", "tiny_b"} <= set(metrics["systems"])


_ORPHAN_PARENT = """
import sys, time
sys.path.insert(0, {root!r})
from experiments.fanout import local_pool
pool = local_pool(1)
pool.submit(time.sleep, 600)
while not pool._processes:  # the worker has started
    time.sleep(0.05)
print(*pool._processes, flush=True)
time.sleep(600)
"""


def _alive(pid: int) -> bool:
    """Whether the process runs (a zombie, exited but not yet reaped by whoever adopted it, does not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_a_killed_runs_pool_workers_end_with_it():
    import signal
    import subprocess
    import time

    root = str(Path(__file__).resolve().parents[1])
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN_PARENT.format(root=root)], stdout=subprocess.PIPE,
                              text=True)
    try:
        worker = int(parent.stdout.readline().split()[0])
        time.sleep(1.0)
        assert _alive(worker)  # while its parent is
        parent.send_signal(signal.SIGKILL)  # no clean-up runs
        parent.wait(10)
        for _ in range(100):
            if not _alive(worker):
                break
            time.sleep(0.1)
        else:
            os.kill(worker, signal.SIGKILL)
            pytest.fail("the pool's worker outlived its killed parent by 10 s")
    finally:
        parent.kill()
