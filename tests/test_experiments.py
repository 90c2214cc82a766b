"""Experiment YAMLs and the training CLI (smoke training: a few iterations on a handful of envs)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from experiments.config import ExperimentError, load_experiment, task_ids, train_cfg

EXPERIMENTS = sorted((Path(__file__).parent.parent / "experiments").glob("*.yaml"))


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_every_experiment_loads_and_builds(path):
    from rsl_rl.runners import OnPolicyRunner

    from pointing_task import make_vec_env

    exp = load_experiment(path)
    if exp.get("model") == "moglow":  # the supervised baseline: its model builds from the YAML
        from moglow.model import MoGlow, MoGlowConfig

        model = MoGlow(MoGlowConfig(**exp["moglow"]))
        assert len(model.steps) == exp["moglow"].get("flow_steps", 8) and exp["patience"] >= 0
        return
    tasks = task_ids(exp)
    assert len(tasks) == {"1": 1, "3": 3, "8": 8}.get(str(exp["clusters"]), len(tasks))
    env = make_vec_env(tasks[0], 4, **exp["env"], nthread=1)
    runner = OnPolicyRunner(env, train_cfg(exp), log_dir=None, device="cpu")
    assert runner.alg.amp_cfg.discriminator == exp["algorithm"]["amp_cfg"].get("discriminator", "mlp")
    assert env.cfg.phase_input == exp["env"].get("phase_input", True)


BAD_YAML = [  # (experiment text, what the error must name)
    ("name: x\nnum_env: 4\n", "'num_env'"),
    ("name: x\nalgorithm:\n  learning_rat: 0.1\n", "algorithm.'learning_rat'"),
    ("name: x\nalgorithm:\n  amp_cfg:\n    grad_penalt: 1\n", "grad_penalt"),
    ("name: x\nmodel: moglow\nmoglow:\n  flow_step: 4\n", "moglow.flow_step: unknown key"),
    ("name: x\nmodel: moglow\nstep: 4\n", "'step'"),
    ("name: x\nmodel: moglow\nsteps: 0\n", "steps: input should be greater than 0"),
    ("name: x\nmodel: moglow\nlearning_rate: fast\n", "learning_rate: input should be a valid number"),
    ("name: x\nmodel: moglow\nlearning_rate: 1e-3\n", "write 2.0e-5"),
    ("name: x\nmodel: moglow\nmoglow:\n  hidden: 12.5\n", "moglow.hidden: input should be a valid integer"),
    ("name: x\nmodel: moglow\nwindows:\n  fps: twenty\n", "windows.fps: input should be a valid number"),
    ("name: x\nmodel: moglow\npatience: true\n", "patience: input should be a valid integer"),
    ("name: x\nmodel: moglow\nselect_by: val_nll\n", "unknown key 'select_by'.*every learner"),
    ("name: ../x\nmodel: moglow\n", "name: must be a plain folder name"),
    ("name: x\nmodel: moglw\n", "model must be"),
]


@pytest.mark.parametrize("text,names", BAD_YAML, ids=[n for _, n in BAD_YAML])
def test_a_bad_yaml_key_fails_naming_it(tmp_path, text, names):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ValueError, match=names.replace("(", r"\(")) as e:
        load_experiment(bad)
    assert "\n" not in str(e.value)  # one line


def test_extends_merges_a_base_recipe_key_by_key(tmp_path):
    (tmp_path / "recipes").mkdir()
    (tmp_path / "recipes" / "base.yaml").write_text(
        "iterations: 7\nenv:\n  goal_gate: latch\n  rest_sigma_m: 0.1\nalgorithm:\n  amp_cfg:\n    discriminator: pfnn\n")
    (tmp_path / "child.yaml").write_text("extends: recipes/base.yaml\nname: c\nenv:\n  goal_gate: none\n")
    exp = load_experiment(tmp_path / "child.yaml")
    # the child's env key wins, the base's other env key stays, nested mappings merge
    assert exp["iterations"] == 7 and exp["env"] == {"goal_gate": "none", "rest_sigma_m": 0.1}
    assert exp["algorithm"]["amp_cfg"]["discriminator"] == "pfnn" and exp["algorithm"]["num_learning_epochs"] == 4
    (tmp_path / "a.yaml").write_text("extends: b.yaml\nname: a\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(ExperimentError, match="cycle"):
        load_experiment(tmp_path / "a.yaml")
    (tmp_path / "d.yaml").write_text("extends: nowhere.yaml\nname: d\n")
    with pytest.raises(ExperimentError, match="nowhere.yaml: no such experiment file"):
        load_experiment(tmp_path / "d.yaml")


def test_bad_keys_fail_naming_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nalgorithm:\n  amp_cfg:\n    grad_penalt: 1\n")
    ok = tmp_path / "ok.yaml"
    ok.write_text("name: x\n")
    assert load_experiment(ok, ["iterations=7", "env.goal_gate=hold"])["env"]["goal_gate"] == "hold"
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().startswith("pointing: error:") and "grad_penalt" in r.stderr
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(ok), "--set", "env.embodyment=x"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "embodyment" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def smoke_runs(tmp_path_factory):
    """The smoke experiment trained once (3 iterations, validated at each), a copy of that run, and
    the original resumed to 6: {"root", "first", "resumed", "cmd"} (first: the 3-iteration copy)."""
    import shutil

    root = tmp_path_factory.mktemp("smoke")
    smoke = EXPERIMENTS[[p.stem for p in EXPERIMENTS].index("smoke")]
    cmd = [sys.executable, "-m", "experiments.cli", "train", str(smoke), "--out", str(root)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    # quiet by default: the progress bar and a summary, not rsl-rl's tables or the exporter's log
    assert "Iteration time" not in r.stdout and "torchvision" not in r.stderr and "3 iterations" in r.stdout
    run = root / "smoke" / "Pointing-All-v0"
    first = root / "first" / "smoke"
    shutil.copytree(root / "smoke", first)
    r = subprocess.run(cmd + ["--resume", str(run)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "already trained 3 iterations" in r.stderr  # iterations is the total
    r = subprocess.run(cmd + ["--resume", str(run), "--set", "iterations=6"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return {"root": root, "first": first, "resumed": root / "smoke", "cmd": cmd}


TARGETS = np.array([[2.0, -0.5, 1.4], [1.8, 0.9, 0.8], [2.4, 0.0, 2.2]])


def test_smoke_training_validates_every_iteration_and_keeps_the_best(smoke_runs):
    run = smoke_runs["first"] / "Pointing-All-v0"
    facts = json.loads((run / "train.json").read_text())
    assert facts["iterations"] == 3 and (run / "policy.onnx").is_file() and (run / "config.yaml").is_file()
    # validated at every iteration; the kept one has the best score and records the discriminator's health
    assert [v["iteration"] for v in facts["validations"]] == [0, 1, 2]
    best = max(facts["validations"], key=lambda v: v["score"])
    assert facts["kept_iteration"] == best["iteration"] and facts["kept"] == best
    for key in ("amp_acc_policy", "amp_acc_expert", "amp_logit_policy", "amp_logit_expert", "wrist_accel_rms_mps2"):
        assert key in facts["kept"] and np.isfinite(facts["kept"][key]), key
    assert 0.0 <= facts["kept"]["amp_acc_policy"] <= 1.0
    assert torch.load(run / "policy.pt", weights_only=False)["iter"] == best["iteration"]


def test_smoke_training_writes_full_checkpoints_and_one_events_file(smoke_runs):
    run = smoke_runs["first"] / "Pointing-All-v0"
    assert len(list(run.glob("events.out.tfevents.*"))) == 1  # one learn() call, one events file
    ckpt = torch.load(run / "model_2.pt", weights_only=False)
    assert "discriminator_state_dict" in ckpt and ckpt["iter"] == 2
    # smoke.yaml decays the learning rate linearly to half of 3e-4 by its last iteration
    assert [g["lr"] for g in ckpt["optimizer_state_dict"]["param_groups"]] == [pytest.approx(1.5e-4)]
    for name, value in ckpt["actor_state_dict"].items():
        assert torch.isfinite(value).all(), name
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run))
    events.Reload()
    for tag in ("Loss/amp_disc", "Loss/surrogate", "Loss/value_function", "Loss/amp_style_reward"):
        tag = tag if tag in events.Tags()["scalars"] else tag.replace("value_function", "value")
        values = [e.value for e in events.Scalars(tag)]
        assert values and all(v == v and abs(v) < 1e6 for v in values), tag


def test_smoke_training_resumes_after_the_last_iteration(smoke_runs):
    run = smoke_runs["resumed"] / "Pointing-All-v0"
    facts = json.loads((run / "train.json").read_text())
    assert facts["iterations"] == 6 and (run / "model_5.pt").is_file()  # continued after iteration 2
    ckpt = torch.load(run / "model_5.pt", weights_only=False)  # the decay follows the new total
    assert [g["lr"] for g in ckpt["optimizer_state_dict"]["param_groups"]] == [pytest.approx(1.5e-4)]
    assert [v["iteration"] for v in facts["validations"]] == [0, 1, 2, 3, 4, 5]  # the earlier ones carried over
    assert facts["kept"] == max(facts["validations"], key=lambda v: v["score"])
    assert torch.load(run / "policy.pt", weights_only=False)["iter"] == facts["kept_iteration"]


def test_a_smoke_run_is_an_evaluation_system(smoke_runs, tmp_path):
    from pointing_task.evaluation import load_system

    motions = load_system("amp_base", run=str(smoke_runs["first"])).generate(TARGETS)
    assert len(motions) == 3 and all(m.fps == 30.0 and m.qpos.shape[1] == 37 for m in motions)
    assert all(np.isfinite(m.keypoints).all() and m.keypoints.shape[0] > 60 for m in motions)
    out = tmp_path / "eval"
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "eval", "--systems", "amp_base", "gt_nn",
                        "--policy-run", f"amp_base={smoke_runs['first']}", "--out", str(out), "--grid-per-axis", "3",
                        "--referential-targets", "3", "--observers", "2"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["systems"]["amp_base"]["kind"] == "physics"
    kept = json.loads((smoke_runs["first"] / "Pointing-All-v0" / "train.json").read_text())["kept_iteration"]
    assert metrics["systems"]["amp_base"]["about"]["policies"]["Pointing-All-v0"]["kept_iteration"] == kept


def test_shipping_keeps_what_evaluation_needs_and_the_same_gestures(smoke_runs, tmp_path):
    import pandas as pd

    from pointing_task.evaluation import load_system

    run = smoke_runs["resumed"]
    shipped = tmp_path / "shipped" / "amp_base"
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "ship", str(run), "--out", str(shipped)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    files = sorted(p.name for p in (shipped / "Pointing-All-v0").iterdir())
    assert "curves.csv" in files and not any(f.startswith("events.out") for f in files)  # compact curves
    curves = pd.read_csv(shipped / "Pointing-All-v0" / "curves.csv", index_col="step")
    assert list(curves.index) == list(range(6)) and "Loss/amp_disc" in curves  # a short run: every iteration
    assert {"config.yaml", "train.json", "policy.pt"} <= set(files) and not any(f.startswith("model_") for f in files)
    slim = torch.load(shipped / "Pointing-All-v0" / "policy.pt", weights_only=False)
    kept = json.loads((run / "Pointing-All-v0" / "train.json").read_text())["kept_iteration"]
    assert set(slim) == {"actor_state_dict", "iter", "infos"} and slim["iter"] == kept and 0 <= kept <= 5
    for m, n in zip(load_system("amp_base", run=str(run)).generate(TARGETS),
                    load_system("amp_base", run=str(shipped)).generate(TARGETS)):
        np.testing.assert_allclose(m.keypoints, n.keypoints, atol=1e-6)


def test_point_writes_the_gesture_of_a_trained_run(smoke_runs, tmp_path):
    from pointing_task.evaluation import load_system

    run = smoke_runs["first"]
    motion = load_system("amp_base", run=str(run)).generate(TARGETS[:1])[0]
    gesture = tmp_path / "g.npz"
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "point", "2.0", "-0.5", "1.4", "--system", "amp_base",
                        "--policy-run", str(run), "--out", str(gesture)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    with np.load(gesture) as g:
        np.testing.assert_allclose(g["keypoints"], motion.keypoints, atol=1e-5)
        assert g["qpos"].shape == (len(g["keypoints"]), 37) and str(g["hand"]) == motion.hand
        assert float(g["r_pt"]) == pytest.approx(motion.accuracy(TARGETS[0]).r_pt, abs=1e-6)
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "point", "2.0", "-0.5", "1.4", "--system", "ik",
                        "--out", str(tmp_path / "g.txt")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "must end in .npz" in r.stderr


def test_main_job_loads_the_shipped_policies_and_reports(tmp_path):
    """`pointing main` on the shipped defaults: nothing to train, every system evaluated, a PDF."""
    from pointing_task.evaluation.systems import SHIPPED_POLICIES

    assert {"amp_pfnn_8", "moglow"} <= {p.name for p in SHIPPED_POLICIES.iterdir()}
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "main", "--experiments", "amp_pfnn_8", "moglow",
                        "--out", str(tmp_path), "--grid-per-axis", "3", "--referential-targets", "4",
                        "--observers", "2"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "amp_pfnn_8: loaded" in r.stdout and "moglow: loaded" in r.stdout
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert list(metrics["systems"]) == ["gt_nn", "ik", "amp_pfnn_8", "moglow"]
    about = metrics["systems"]["amp_pfnn_8"]["about"]
    shipped_recipe = load_experiment(Path(__file__).parent.parent / "experiments" / "amp_pfnn_8.yaml")["iterations"]
    assert len(about["policies"]) == 8 and all(f["iterations"] == shipped_recipe for f in about["policies"].values())
    # amp_pfnn_8 ships 3 seeds (session 18): reported as their mean, each seed's run and policies recorded
    assert about["seeds"] == [f"amp_pfnn_8@seed{k}" for k in range(3)] and len(about["seed_policies"]) == 3
    assert len(metrics["seeds"]["amp_pfnn_8"]["measures"]["grid r_pt"]["values"]) == 3
    assert (tmp_path / "report.pdf").stat().st_size > 10_000


def test_learning_rate_decays_linearly_to_its_final_fraction(tmp_path):
    from experiments.amp_config import learning_rate_at

    exp = {"algorithm": {"learning_rate": 1e-4}, "iterations": 1500, "lr_final_fraction": 0.1}
    # 1e-4 · (1 − 0.9 · i / 1499): 1e-4 at the first iteration, 1e-5 at the last, 5.503e-5 at 749
    assert learning_rate_at(exp, 0) == pytest.approx(1e-4)
    assert learning_rate_at(exp, 1499) == pytest.approx(1e-5)
    assert learning_rate_at(exp, 749) == pytest.approx(5.503e-5, rel=1e-3)
    assert learning_rate_at(exp, 5000) == pytest.approx(1e-5)  # past the end: the final rate
    assert learning_rate_at({**exp, "lr_final_fraction": 1.0}, 900) == pytest.approx(1e-4)
    path = tmp_path / "decay.yaml"  # with the adaptive schedule the decay would fight it: refused
    path.write_text("name: decay\nlr_final_fraction: 0.5\n")
    with pytest.raises(ExperimentError, match="schedule: fixed"):
        load_experiment(path)
    path.write_text("name: decay\nlr_final_fraction: 0.0\nalgorithm:\n  schedule: fixed\n")
    with pytest.raises(ExperimentError, match="lr_final_fraction"):
        load_experiment(path)


def test_validation_score_shrinks_a_gesture_faster_than_the_peak_limit():
    from motions.dataset import load_dataset
    from experiments.validation import PEAK_SPEED_LIMIT, gesture_scores
    from pointing_task.evaluation.naturalness import gesture_quality
    from pointing_task.evaluation.systems import Motion

    clip = load_dataset().split("train")[0]
    motion, target = Motion.from_clip(clip), clip.target[None]
    peak = gesture_quality(motion)["peak_wrist_speed_mps"]
    free = gesture_scores([motion], target)
    assert free["score"] == pytest.approx(gesture_scores([motion], target, peak_limit=2 * peak)["score"])
    # by hand: a gesture twice as fast as the limit counts half
    assert gesture_scores([motion], target, peak_limit=peak / 2)["score"] == pytest.approx(free["score"] / 2)
    assert PEAK_SPEED_LIMIT == 1.25


def test_a_new_yaml_is_trained_and_evaluated_by_main_with_no_code_change(tmp_path):
    """Copy amp_base.yaml under another name (sized down); `pointing main` discovers, trains and evaluates it."""
    root = Path(__file__).parent.parent / "experiments"
    text = (root / "amp_base.yaml").read_text()
    text = text.replace("name: amp_base", "name: amp_mine").replace(
        "extends: recipes/amp.yaml", f"extends: {root / 'recipes' / 'amp.yaml'}")
    text += ("num_envs: 8\niterations: 2\nvalidate_every: 1\nvalidation_targets: 4\nupdate_threads: 1\n"
             "runner:\n  num_steps_per_env: 8\nactor:\n  hidden_dims: [32, 32]\ncritic:\n  hidden_dims: [32, 32]\n")
    mine = tmp_path / "amp_mine.yaml"
    mine.write_text(text)
    out = tmp_path / "runs"
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "main", "--train", "--experiments", str(mine),
                        "--out", str(out), "--grid-per-axis", "2", "--referential-targets", "2", "--observers", "2"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    assert f"amp_mine: trained into {out / 'amp_mine'}" in r.stdout
    metrics = json.loads((out / "eval" / "metrics.json").read_text())
    assert list(metrics["systems"]) == ["gt_nn", "ik", "amp_mine"]
    assert metrics["systems"]["amp_mine"]["kind"] == "physics"
    facts = json.loads((out / "amp_mine" / "Pointing-All-v0" / "train.json").read_text())
    about = metrics["systems"]["amp_mine"]["about"]["policies"]["Pointing-All-v0"]
    assert about["kept_iteration"] == facts["kept_iteration"]  # evaluated what was kept
    assert (out / "report.pdf").stat().st_size > 10_000


TYPE_ERRORS = [  # (YAML after `name: x`, the one line must name) — issue 17's list, and what it names
    ("algorithm:\n  learning_rate: fast\n", "algorithm.learning_rate: input should be a valid number, got 'fast'"),
    ("runner:\n  num_steps_per_env: \"8\"\n", "runner.num_steps_per_env: input should be a valid integer, got '8'"),
    ("actor:\n  hidden_dims: 32\n", "actor.hidden_dims: input should be a valid list, got 32"),
    ("env: [1, 2]\n", "env must be a mapping, got [1, 2]"),
    ("runner: 5\n", "runner must be a mapping, got 5"),
    ("seed: zero\n", "seed: input should be a valid integer, got 'zero'"),
    ("update_threads: two\n", "update_threads: input should be a valid integer, got 'two'"),
    ("env:\n  phase_input: maybe\n", "env.phase_input: input should be a valid boolean, got 'maybe'"),
    ("iterations: true\n", "iterations: input should be a valid integer, got True"),
    ("algorithm:\n  amp_cfg:\n    learning_rate: 2e-5\n", "write 2.0e-5"),
]


@pytest.mark.parametrize("text,names", TYPE_ERRORS, ids=[t.split(":")[0] + str(i) for i, (t, _) in enumerate(TYPE_ERRORS)])
def test_a_value_of_the_wrong_type_is_one_line_naming_its_dotted_path(tmp_path, text, names):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n" + text)
    with pytest.raises(ExperimentError) as e:
        load_experiment(bad)
    assert names in str(e.value) and str(e.value).startswith(str(bad)) and "\n" not in str(e.value)


def test_a_run_name_that_is_a_path_is_refused_before_anything_is_written(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: ../../escape\n")
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "train", str(bad), "--out", str(tmp_path / "runs")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "name: must be a plain folder name" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists() and not (tmp_path.parent / "escape").exists()


def test_validation_score_shrinks_a_gesture_that_waves_the_free_arm():
    import dataclasses

    from motions.dataset import load_dataset
    from experiments.validation import FREE_ARM_LIMIT_M, gesture_scores
    from pointing_task.evaluation.naturalness import gesture_quality
    from pointing_task.evaluation.systems import Motion

    clip = load_dataset().split("train")[0]
    motion, target = Motion.from_clip(clip), clip.target[None]
    free = "left" if motion.hand == "right" else "right"
    kp = motion.keypoints.copy()
    j = motion.keypoint_names.index(f"{free}_wrist")
    kp[:, j, 2] += np.linspace(0.0, 2 * FREE_ARM_LIMIT_M, len(kp))  # the free wrist rises 0.30 m
    waving = dataclasses.replace(motion, keypoints=kp)
    assert gesture_quality(waving)["free_arm_excursion_m"] == pytest.approx(2 * FREE_ARM_LIMIT_M, abs=0.02)
    still = gesture_scores([motion], target, peak_limit=100.0)["score"]
    # by hand: twice the limit counts half (the pointing arm is the same)
    assert gesture_quality(motion)["free_arm_excursion_m"] < FREE_ARM_LIMIT_M  # the clip's own free arm is still
    assert gesture_scores([waving], target, peak_limit=100.0)["score"] == pytest.approx(still / 2, rel=0.05)


def _cluster3_runner(exp: dict):
    """K8 cluster 3's env (64 envs) and an rsl-rl runner of ``exp`` on it."""
    import copy

    from rsl_rl.runners import OnPolicyRunner

    from experiments.config import train_cfg
    from pointing_task import make_vec_env

    env = make_vec_env("Pointing-K8-Cluster3-v0", 64, seed=0, nthread=1, **exp["env"])
    return env, OnPolicyRunner(env, copy.deepcopy(train_cfg(exp)), log_dir=None, device="cpu")


