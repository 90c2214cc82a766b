import dataclasses

import numpy as np
import pytest

from motions.figures import gesture_profiles
from motions.generator import PointingGenerator, SynthConfig, minimum_jerk, neutral_posture, target_from_cylinder
from motions.pointing_ik import PointingIK
from motions.reward import R_PT_MAX
from motions.synth_dataset import PAPER_SCOTT_BANDWIDTH, compare_datasets, scott_bandwidth, synthesize_dataset


def test_minimum_jerk_hand_computed():
    # s(τ) = 10τ³ − 15τ⁴ + 6τ⁵: s(0.5) = 1.25 − 0.9375 + 0.1875 = 0.5; s'(0.5) = 30/16 = 1.875
    assert minimum_jerk(np.array([0.0, 0.5, 1.0, 2.0])).tolist() == [0.0, 0.5, 1.0, 1.0]
    h = 1e-6
    assert (minimum_jerk(np.array(0.5 + h)) - minimum_jerk(np.array(0.5 - h))) / (2 * h) == pytest.approx(1.875)


@pytest.fixture(scope="module")
def ik():
    return PointingIK()


@pytest.mark.parametrize("az,radius,height,hand", [
    (0, 2.0, 1.4, "right"), (-70, 2.5, 0.4, "right"), (60, 1.7, 2.5, "left"), (20, 2.8, 1.0, "left"),
])
def test_ik_puts_the_fingertip_on_the_eye_target_line(ik, az, radius, height, hand):
    target = target_from_cylinder(az, radius, height)
    pose = ik.solve(target, hand, neutral_posture(ik.names), reach=0.68, forearm_weight=0.2)
    assert pose.eye_line_angle_deg < 1.5
    assert pose.fingertip_error < 0.02
    # the rule leaves the forearm a few degrees off the target, never exactly on it
    assert 0.3 < pose.forearm_angle_deg < 12.0


def test_forearm_weight_blends_the_rules(ik):
    target = target_from_cylinder(10, 2.0, 1.8)
    post = neutral_posture(ik.names)
    eye_rule = ik.solve(target, "right", post, forearm_weight=0.02)
    forearm_rule = ik.solve(target, "right", post, forearm_weight=2.0)
    assert forearm_rule.forearm_angle_deg < 2.0 < eye_rule.forearm_angle_deg
    assert eye_rule.eye_line_angle_deg < forearm_rule.eye_line_angle_deg


SMALL = SynthConfig(num_left=2, num_right=2, num_test=1)


def test_generator_is_deterministic(tmp_path):
    synthesize_dataset(tmp_path / "a", seed=7, config=SMALL)
    synthesize_dataset(tmp_path / "b", seed=7, config=SMALL)
    synthesize_dataset(tmp_path / "c", seed=8, config=SMALL)
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert len(files) == 11  # 5 originals + 5 mirrors + manifest
    for name in files:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert (tmp_path / "a" / "train_000.npz").read_bytes() != (tmp_path / "c" / "train_000.npz").read_bytes()


def test_shipped_dataset_is_reproduced(tmp_path, shipped):
    from pointing_task.clusters import cluster_files  # what `pointing data synth` adds

    synthesize_dataset(tmp_path / "ds", seed=0, extra_files=cluster_files)
    names = sorted(p.name for p in shipped.root.iterdir() if not p.name.startswith("."))
    assert names == sorted(p.name for p in (tmp_path / "ds").iterdir())
    # byte for byte on the CPU that made it; elsewhere the last bits of the floats differ (1e-14)
    assert compare_datasets(tmp_path / "ds", shipped.root) == []


def test_compare_datasets_tells_last_bits_from_a_change(tmp_path, shipped):
    import json
    import shutil

    a = tmp_path / "a"
    shutil.copytree(shipped.root, a)
    clip = a / "train_003.npz"
    with np.load(clip) as z:
        arrays = {k: z[k] for k in z.files}
    params = json.loads(str(arrays["params"]))
    params["durations_s"]["raise"] *= 1 + 3e-16 * 50  # a few units in the last place
    arrays["params"] = np.array(json.dumps(params))
    arrays["keypoints"] = arrays["keypoints"] * (1 + 1e-14)
    np.savez(clip, **arrays)
    assert clip.read_bytes() != (shipped.root / "train_003.npz").read_bytes()
    assert compare_datasets(a, shipped.root) == []  # the same dataset
    arrays["keypoints"] = arrays["keypoints"] + 1e-5  # 10 µm: a different dataset
    np.savez(clip, **arrays)
    (difference,) = compare_datasets(a, shipped.root)
    assert difference.startswith("train_003.npz: keypoints: differs by up to 1e-05"), difference
    (a / "test_000.npz").unlink()
    assert f"test_000.npz: only in {shipped.root}" in compare_datasets(a, shipped.root)


def test_shipped_dataset_shape(shipped):
    train = shipped.split("train")
    assert len(train) == 104 and len(shipped.split("test")) == 20
    originals = [c for c in train if not c.mirrored]
    assert sum(c.hand == "left" for c in originals) == 25 and sum(c.hand == "right" for c in originals) == 27
    assert all(c.source == "synthetic" and c.fps == 60.0 for c in shipped.clips)
    assert "SYNTHETIC" in shipped.manifest["note"]
    for c in train:
        assert 0 < c.phase_bounds[0] < c.phase_bounds[1] < c.phase_bounds[2] < c.phase_bounds[3] < c.num_frames - 1


def test_calibration_against_the_paper(shipped):
    bw = scott_bandwidth(shipped.targets("train"))
    for axis, paper in PAPER_SCOTT_BANDWIDTH.items():
        assert abs(bw[axis] / paper - 1) <= 0.25, axis
    assert bw["lateral"] > bw["height"] > bw["depth"]


def test_profiles_are_bell_shaped_and_below_the_maximum(shipped):
    for clip in shipped.split("train"):
        accuracy, speed = gesture_profiles(clip)
        peak = accuracy.max()
        assert peak < 1.0  # human pointing is not perfectly aligned
        assert accuracy[0] < 0.8 * peak and accuracy[-1] < 0.8 * peak and accuracy[50] > 0.9 * peak
        assert 1.0 <= clip.params["peak_wrist_speed_mps"] <= 2.5
        # speed: low at rest, a peak during the raise, near zero in the hold
        assert speed[0] < 0.3 and speed.max() > 1.0
    assert max(c.params["peak_r_pt"] for c in shipped.clips) < R_PT_MAX


def test_hand_follows_the_target_side():
    gen = PointingGenerator(dataclasses.replace(SMALL))
    rng = np.random.default_rng(0)
    draws = [gen.sample_target(rng) for _ in range(400)]
    az = np.array([f["azimuth_deg"] for _, _, f in draws])
    right = np.array([h == "right" for _, h, _ in draws])
    assert right[az < -25].all() and not right[az > 45].any()
    assert right[(az > 0) & (az < 10)].mean() > 0.5  # the dominant (right) hand reaches into the left
