"""Evaluation instruments: the accuracy metric by hand, grid, KDE, referential game, naturalness,
report and render."""

import json
import math
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.stats import gaussian_kde

from pointing_task.evaluation import Motion, load_system, pointing_accuracy, spherical_grid
from pointing_task.evaluation.accuracy import retracted, still_frames, wrist_speed
from pointing_task.evaluation.density import kde_density
from pointing_task.evaluation.naturalness import QUALITY_MEASURES, gesture_quality, motion_quality, naturalness
from pointing_task.evaluation.referential import play, sample_trials
from pointing_task.rewards import pointing_reward

FPS = 60.0


def _arc(phi_deg):
    """Elbow at the origin, wrist on the unit circle at angles phi; target far along +x."""
    phi = np.radians(np.asarray(phi_deg, dtype=float))
    wrist = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
    return np.zeros_like(wrist), wrist, np.array([100.0, 0.0, 0.0])


def test_a_hold_beats_passing_through():
    # sweep −60° → +60° in 1 s (wrist 2.1 m/s, through perfect alignment), then hold at 30° for 1 s
    phi = np.r_[np.linspace(-60, 60, 60), np.linspace(60, 30, 15), np.full(60, 30.0)]
    elbow, wrist, target = _arc(phi)
    acc = pointing_accuracy(elbow, wrist, target, FPS)
    held = pointing_reward(elbow[-1], wrist[-1], target)
    assert acc.held and acc.frame >= 75 and acc.r_pt == pytest.approx(float(held), abs=1e-9)
    # 30° (and the 1 m wrist → 100 m target parallax of ~0.25°): r_pt = (e^(1 − 30/180) − 1)/e ≈ 0.4648
    assert acc.r_pt == pytest.approx((math.exp(1 - 30 / 180) - 1) / math.e, abs=2e-3)
    assert acc.angle_deg == pytest.approx(30.0, abs=0.3)


def test_no_hold_is_a_failure_not_skipped():
    elbow, wrist, target = _arc(np.linspace(-90, 90, 120))  # 1.57 rad/s · 1 m: never below 0.5 m/s
    acc = pointing_accuracy(elbow, wrist, target, FPS)
    assert acc == (0.0, 180.0, -1, False)


def test_the_stillness_window_is_0_15_s_around_the_frame():
    wrist = np.zeros((60, 3))
    wrist[:, 0] = np.cumsum(np.where(np.arange(60) % 20 == 0, 0.05, 0.0))  # a jump every 20 frames (3 m/s)
    still = still_frames(wrist, FPS)
    # half window = round(0.15·60/2) = 4 (4.5 rounds to even); the jump between frames 19 and 20 makes
    # frame 19 fast (forward differences), so frames 15 … 23 are not still, 10 … 14 and 24 are
    assert not still[15:24].any() and still[10:15].all() and still[24]


def test_a_zig_zag_hold_is_not_still_and_a_smooth_hold_is():
    # a hold at 30 fps whose wrist alternates ±0.01 m along x every frame (chatter at the control rate):
    # forward differences read 0.02 m · 30 = 0.6 m/s > 0.5 at every frame; central differences read 0
    fps = 30.0
    t = np.arange(60)
    zig = np.zeros((60, 3))
    zig[:, 0] = 0.01 * (-1.0) ** t
    assert np.allclose(np.linalg.norm(np.gradient(zig, 1 / fps, axis=0), axis=1)[1:-1], 0.0)  # what fooled us
    np.testing.assert_allclose(wrist_speed(zig, fps), 0.6)
    assert not still_frames(zig, fps).any()
    # the same wrist drifting smoothly by 1 cm over the 2 s: 0.005 m/s, still everywhere
    smooth = np.zeros((60, 3))
    smooth[:, 0] = np.linspace(0.0, 0.01 * 59 / 60, 60)
    np.testing.assert_allclose(wrist_speed(smooth, fps), 0.005, atol=1e-12)
    assert still_frames(smooth, fps).all()
    # and a zig-zag hold pointing straight at the target is a failure, the smooth one a perfect point
    elbow = np.zeros((60, 3)) - np.array([0.3, 0.0, 0.0])
    target = np.array([100.0, 0.0, 0.0])
    assert not pointing_accuracy(elbow, zig, target, fps).held
    assert pointing_accuracy(elbow, smooth, target, fps).r_pt == pytest.approx((math.e - 1) / math.e, abs=1e-6)


def _two_wrist_motion(right: np.ndarray, left: np.ndarray, fps: float, hand: str = "right") -> Motion:
    names = ("right_wrist", "left_wrist")
    return Motion(np.stack([right, left], axis=1), names, fps, hand)