def test_instance_noise_decays_linearly_with_the_action_noise():
    from experiments.amp_config import apply_noise_schedules, input_noise_at

    exp = load_experiment(Path("experiments/amp_pfnn_8.yaml"),
                          ["input_noise_final=0.2", "action_std_final=0.02", "num_envs=64"])
    # the recipe's 1.0 + (0.2 − 1.0) · i / 1999: 1.0 first, 0.6 halfway, 0.2 at the last iteration and after
    assert input_noise_at(exp, 0) == pytest.approx(1.0)
    assert input_noise_at(exp, 999.5) == pytest.approx(0.6)
    assert input_noise_at(exp, 1999) == pytest.approx(0.2)
    assert input_noise_at(exp, 5000) == pytest.approx(0.2)
    assert input_noise_at({**exp, "input_noise_final": None}, 1999) == pytest.approx(1.0)
    _, runner = _cluster3_runner(exp)
    assert runner.alg.amp_cfg.input_noise == pytest.approx(1.0)
    apply_noise_schedules(runner, exp, 999.5)  # both schedules, halfway
    assert runner.alg.amp_cfg.input_noise == pytest.approx(0.6)
    assert float(runner.alg.actor.distribution.std_param.mean()) == pytest.approx(0.06)
    fixed = load_experiment(Path("experiments/amp_pfnn_8.yaml"), ["num_envs=64"])
    apply_noise_schedules(runner, fixed, 1999)  # neither schedule: left as they are
    assert runner.alg.amp_cfg.input_noise == pytest.approx(0.6)
    with pytest.raises(ExperimentError, match="input_noise_final"):
        load_experiment(Path("experiments/amp_pfnn_8.yaml"), ["input_noise_final=-1"])