def test_gesture_quality_by_hand():
    fps = 30.0
    t = np.arange(31) / fps
    # pointing wrist at a constant 1 m/s along x for 1 s; free wrist moving 0.3 m up and back down
    right = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    left = np.zeros((31, 3))
    left[:, 2] = 0.3 * np.sin(np.pi * t)
    q = gesture_quality(_two_wrist_motion(right, left, fps))
    # no acceleration, peak speed 1 m/s, excursion max 0.3·sin(π·t) over t = k/30 → 0.3 at t = 0.5
    assert q["wrist_accel_rms_mps2"] == pytest.approx(0.0, abs=1e-9)
    assert q["peak_wrist_accel_mps2"] == pytest.approx(0.0, abs=1e-9)
    assert q["peak_wrist_speed_mps"] == pytest.approx(1.0)
    assert q["free_arm_excursion_m"] == pytest.approx(0.3)
    assert q["high_frequency_power"] == 0.0  # constant velocity: no power once the mean is removed
    # chatter: x = 0.01·(−1)^k → velocity ±0.6 m/s, second difference ±0.04 m · 30² = 36 m/s² at every
    # frame (RMS 36), all velocity power at 15 Hz (above 5 Hz: a share of 1 but for the window's leakage)
    zig = np.zeros((31, 3))
    zig[:, 0] = 0.01 * (-1.0) ** np.arange(31)
    q = gesture_quality(_two_wrist_motion(zig, left, fps))
    assert q["wrist_accel_rms_mps2"] == pytest.approx(36.0)
    assert q["peak_wrist_accel_mps2"] == pytest.approx(36.0)
    assert q["peak_wrist_speed_mps"] == pytest.approx(0.6)
    assert q["high_frequency_power"] > 0.99
    # a 60 fps motion is measured at 30 fps: the same straight line gives the same numbers
    t60 = np.arange(61) / 60.0
    line60 = np.stack([t60, np.zeros_like(t60), np.zeros_like(t60)], axis=1)
    q60 = gesture_quality(_two_wrist_motion(line60, np.zeros((61, 3)), 60.0))
    assert q60["peak_wrist_speed_mps"] == pytest.approx(1.0) and q60["wrist_accel_rms_mps2"] == pytest.approx(0.0, abs=1e-9)
    # the left hand pointing (the straight line), the right one free (the 0.3 m raise): the roles swap
    q = gesture_quality(_two_wrist_motion(left, right, fps, hand="left"))
    assert q["free_arm_excursion_m"] == pytest.approx(0.3) and q["peak_wrist_speed_mps"] == pytest.approx(1.0)
    q = gesture_quality(_two_wrist_motion(left, right, fps, hand="right"))
    assert q["free_arm_excursion_m"] == pytest.approx(1.0)


def test_a_kick_from_rest_is_a_peak_acceleration_that_a_smooth_raise_lacks():
    fps = 30.0
    t = np.arange(61) / fps
    still = np.zeros((61, 3))
    # still for 0.5 s (frames 0-15), then at once 1.2 m/s upward: the velocity steps 0 → 1.2 m/s
    # between the forward differences of frames 14 and 15, a second difference of 1.2 · 30 = 36 m/s²
    # in that one frame; RMS over the 59 second differences: 36 / √59 = 4.69 m/s²
    kick = np.zeros((61, 3))
    kick[:, 2] = 1.2 * np.maximum(t - 0.5, 0.0)
    q = gesture_quality(_two_wrist_motion(kick, still, fps))
    assert q["peak_wrist_accel_mps2"] == pytest.approx(36.0)
    assert q["wrist_accel_rms_mps2"] == pytest.approx(36.0 / math.sqrt(59))
    assert q["peak_wrist_speed_mps"] == pytest.approx(1.2)
    # the same 0.6 m in the same second as a minimum-jerk raise (10τ³ − 15τ⁴ + 6τ⁵): its largest
    # acceleration is 0.6 · 10/√3 ≈ 3.46 m/s² (at τ = 0.5 ∓ √3/6), sampled at 30 fps a little under
    smooth = np.zeros((61, 3))
    tau = np.clip(t - 0.5, 0.0, 1.0)
    smooth[:, 2] = 0.6 * (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5)
    q = gesture_quality(_two_wrist_motion(smooth, still, fps))
    assert 3.2 < q["peak_wrist_accel_mps2"] <= 0.6 * 10 / math.sqrt(3) + 1e-9


def _vertical(frames: int, fps: float, times: list[float], heights: list[float]) -> np.ndarray:
    """(frames, 3) a wrist moving straight up and down through (time, height) knots, linearly."""
    x = np.zeros((frames, 3))
    x[:, 2] = np.interp(np.arange(frames) / fps, times, heights)
    return x


def test_rest_gap_is_where_the_pointing_wrist_ends():
    fps = 30.0
    still = np.zeros((61, 3))
    # up 0.6 m and back down to 8 cm above the start: a gap of 0.08 m (retracted by the 10 cm rule)
    short = _vertical(61, fps, [0.0, 0.5, 1.5, 2.0], [0.0, 0.6, 0.6, 0.08])
    q = gesture_quality(_two_wrist_motion(short, still, fps))
    assert q["rest_gap_m"] == pytest.approx(0.08)
    assert retracted(short)
    # all the way back: none; the free arm's end does not count
    home = short.copy()
    home[-1] = 0.0
    assert gesture_quality(_two_wrist_motion(home, short, fps))["rest_gap_m"] == 0.0