def test_action_noise_decays_linearly_to_its_final_sigma(tmp_path):
    from experiments.amp_config import action_std_at, set_action_std

    exp = load_experiment(Path("experiments/amp_pfnn_8.yaml"), ["action_std_final=0.03", "num_envs=64"])
    # 0.1 + (0.03 − 0.1) · i / 1999: 0.1 first, 0.03 at the last iteration and after, 0.065 halfway
    assert action_std_at(exp, 0) == pytest.approx(0.1)
    assert action_std_at(exp, 1999) == pytest.approx(0.03)
    assert action_std_at(exp, 999.5) == pytest.approx(0.065)
    assert action_std_at(exp, 9000) == pytest.approx(0.03)
    assert action_std_at({**exp, "action_std_final": None}, 1999) == pytest.approx(0.1)
    env, runner = _cluster3_runner(exp)
    set_action_std(runner, 0.03)
    obs = env.get_observations()
    torch.manual_seed(0)
    with torch.no_grad():
        noisy = runner.alg.actor(obs, stochastic_output=True)
        mean = runner.alg.actor(obs)
    assert float((noisy - mean).std()) == pytest.approx(0.03, rel=0.05)  # the rollouts' noise is the new σ
    path = tmp_path / "noise.yaml"  # a learned σ is PPO's: refused
    path.write_text("name: noise\naction_std_final: 0.05\n")
    with pytest.raises(ExperimentError, match="learn_std: false"):
        load_experiment(path)