def test_raise_onset_is_when_the_wrist_leaves_its_start():
    fps = 30.0
    t = np.arange(61) / fps
    still = np.zeros((61, 3))
    # at 1 m/s from the first frame: 5 cm away at t = 0.05 s (between frames 1 and 2)
    line = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    assert gesture_quality(_two_wrist_motion(line, still, fps))["raise_onset_s"] == pytest.approx(0.05)
    # still for 0.5 s, then 1 m/s upward: 0.55 s
    late = np.zeros((61, 3))
    late[:, 2] = np.maximum(t - 0.5, 0.0)
    assert gesture_quality(_two_wrist_motion(late, still, fps))["raise_onset_s"] == pytest.approx(0.55)
    # a 1 cm idle sway is no onset; an arm that never leaves counts the whole motion (2 s)
    sway = np.zeros((61, 3))
    sway[:, 1] = 0.01 * np.sin(2 * np.pi * t)
    assert gesture_quality(_two_wrist_motion(sway, still, fps))["raise_onset_s"] == pytest.approx(2.0)
    # the free arm's movement is not the pointing arm's onset
    assert gesture_quality(_two_wrist_motion(still, line, fps))["raise_onset_s"] == pytest.approx(2.0)


def test_motion_quality_summaries():
    rows = [dict(zip(QUALITY_MEASURES, (float(v), 2.0 * v, 0.1, 0.0, 0.9, 0.01, 3.0 * v, 0.001 * v))) for v in range(1, 21)]
    assert all(len(r) == len(QUALITY_MEASURES) for r in rows)
    s = motion_quality(rows)
    # 1 … 20: mean 10.5, median 10.5, p95 by linear interpolation 1 + 0.95·19 = 19.05, max 20
    assert s["wrist_accel_rms_mps2"] == pytest.approx({"mean": 10.5, "median": 10.5, "p95": 19.05, "max": 20.0})
    assert s["peak_wrist_speed_mps"]["p95"] == pytest.approx(38.1)
    assert s["free_arm_excursion_m"]["max"] == pytest.approx(0.1)
    assert s["peak_wrist_accel_mps2"]["p95"] == pytest.approx(57.15)
    assert s["hold_speed_mps"]["median"] == pytest.approx(0.0105)


def test_grid_size_and_limits(shipped):
    train = shipped.targets("train")
    grid = spherical_grid(train)
    assert grid.shape == (1000, 3)
    lo, hi = train.min(0), train.max(0)
    assert np.all(grid >= lo - 1e-9) and np.all(grid <= hi + 1e-9)
    assert np.all(grid.max(0) - grid.min(0) >= 0.95 * (hi - lo))  # it spans the training extent


def test_kde_bandwidth_is_scipys(shipped):
    train = shipped.targets("train")
    density, bw = kde_density(train, train[:5])
    kde = gaussian_kde(train.T)
    np.testing.assert_allclose([bw["x"], bw["y"], bw["z"]], np.sqrt(np.diag(kde.covariance)), rtol=1e-12)
    np.testing.assert_allclose(density, kde(train[:5].T))
    from pointing_task.clusters import load_clusters
    assert bw["y"] == pytest.approx(load_clusters(shipped.root).scott_bandwidth_m["lateral"], abs=1e-6)


def _static_pointer(origin, direction, hand="right"):
    """A motion that holds an arm (and the eye–fingertip line) exactly along a ray."""
    d = direction / np.linalg.norm(direction)
    names = ("right_elbow", "right_wrist", "eyes", "right_index_tip", "left_elbow", "left_wrist")
    pts = np.stack([origin - 0.25 * d, origin, origin - 0.5 * d, origin + 0.15 * d, origin, origin])
    return Motion(np.repeat(pts[None], 30, axis=0), names, FPS, hand)


def test_referential_game_oracle_and_random_pointers():
    ranges = {"height_m": (0.3, 2.6), "azimuth_deg": (-80, 80), "radius_m": (1.6, 2.8)}
    rng = np.random.default_rng(0)
    targets, distractors = sample_trials(60, ranges, rng)
    gap = np.linalg.norm(distractors - targets[:, None], axis=-1)
    assert np.all((gap >= 0.2) & (gap <= 0.4))
    hand = np.array([0.25, -0.3, 1.35])
    oracle = [_static_pointer(hand, t - hand) for t in targets]
    exact = play(oracle, targets, distractors, rng, num_observers=3, sigma_image=0.0, sigma_depth=0.0)
    assert all(v["mean"] == 1.0 for v in exact.values())
    noisy = play(oracle, targets, distractors, rng, num_observers=10)
    assert all(v["mean"] >= 0.9 for v in noisy.values())  # the default observer reads exact pointing
    random = [_static_pointer(hand, rng.normal(size=3)) for _ in targets]
    chance = play(random, targets, distractors, rng, num_observers=10)
    assert all(0.2 <= v["mean"] <= 0.47 for v in chance.values())  # 1/3 expected


def test_naturalness_of_ground_truth_against_itself(shipped):
    gt = [Motion.from_clip(c) for c in shipped.split("test")]
    same = naturalness(gt, gt)
    assert same["frechet_distance"] == pytest.approx(0.0, abs=1e-5) and same["speed_profile_r"] == pytest.approx(1.0)
    ik = load_system("ik").generate(np.array([c.target for c in shipped.split("test")[:6]]))
    other = naturalness(ik, gt)
    assert other["frechet_distance"] > 0.05 and 0.5 < other["speed_profile_r"] <= 1.0


def test_jackknife_interval_of_a_mean_is_the_t_interval():
    from pointing_task.evaluation.statistics import jackknife_interval, seed_interval

    x = np.array([1.0, 2.0, 3.0])  # leave-one-out means 2.5, 2.0, 1.5: SE² = 2/3 · 0.5 = 1/3 = s²/n
    lo, hi = jackknife_interval(2.0, [2.5, 2.0, 1.5])
    assert hi == pytest.approx(2.0 + 4.302653 / math.sqrt(3)) and lo == pytest.approx(2.0 - 4.302653 / math.sqrt(3))
    assert [lo, hi] == pytest.approx(seed_interval(x))
    assert jackknife_interval(2.0, [2.5, 2.0, 1.5], low=0.0)[0] == 0.0
    assert jackknife_interval(0.7, [0.4]) == [0.7, 0.7]


def test_frechet_interval_holds_its_distance(shipped):
    """GT-NN's Fréchet distance on the test targets lies in its interval (the percentile bootstrap's,
    biased upward by its duplicated gestures, was [0.040, 0.286] around 0.030)."""
    from pointing_task.evaluation.naturalness import frechet_ci95

    test = shipped.split("test")
    gt = [Motion.from_clip(c) for c in test]
    nn = load_system("gt_nn").generate(np.array([c.target for c in test]))
    fd = naturalness(nn, gt)["frechet_distance"]
    lo, hi = frechet_ci95(nn, gt)
    assert 0.0 <= lo < fd < hi < 0.2


def test_systems_generate_motions():
    targets = np.array([[2.0, -0.6, 1.5], [1.8, 1.0, 0.6]])
    for name in ("gt_nn", "ik"):
        motions = load_system(name).generate(targets)
        assert len(motions) == 2 and all(m.keypoints.shape[1:] == (22, 3) and m.fps > 0 for m in motions)
    ik = load_system("ik").generate(targets)
    assert [m.hand for m in ik] == ["right", "left"]
    for m, t in zip(ik, targets):  # the rule-based pointer aims the forearm at the target
        acc = m.accuracy(t)
        assert acc.held and acc.angle_deg < 1.0
    with pytest.raises(ValueError, match="unknown system"):
        load_system("nope")