def test_a_warm_start_begins_from_the_source_policy(smoke_runs, tmp_path):
    """``init_from`` a run folder: the new policy starts from its kept actor, the critic and the
    discriminator of the checkpoint at (or after) the kept iteration; train.json names that checkpoint."""
    source = smoke_runs["first"] / "Pointing-All-v0"
    kept = json.loads((source / "train.json").read_text())["kept_iteration"]
    expected = min((p for p in source.glob("model_*.pt") if int(p.stem.split("_")[1]) >= kept),
                   key=lambda p: int(p.stem.split("_")[1]))
    frozen = ["--set", "algorithm.learning_rate=1.0e-30", "--set", "algorithm.amp_cfg.learning_rate=1.0e-30"]
    frozen += ["--set", "seed=5", "--set", "iterations=1", "--set", "validate_every=0"]  # not the source's seed
    for out, init in ((tmp_path, ["--set", f"init_from={source}"]), (tmp_path / "fresh", [])):
        r = subprocess.run(smoke_runs["cmd"][:-1] + [str(out), *init, *frozen], capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
    run = tmp_path / "smoke" / "Pointing-All-v0"
    assert json.loads((run / "train.json").read_text())["init_checkpoint"] == str(expected)
    start, ckpt = torch.load(run / "model_0.pt", weights_only=False), torch.load(expected, weights_only=False)
    actor = torch.load(source / "policy.pt", weights_only=False)["actor_state_dict"]

    def same(a: dict, b: dict) -> bool:  # the networks' weights (the normalisers go on learning)
        keys = [k for k in a if "normalizer" not in k]
        return bool(keys) and all(torch.allclose(a[k], b[k], atol=1e-6) for k in keys)

    assert same(start["actor_state_dict"], actor) and same(start["critic_state_dict"], ckpt["critic_state_dict"])
    assert same(start["discriminator_state_dict"], ckpt["discriminator_state_dict"])
    fresh = torch.load(tmp_path / "fresh" / "smoke" / "Pointing-All-v0" / "model_0.pt", weights_only=False)
    assert not same(start["actor_state_dict"], fresh["actor_state_dict"])  # without init_from: its own start
    # a network that does not fit is one clear error
    r = subprocess.run(smoke_runs["cmd"][:-1] + [str(tmp_path / "bad"), "--set", f"init_from={source}",
                       "--set", "actor.hidden_dims=[16]"], capture_output=True, text=True, timeout=600)
    assert r.returncode != 0 and "does not fit" in r.stderr, r.stderr[-2000:]


def test_init_from_an_experiment_name_is_its_policy_of_the_same_seed(tmp_path):
    from experiments.train import init_source

    for layout in ("", "seed1/"):
        src = tmp_path / "amp_pfnn_1" / layout / "Pointing-All-v0"
        src.mkdir(parents=True)
        (src / "train.json").write_text("{}")
        run = tmp_path / "amp_pfnn_8" / layout / "Pointing-K8-Cluster1-v0"
        assert init_source("amp_pfnn_1", run) == src
    with pytest.raises(ExperimentError, match="train it first"):
        init_source("amp_pfnn_1", tmp_path / "amp_pfnn_8" / "seed2" / "Pointing-K8-Cluster1-v0")
    with pytest.raises(ExperimentError, match="no such checkpoint"):
        init_source(str(tmp_path / "nowhere" / "model_5.pt"), tmp_path / "x" / "T")


def test_main_trains_an_experiment_after_the_one_it_starts_from(monkeypatch, tmp_path):
    import experiments.kinds as kinds

    waves = []
    monkeypatch.setattr(kinds, "_train_wave", lambda exps, *a: waves.append(sorted(e["name"] for e in exps)))
    exps = [{"name": "k8", "init_from": "p1", "model": "amp"}, {"name": "p1", "init_from": None, "model": "amp"},
            {"name": "base", "init_from": "/some/run", "model": "amp"}]
    assert kinds.train_pooled(exps, tmp_path, workers=2) == ["k8", "p1", "base"]
    assert waves == [["base", "p1"], ["k8"]]
    exps[1]["init_from"] = "k8"
    with pytest.raises(ExperimentError, match="cycle"):
        kinds.train_pooled(exps, tmp_path, workers=2)


def test_main_train_adds_what_a_variant_starts_from_before_it():
    from experiments.kinds import with_init_sources

    k8 = load_experiment(Path(__file__).parent.parent / "experiments" / "amp_pfnn_8.yaml")
    base = load_experiment(Path(__file__).parent.parent / "experiments" / "amp_base.yaml")
    k8["init_from"] = "amp_pfnn_init"
    exps, added = with_init_sources([base, k8], load_experiment)
    assert added == ["amp_pfnn_init"] and [e["name"] for e in exps] == ["amp_pfnn_init", "amp_base", "amp_pfnn_8"]
    assert exps[0]["env"]["overspeed_weight"] == 0.0 and exps[0]["clusters"] == 1
    assert with_init_sources([base], load_experiment) == ([base], [])  # nothing to add; a path is not an experiment name
    k8["init_from"] = "/runs/x/Pointing-All-v0"
    assert with_init_sources([k8], load_experiment) == ([k8], [])


def test_region_validation_targets_lie_where_evaluation_sends_the_policy():
    """validation_region_fraction's targets: seeded, inside the half-cylinder of the training targets,
    and for a cluster task only where the nearest training target is in its cluster."""
    from experiments.validation import region_validation_targets
    from motions.dataset import load_dataset
    from pointing_task.clusters import load_clusters
    from pointing_task.evaluation.accuracy import cylinder_ranges
    from pointing_task.registry import make_env_cfg

    train = load_dataset().split("train")
    cfg = make_env_cfg("Pointing-K8-Cluster1-v0")
    t = region_validation_targets(cfg, train, 50, seed=3)
    assert t.shape == (50, 3) and len(np.unique(t, axis=0)) == 50
    np.testing.assert_array_equal(t, region_validation_targets(cfg, train, 50, seed=3))
    assert not np.allclose(t, region_validation_targets(cfg, train, 50, seed=4))
    assert (load_clusters(cfg.dataset).nearest_cluster(t, 8) == 1).all()
    r = cylinder_ranges(np.array([c.target for c in train]))
    az, rad = np.degrees(np.arctan2(t[:, 1], t[:, 0])), np.hypot(t[:, 0], t[:, 1])
    assert (r["azimuth_deg"][0] <= az).all() and (az <= r["azimuth_deg"][1]).all()
    assert (r["radius_m"][0] <= rad).all() and (rad <= r["radius_m"][1]).all()
    assert (r["height_m"][0] <= t[:, 2]).all() and (t[:, 2] <= r["height_m"][1]).all()


def test_policy_validator_draws_its_region_share_and_keeps_the_rest_in_the_box(smoke_runs):
    import yaml

    from experiments.validation import PolicyValidator

    exp = yaml.safe_load((smoke_runs["first"] / "Pointing-All-v0" / "config.yaml").read_text())["experiment"]
    box = PolicyValidator("Pointing-All-v0", exp, 8).targets
    half = PolicyValidator("Pointing-All-v0", {**exp, "validation_region_fraction": 0.5}, 8).targets
    np.testing.assert_array_equal(half[4:], box[4:])  # the box targets stay; the first half is the region's
    clip = PolicyValidator("Pointing-All-v0", exp, 8).env.library.targets
    near = np.linalg.norm(half[:4, None] - clip[None], axis=-1).min(axis=1)
    assert (np.linalg.norm(box[:, None] - clip[None], axis=-1).min(axis=1) <= 0.1 * np.sqrt(3) + 1e-9).all()
    assert near.max() > 0.1 * np.sqrt(3)  # some region target lies outside every clip's box


def test_revalidate_keeps_the_best_checkpoint_under_the_new_validation(smoke_runs, tmp_path):
    """`pointing revalidate RUN --set validation_region_fraction=1`: every checkpoint and the old
    policy.pt scored on region targets, the best becomes policy.pt, and train.json and config.yaml say so."""
    import shutil

    import yaml

    run = tmp_path / "smoke"
    shutil.copytree(smoke_runs["first"], run)
    task = run / "Pointing-All-v0"
    before = json.loads((task / "train.json").read_text())
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "revalidate", str(run), "--set",
                        "validation_region_fraction=1", "--set", "validation_targets=6"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    facts = json.loads((task / "train.json").read_text())
    record = facts["revalidation"]
    rows = record["candidates"]
    assert [c["file"] for c in rows] == ["policy.pt"] + [p.name for p in sorted(task.glob("model_*.pt"))]
    assert rows[0]["iteration"] == before["kept_iteration"] == record["previous_kept_iteration"]
    best = max(rows, key=lambda c: c["score"])
    assert facts["kept_iteration"] == record["kept_iteration"] == best["iteration"]
    assert facts["kept"]["score"] == best["score"] and "amp_acc_policy" in facts["kept"]
    assert facts["validations"] == before["validations"]  # the training's own history stays
    assert record["validation_region_fraction"] == 1 and record["validation_targets"] == 6
    exp = yaml.safe_load((task / "config.yaml").read_text())["experiment"]
    assert exp["validation_region_fraction"] == 1 and exp["validation_targets"] == 6
    kept = torch.load(task / "policy.pt", weights_only=False)
    source = torch.load(task / best["file"], weights_only=False)["actor_state_dict"]
    assert kept["iter"] == best["iteration"]
    for name, value in source.items():
        assert torch.equal(kept["actor_state_dict"][name], value), name
    assert f"kept iteration {before['kept_iteration']} → {best['iteration']}" in r.stdout
    # only validation keys change; a shipped folder (no checkpoints) is refused, one line each
    for args in (["--set", "seed=3"], ["--set", "validation_region_fraction=1.5"]):
        r = subprocess.run([sys.executable, "-m", "experiments.cli", "revalidate", str(run), *args],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 2 and r.stderr.startswith("pointing: error:") and len(r.stderr.splitlines()) == 1
    for p in task.glob("model_*.pt"):
        p.unlink()
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "revalidate", str(run), "--set",
                        "validation_region_fraction=1"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "no model_<it>.pt checkpoints" in r.stderr