def _pointing(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "experiments.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=600, cwd=cwd)


def test_eval_report_and_render_end_to_end(tmp_path):
    out = tmp_path / "eval"
    r = _pointing("eval", "--systems", "gt_nn", "ik", "--out", out, "--grid-per-axis", 3,
                  "--referential-targets", 6, "--observers", 3)
    assert r.returncode == 0, r.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["grid"]["points"] == 27 and set(metrics["systems"]) == {"gt_nn", "ik"}
    assert metrics["dataset"]["source"] == "synthetic"
    assert metrics["systems"]["gt_nn"]["grid"]["retracted_fraction"] == 1.0  # every clip ends back at rest
    assert pd.read_csv(out / "grid_gt_nn.csv")["retracted"].all()
    quality = metrics["systems"]["gt_nn"]["motion_quality"]  # GT-NN replays clips: within the clips' ranges
    clips = metrics["clips_motion_quality"]
    assert quality["peak_wrist_speed_mps"]["max"] <= clips["peak_wrist_speed_mps"]["max"] + 1e-9
    assert set(QUALITY_MEASURES) <= set(pd.read_csv(out / "grid_ik.csv").columns)
    for name in ("grid_gt_nn.csv", "grid_ik.csv", "referential_ik.csv", "profiles.csv", "dataset_profiles.csv"):
        assert (out / name).is_file(), name
    from torch.utils.tensorboard import SummaryWriter

    with SummaryWriter(str(tmp_path / "run")) as writer:  # a training run's curves (as rsl-rl logs them)
        for it in range(5):
            writer.add_scalar("Train/mean_reward", 0.1 * it, it)
    r = _pointing("report", out, "--out", tmp_path / "report.pdf", "--run", tmp_path / "run")
    assert r.returncode == 0, r.stderr
    assert shutil.which("pdftotext"), "pdftotext (poppler-utils) is needed; .ci/run installs it"
    text = subprocess.run(["pdftotext", "-layout", str(tmp_path / "report.pdf"), "-"], capture_output=True,
                          text=True, check=True).stdout
    assert "Correlation of accuracy with training-target density" in text and "Referential game" in text
    ik = metrics["systems"]["ik"]
    assert f"{ik['grid']['mean_r_pt']:.3f}" in text and f"{ik['kde_correlation']['spearman_r']:+.3f}" in text
    assert "+0.718" in text  # the paper's MoGlow correlation beside ours
    assert "Training curves" in text and "Train/mean_reward" in text
    assert "Motion quality over the grid" in text and f"{clips['peak_wrist_speed_mps']['max']:.2f}" in text
    # page 1 is the verdict table: the paper's values, ours with their intervals, verdicts and rules
    first = subprocess.run(["pdftotext", "-layout", "-f", "1", "-l", "1", str(tmp_path / "report.pdf"), "-"],
                           capture_output=True, text=True, check=True).stdout
    assert "Which of the paper's findings hold" in first and "synthetic" in first
    assert "not comparable" in first and "reproduced" in first  # verdict words (the paper's AMP rows: not evaluated)
    assert "0.62" in first and "95.5 %" in first and "+0.718" in first  # the paper's values
    ref = metrics["systems"]["gt_nn"]["referential_overall"]["forearm"]  # GT-NN: a paper system
    assert f"{100 * ref['ci95'][0]:.1f}, {100 * ref['ci95'][1]:.1f}]" in first  # ours, with its interval
    assert "Rules" in first and "Holm" in first
    # the statistics, for tools: intervals (ci95) and Holm-corrected paired tests (p_holm)
    assert len(ik["grid"]["ci95"]["mean_r_pt"]) == 2 and "ci95" in ik["naturalness"]
    assert ik["grid"]["ci95"]["mean_r_pt"][0] <= ik["grid"]["mean_r_pt"] <= ik["grid"]["ci95"]["mean_r_pt"][1]
    (pair,) = metrics["comparisons"]["grid_r_pt"]
    assert {pair["a"], pair["b"]} == {"gt_nn", "ik"} and 0.0 <= pair["p_holm"] <= 1.0 and pair["n"] == 27
    assert any(v["verdict"] == "not comparable" for v in metrics["verdicts"])  # the paper's AMP rows: not evaluated
    r = _pointing("render", "gt_nn", "--target", 2.0, -0.5, 1.4, "--out", tmp_path / "g.mp4",
                  "--width", 320, "--height", 240, "--fps", 10)
    assert r.returncode == 0, r.stderr
    import imageio.v3 as iio

    frames = iio.imread(tmp_path / "g.mp4")
    assert frames.ndim == 4 and frames.shape[0] >= 20 and frames.shape[1:] == (240, 320, 3) and frames.std() > 5
    red = (frames[..., 0] > 150) & (frames[..., 1] < 80) & (frames[..., 2] < 80)  # the target ball
    assert red.reshape(len(frames), -1).sum(1).min() >= 10  # in view in every frame, with the character
    bad = [("eval", "--systems", "nope", "--out", tmp_path / "x"),
           ("report", tmp_path, "--out", tmp_path / "r.pdf"),
           ("render", "ik", "--target", 0, 0, -5, "--out", tmp_path / "bad.mp4")]
    for args in bad:
        r = _pointing(*args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("pointing: error:"), (args, r.stderr)
    assert not (tmp_path / "bad.mp4").exists() and not (tmp_path / "r.pdf").exists()


def test_training_cells_of_the_report():
    """The trained-policies table: AMP iterations, kept iterations and env steps; MoGlow steps and windows."""
    from pointing_task.evaluation.report import _training_cells

    amp = [{"iterations": 900, "kept_iteration": k, "samples": 3_686_400} for k in (149, 899, 449, 599)]
    assert _training_cells(amp) == ["3600", "149–899", "14.7 M", "–"]
    assert _training_cells(amp[:2]) == ["1800", "149/899", "7.4 M", "–"]
    assert _training_cells([{"steps": 1000, "best_step": 900, "samples": 32_000}]) == ["1000", "900", "32 k windows", "–"]
    for f, acc in zip(amp, (0.71, 0.85, 0.9, 0.6)):  # train.json since session 6: the discriminator at the kept iteration
        f["kept"] = {"amp_acc_policy": acc, "amp_acc_expert": 0.8}
    assert _training_cells(amp)[3] == "0.60–0.90 / 0.80"


def test_the_video_camera_frames_the_character_and_the_ball():
    import mujoco

    from pointing_task.evaluation.render import framing_camera

    model = mujoco.MjModel.from_xml_string("<mujoco><visual><global offwidth='320' offheight='240'/></visual>"
                                           "<worldbody/></mujoco>")
    data = mujoco.MjData(model)
    scene = mujoco.MjvScene(model, maxgeom=10)
    for target in ([2.0, -0.5, 1.4], [1.5, 1.2, 0.6], [3.2, 0.0, 2.3], [1.8, -1.4, 1.9]):
        cam = framing_camera(np.array(target), 320, 240)
        mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), None, cam, mujoco.mjtCatBit.mjCAT_ALL, scene)
        eye = np.mean([scene.camera[i].pos for i in range(2)], axis=0)
        forward = np.mean([scene.camera[i].forward for i in range(2)], axis=0)
        up = np.mean([scene.camera[i].up for i in range(2)], axis=0)
        right = np.cross(forward, up)
        half_v = np.tan(np.radians(45.0) / 2)
        half_h = half_v * 320 / 240
        for point in ([0, 0, 0.0], [0, 0, 1.9], target):  # the feet, the head, the ball: inside the frame
            d = np.asarray(point) - eye
            depth = d @ forward
            assert depth > 0.5 and abs(d @ right / depth) < half_h and abs(d @ up / depth) < half_v, (target, point)


def test_compact_curves_keep_every_value_of_a_rarely_logged_scalar(tmp_path):
    from pointing_task.evaluation.report import CURVES, read_curves

    steps = np.arange(1000)
    table = pd.DataFrame({"step": steps, "Loss/x": steps * 0.1,
                          "Validation/score": np.where(steps % 50 == 49, steps / 1000, np.nan)})
    table.to_csv(tmp_path / CURVES, index=False)
    compact = read_curves(tmp_path, every=5)
    assert list(compact["Validation/score"].dropna().index) == list(range(49, 1000, 50))  # all 20 validations
    assert set(range(0, 1000, 5)) <= set(compact.index) and 999 in compact.index and len(compact) == 200 + 20
    short = tmp_path / "short"
    short.mkdir()
    table.iloc[:150].to_csv(short / CURVES, index=False)
    assert len(read_curves(short, every=5)) == 150  # a short table is kept whole


def test_report_tables_drop_constant_columns_but_not_all():
    """A column the same in every row is left out; rows alike in every column (two systems trained the
    same way) keep their columns, instead of a table of names only (it divided by zero)."""
    from pointing_task.evaluation.report import _drop_constant_columns

    header = ["system", "a", "b", "c"]
    assert _drop_constant_columns(header, [["x", "1", "2", "3"], ["y", "1", "5", "3"]]) == \
        (["system", "b"], [["x", "2"], ["y", "5"]])
    same = [["x", "1", "2", "3"], ["y", "1", "2", "3"]]
    assert _drop_constant_columns(header, same) == (header, same)
    assert _drop_constant_columns(header, same[:1]) == (header, same[:1])


def test_report_table_columns_are_as_wide_as_their_text():
    from pointing_task.evaluation.report import _column_widths

    w = _column_widths(["system", "D acc"], [["a", "0.66–0.74 / 0.92–0.96"], ["bb", "x"]])
    # widest texts 6 and 21 characters, plus 2 each: 8 / 31 and 23 / 31
    assert w == [8 / 31, 23 / 31]
    # a header of two lines counts its longer line ("median", 6 characters, not 11): 8 / 14 and 6 / 14
    assert _column_widths(["r_pt\nmedian", "back"], [["0.5", "1.00"]]) == [8 / 14, 6 / 14]


def test_hold_speed_sees_an_arm_that_drifts_back_through_the_hold():
    fps = 30.0
    still = np.zeros((91, 3))
    # up 0.6 m in 0.5 s (1.2 m/s), held 1.5 s, back down in 0.5 s: the frames within 5 cm of the
    # 0.6 m reach are the hold's 45 still frames and the stroke frames at 0.55 m and more (speed 1.2
    # m/s: two on the way up, frames 14-15, and two down), so the median is 0
    held = _vertical(91, fps, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.6, 0.0])
    assert gesture_quality(_two_wrist_motion(held, still, fps))["hold_speed_mps"] == pytest.approx(0.0, abs=1e-9)
    # the same, drifting back 0.1 m/s through the hold (0.6 → 0.45 m, the forearm could stay on a
    # target): the frames within 5 cm of the reach are the raise's last and the hold's first 0.5 s,
    # 15 frames at 0.1 m/s against 2 at 1.2 m/s: the median is 0.1 m/s
    drift = _vertical(91, fps, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.45, 0.0])
    assert gesture_quality(_two_wrist_motion(drift, still, fps))["hold_speed_mps"] == pytest.approx(0.1)
    # a 60 fps motion is measured at 30 fps
    drift60 = _vertical(181, 60.0, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.45, 0.0])
    assert gesture_quality(_two_wrist_motion(drift60, np.zeros((181, 3)), 60.0))["hold_speed_mps"] == pytest.approx(0.1)


def _benchmark(name: str):
    """The module of ``benchmarks/<name>.py`` (benchmarks are scripts, not a package)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(name, Path(__file__).parent.parent / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_naturalness_diagnosis_labels_each_window_by_the_gestures_stage():
    diag = _benchmark("naturalness_diagnosis")
    fps = 30.0
    # up 0.6 m at 1.2 m/s (0.04 m a frame) to frame 15, held to frame 60, down to frame 75: 5 cm from the
    # start from frame 2 to 73, within 5 cm of the reach from frame 14 to 61; the 0.5 s windows (15
    # frames, every 3rd) centre on frames 7, 10, …, 82: 3 in the raise, 16 in the hold, 4 in the
    # retraction, 3 at rest after it, none before the raise (it starts at once)
    from pointing_task.evaluation.naturalness import FEATURE_KEYPOINTS, window_features

    held = _vertical(91, fps, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.6, 0.0])
    keypoints = np.zeros((91, len(FEATURE_KEYPOINTS), 3))
    keypoints[:, FEATURE_KEYPOINTS.index("right_wrist")] = held
    keypoints[:, :, 1] += np.arange(len(FEATURE_KEYPOINTS)) * 0.1  # apart, so no keypoint is another's twin
    motion = Motion(keypoints, FEATURE_KEYPOINTS, fps, "right", None)
    stages = diag.window_stages(motion)
    assert np.bincount(stages, minlength=5).tolist() == [0, 3, 16, 4, 3]
    assert len(stages) == len(window_features(motion))
    split = diag.stage_split([motion], [motion])
    assert split["hold"]["share"] == pytest.approx(16 / 26) and split["hold"]["clips_share"] == pytest.approx(16 / 26)
    assert split["hold"]["frechet_distance"] == pytest.approx(0.0, abs=1e-6)
    assert split["raise"]["frechet_distance"] is None  # 3 windows: too few for a covariance
    feats = window_features(motion)  # the features made once by the caller give the same split
    assert diag.stage_split([motion], [motion], feats, feats) == split


def test_naturalness_diagnosis_times_the_way_back_from_the_hold_by_hand():
    diag = _benchmark("naturalness_diagnosis")
    fps = 30.0
    # held at 0.6 m to frame 60, then down 0.04 m a frame to 0 at frame 75: the hold band (within 5 cm
    # of the reach) ends at frame 61 (0.56 m); below 0.5 m at frame 63 (0.48), below 0.3 at 68 (0.28),
    # below 0.1 at 73 (0.08), below 5 cm at 74 (0.04)
    back = _vertical(91, fps, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.6, 0.0])
    # the same raise, sagging to 0.32 m (0.0187 m a frame) and staying there: its band ends at frame
    # 62 (0.563 m), below 0.5 m at frame 66 (0.488); never within 0.3 m of the start
    sag = _vertical(91, fps, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.6, 0.32])
    motions = [Motion(x[:, None, :], ("right_wrist",), fps, "right", None) for x in (back, sag)]
    one = diag.way_back(motions[:1])
    assert one["0.5"]["median_s"] == pytest.approx(2 / fps) and one["0.3"]["median_s"] == pytest.approx(7 / fps)
    assert one["0.1"]["median_s"] == pytest.approx(12 / fps) and one["0.05"]["median_s"] == pytest.approx(13 / fps)
    both = diag.way_back(motions)
    assert both["0.5"] == {"median_s": pytest.approx((2 / fps + 4 / fps) / 2), "never": 0}
    assert both["0.3"] == {"median_s": pytest.approx(7 / fps), "never": 1}
    assert both["0.05"]["never"] == 1


def test_naturalness_diagnosis_measures_the_reachs_overshoot_by_hand():
    diag = _benchmark("naturalness_diagnosis")
    fps = 30.0
    # straight to 0.6 m and held: the frames beyond 0.36 m (60 % of the reach) are all but the ramps'
    # lower parts, and most sit at 0.6: no overshoot
    held = _vertical(91, fps, [0.0, 0.5, 2.0, 2.5], [0.0, 0.6, 0.6, 0.0])
    # up to 0.7 m at 0.5 s, back to a 0.6 m hold by 0.8 s: the up frames' median is 0.6, 10 cm short
    shot = _vertical(91, fps, [0.0, 0.5, 0.8, 2.0, 2.5], [0.0, 0.7, 0.6, 0.6, 0.0])
    one = lambda x: Motion(x[:, None, :], ("right_wrist",), fps, "right", None)  # noqa: E731
    assert diag.overshoot([one(held)]) == {"median_m": pytest.approx(0.0, abs=1e-12), "p90_m": pytest.approx(0.0, abs=1e-12)}
    both = diag.overshoot([one(held), one(shot)])
    assert both["median_m"] == pytest.approx(0.05) and both["p90_m"] == pytest.approx(0.09)


def test_cluster_breakdown_splits_the_grid_by_cluster_by_hand(tmp_path):
    import json

    import pandas as pd

    cb = _benchmark("cluster_breakdown")
    grid = pd.DataFrame({"r_pt": [0.6, 0.4, 0.5, 0.62], "retracted": [True, False, True, True],
                         "rest_gap_m": [0.02, 0.12, 0.04, 0.01], "hold_speed_mps": [0.1, 0.3, 0.2, 0.02]})
    rows = cb.breakdown(grid, np.array([0, 0, 0, 2]), 3)
    assert [r["points"] for r in rows] == [3, 0, 1]
    assert rows[0]["mean_r_pt"] == pytest.approx(0.5) and rows[0]["retracted_fraction"] == pytest.approx(2 / 3)
    assert rows[0]["rest_gap_median_m"] == pytest.approx(0.04) and rows[0]["hold_speed_median_mps"] == pytest.approx(0.2)
    assert np.isnan(rows[1]["mean_r_pt"]) and rows[2]["mean_r_pt"] == pytest.approx(0.62)
    task = tmp_path / "Pointing-K3-Cluster2-v0"
    task.mkdir()
    (task / "train.json").write_text(json.dumps({"kept_iteration": 1899, "kept": {"score": 0.61}}))
    (tmp_path / "Pointing-K8-Cluster0-v0").mkdir()  # another partition's task is not this one's
    assert cb.kept_validations(tmp_path, 3) == {2: {"kept_iteration": 1899, "validation_score": 0.61}}
    assert [cb.cluster_count(n) for n in ("amp_pfnn_8", "amp_pfnn_8@seed1", "amp_pfnn_3@seed12", "gt_nn")] == [8, 8, 3, None]


def test_grid_directions_bins_cells_and_shortfall_by_hand(tmp_path):
    import pandas as pd

    gd = _benchmark("grid_directions")
    c = np.array([0.0, 0.0, 1.40])  # the grid centre
    # azimuth 0° / 60° (left), elevation 0° / 30°, 2 m out; the last point again, farther
    unit = lambda az, el: np.array([np.cos(np.radians(el)) * np.cos(np.radians(az)),
                                    np.cos(np.radians(el)) * np.sin(np.radians(az)), np.sin(np.radians(el))])
    pts = np.array([c + 2 * unit(0, 0), c + 2 * unit(60, 0), c + 2 * unit(0, 30), c + 2 * unit(60, 30), c + 3 * unit(60, 30)])
    a_bin, e_bin, az, el = gd.direction_bins(pts, 2)
    assert a_bin.tolist() == [0, 1, 0, 1, 1] and e_bin.tolist() == [0, 0, 1, 1, 1]
    assert az == pytest.approx([0.0, 60.0]) and el == pytest.approx([0.0, 30.0])
    r_pt = np.array([0.62, 0.50, 0.60, 0.58, 0.40])
    table = gd.cell_table(a_bin, e_bin, r_pt, 2)
    assert table == pytest.approx(np.array([[0.62, 0.50], [0.60, 0.49]]))  # rows: elevation; columns: azimuth
    # shortfall below 0.62: 0, 0.12, 0.02, 0.04, 0.22 (total 0.40): azimuth 0° carries 0.02, 60° 0.38
    assert gd.shortfall_by_column(a_bin, r_pt, 0.62, 2) == pytest.approx([0.05, 0.95])
    assert gd.shortfall_by_column(a_bin, np.full(5, 0.63), 0.62, 2).tolist() == [0.0, 0.0]
    # the seeds' per-point mean, as the evaluation writes it, is what it reads; other points are refused
    from pointing_task.evaluation.seeds import mean_table

    frame = lambda r, hold, p=pts: pd.DataFrame({"x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "r_pt": r, "hold_speed_mps": hold})
    frame(r_pt, np.full(5, 0.1)).to_csv(tmp_path / "grid_s@seed0.csv", index=False)
    frame(r_pt + 0.02, np.array([0.3, 0.3, 0.3, 0.3, 0.5])).to_csv(tmp_path / "grid_s@seed1.csv", index=False)
    mean_table([tmp_path / "grid_s@seed0.csv", tmp_path / "grid_s@seed1.csv"], tmp_path / "grid_s.csv")
    grid = gd.load_grid(tmp_path, "s")
    assert grid["r_pt"].to_numpy() == pytest.approx(r_pt + 0.01)
    assert grid["hold_speed_mps"].to_numpy() == pytest.approx([0.2, 0.2, 0.2, 0.2, 0.3])
    frame(r_pt, np.full(5, 0.1)).to_csv(tmp_path / "grid_gt_nn.csv", index=False)
    assert gd.main([str(tmp_path), "--system", "s"]) == 0
    assert gd.main([str(tmp_path), "--system", "missing"]) == 2  # one error line, exit 2
    frame(r_pt, np.full(5, 0.1), pts + 0.5).to_csv(tmp_path / "grid_gt_nn.csv", index=False)
    assert gd.main([str(tmp_path), "--system", "s"]) == 2  # not on the same grid points


def test_learning_milestones_by_hand(tmp_path):
    import json

    lm = _benchmark("learning_milestones")
    # points (r_pt ≥ 0.55) first at 99; points and retracts (≥ 0.9) first at 249, not at 199 (r_pt fell): lag 150
    records = [{"iteration": 49, "mean_r_pt": 0.30, "retracted_fraction": 1.0},
               {"iteration": 99, "mean_r_pt": 0.58, "retracted_fraction": 0.0},
               {"iteration": 149, "mean_r_pt": 0.60, "retracted_fraction": 0.5},
               {"iteration": 199, "mean_r_pt": 0.50, "retracted_fraction": 0.95},
               {"iteration": 249, "mean_r_pt": 0.61, "retracted_fraction": 0.92}]
    assert lm.milestones(records, 0.55, 0.9) == {"pointing": 99, "complete": 249, "lag": 150}
    assert lm.milestones(records[:3], 0.55, 0.9) == {"pointing": 99, "complete": None, "lag": None}
    for name, extra in (("Pointing-K8-Cluster3-v0", {}), ("Pointing-K8-Cluster4-v0", {"mirror_of": "Pointing-K8-Cluster3-v0"})):
        (tmp_path / "seed0" / name).mkdir(parents=True)
        (tmp_path / "seed0" / name / "config.yaml").write_text("task: " + name)
        (tmp_path / "seed0" / name / "train.json").write_text(json.dumps({"validations": records, **extra}))
    (tmp_path / "seed0" / "Pointing-K8-Cluster0-v0").mkdir()  # unfinished: no train.json yet
    (tmp_path / "seed0" / "Pointing-K8-Cluster0-v0" / "config.yaml").write_text("task: Pointing-K8-Cluster0-v0")
    assert [name for name, _ in lm.task_records(tmp_path)] == ["seed0/Pointing-K8-Cluster3-v0"]  # the twin is left out
    assert lm.main([str(tmp_path / "seed0" / "Pointing-K8-Cluster0-v0")]) == 2  # nothing to read: one error, exit 2


def test_hold_band_measures_the_band_and_its_aim_by_hand():
    hb = _benchmark("hold_band")
    fps = 10.0
    # the wrist jumps 1 m up at frame 1 and stays: the band (within 5 cm of the reach) is frames 1–9
    wrist = np.zeros((10, 3))
    wrist[1:, 2] = 1.0
    # forearm straight up on frames 1–4 (0° to a target far above), along +x on frames 5–9 (90°)
    elbow = wrist - np.array([0.0, 0.0, 0.3])
    elbow[5:] = wrist[5:] - np.array([0.3, 0.0, 0.0])
    out = hb.band_measures(wrist, fps, elbow, np.array([0.0, 0.0, 101.0]))
    assert out["band_s"] == pytest.approx(0.9) and out["drift_mps"] == pytest.approx(0.0)
    assert all(out[f"speed_lag{lag}_mps"] == pytest.approx(0.0) for lag in hb.LAGS)
    best, side = (np.e - 1) / np.e, (np.exp(0.5) - 1) / np.e  # θ̂ = 1 and 1/2
    assert out["band_r_pt_max"] == pytest.approx(best, abs=1e-6)
    assert out["band_r_pt_mean"] == pytest.approx((4 * best + 5 * side) / 9, abs=1e-6)
    assert "band_r_pt_mean" not in hb.band_measures(wrist, fps)  # no elbow, no aim
