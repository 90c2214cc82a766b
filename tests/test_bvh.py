from pathlib import Path

import numpy as np
import pytest

from motions.bvh import BVHError, bvh_positions, parse_bvh, retarget_bvh
from motions.clip import load_clip, save_clip
from motions.reward import pointing_reward

FIXTURE = Path(__file__).parent / "fixtures" / "point_right_cmu.bvh"  # written by hand, CMU naming, cm


def test_bvh_forward_kinematics_hand_computed():
    bvh = parse_bvh(FIXTURE.read_text())
    joints, ends = bvh_positions(bvh)
    # frame 0: arm hanging. RightArm at hips (0, 95, 0) + LowerBack 8 + Spine 12 + Spine1 13
    # + RightShoulder (−5, 10) + RightArm (−13, 0) = (−18, 138, 0)
    np.testing.assert_allclose(joints["RightArm"][0], [-18, 138, 0])
    np.testing.assert_allclose(joints["RightHand"][0], [-18, 138 - 29 - 25, 0])
    # frame 4: RightArm rotated −90° about X turns −Y into +Z: elbow 29 cm forward, fingertip 71
    np.testing.assert_allclose(joints["RightForeArm"][4], [-18, 138, 29], atol=1e-9)
    np.testing.assert_allclose(ends["RightHandIndex1"][4], [-18, 138, 71], atol=1e-9)


def test_import_fixture(tmp_path):
    clip = retarget_bvh(FIXTURE, target=[-18, 138, 200])
    assert clip.source == "bvh:point_right_cmu.bvh" and clip.hand == "right" and clip.fps == pytest.approx(10)
    # the target: 2 m in front, 0.18 m to the right, at 1.38 m (cm → m, Y-up/+Z-forward → our axes)
    np.testing.assert_allclose(clip.target, [2.0, -0.18, 1.38], atol=0.02)
    r = pointing_reward(clip.keypoint("right_elbow"), clip.keypoint("right_wrist"), clip.target)
    assert r[4] > 0.6 and r[0] < 0.3  # points at the target at the peak, not at rest
    assert clip.phase_bounds.tolist() == [1, 4, 5, 7]
    # the retargeted forearm direction follows the BVH one
    fore = clip.keypoint("right_wrist")[4] - clip.keypoint("right_elbow")[4]
    assert fore[0] / np.linalg.norm(fore) > 0.99
    save_clip(clip, tmp_path / "c.npz")
    assert load_clip(tmp_path / "c.npz").source == "bvh:point_right_cmu.bvh"


def test_custom_map_and_unknown_skeleton(tmp_path):
    text = FIXTURE.read_text().replace("RightForeArm", "R_Elbow_Joint")
    renamed = tmp_path / "renamed.bvh"
    renamed.write_text(text)
    # no shipped map fits, but the hierarchy does: the elbow is the right hand's parent
    auto = retarget_bvh(renamed, target=[-18, 138, 200], hand="right")
    assert auto.params["joint_map"]["right_elbow"] == "R_Elbow_Joint"
    import re

    anonymous = tmp_path / "anonymous.bvh"  # names that say nothing: refused, listing joints and the way out
    count = iter(range(1000))
    anonymous.write_text(re.sub(r"(ROOT|JOINT) (\S+)", lambda m: f"{m.group(1)} J{next(count)}", FIXTURE.read_text()))
    with pytest.raises(BVHError) as e:
        retarget_bvh(anonymous, target=[0, 140, 200])
    msg = str(e.value)
    assert "cannot tell" in msg and "right_wrist" in msg and "J0" in msg and "--map" in msg
    assert "right_elbow←RightForeArm" in msg  # and why the shipped maps did not fit
    mapping = tmp_path / "map.yaml"
    mapping.write_text("\n".join([
        "pelvis: Hips", "chest: Spine1", "head: Head", "right_shoulder: RightArm",
        "right_elbow: R_Elbow_Joint", "right_wrist: RightHand", "left_shoulder: LeftArm",
        "left_elbow: LeftForeArm", "left_wrist: LeftHand"]))
    clip = retarget_bvh(renamed, target=[-18, 138, 200], map_path=mapping, hand="right")
    assert clip.hand == "right"
    mapping.write_text("pelvis: Hips\nelbow_thing: X\n")
    with pytest.raises(BVHError, match="unknown keypoint"):
        retarget_bvh(renamed, target=[0, 0, 0], map_path=mapping)


def _first_motion_value(text: str, value: str) -> str:
    """The BVH text with the first number after 'Frame Time:' replaced by ``value``."""
    head, sep, tail = text.partition("Frame Time:")
    lines = tail.split("\n")
    numbers = lines[1].split()
    lines[1] = " ".join([value] + numbers[1:])
    return head + sep + "\n".join(lines)


@pytest.mark.parametrize("mutate,needle", [
    (lambda t: t.replace("HIERARCHY", "HIERARCHIE"), "expected 'HIERARCHY'"),
    (lambda t: t.replace("Frames: 9", "Frames: 10"), "MOTION has"),
    (lambda t: t.replace("Xposition", "Wposition", 1), "unknown channel"),
    (lambda t: _first_motion_value(t, "nan"), "is not a finite value"),
    (lambda t: _first_motion_value(t, "abc"), "MOTION value 'abc' is not a number"),
    (lambda t: _first_motion_value(t, "1e308"), "is not a finite value within"),
    (lambda t: t.replace("Frames: 9", "Frames: nine"), "MOTION needs 'Frames: N'"),
])
def test_malformed_files(tmp_path, mutate, needle):
    bad = tmp_path / "bad.bvh"
    bad.write_text(mutate(FIXTURE.read_text()))
    with pytest.raises(BVHError, match=needle):
        retarget_bvh(bad, target=[0, 0, 0])


def test_motive_naming_is_recognised(tmp_path):
    import re

    motive = {"Hips": "Hip", "LowerBack": "Ab", "Spine": "Spine2", "Spine1": "Chest", "Neck": "Neck",
              "Head": "Head", "RightShoulder": "RShoulder", "RightArm": "RUArm", "RightForeArm": "RFArm",
              "RightHand": "RHand", "RightHandIndex1": "RIndex1", "LeftShoulder": "LShoulder",
              "LeftArm": "LUArm", "LeftForeArm": "LFArm", "LeftHand": "LHand", "LeftHandIndex1": "LIndex1",
              "RightUpLeg": "RThigh", "RightLeg": "RShin", "RightFoot": "RFoot", "RightToeBase": "RToe",
              "LeftUpLeg": "LThigh", "LeftLeg": "LShin", "LeftFoot": "LFoot", "LeftToeBase": "LToe"}
    text = FIXTURE.read_text()
    for cmu, name in motive.items():
        text = re.sub(rf"\b{cmu}\b", f"Skeleton_{name}", text)
    path = tmp_path / "motive.bvh"
    path.write_text(text)
    clip = retarget_bvh(path, target=[-18, 138, 200])
    assert clip.params["joint_map"]["right_elbow"] == "Skeleton_RFArm"
    r = pointing_reward(clip.keypoint("right_elbow"), clip.keypoint("right_wrist"), clip.target)
    assert r[4] > 0.6


@pytest.mark.parametrize("scale", [0.0, -1.0, float("nan"), 100.0])
def test_a_bad_scale_is_refused(scale):
    with pytest.raises(BVHError, match="--scale"):
        retarget_bvh(FIXTURE, target=[-18, 138, 200], scale=scale)


def test_the_plan_is_told_before_retargeting_and_the_file_is_read_once(monkeypatch):
    import motions.bvh as bvh_module
    from motions.bvh import import_plan

    calls, told = [], []
    real = bvh_module._plan
    monkeypatch.setattr(bvh_module, "_plan", lambda *a, **k: calls.append(a) or real(*a, **k))
    progress_before_plan = []
    clip = retarget_bvh(FIXTURE, target=[-18, 138, 200], on_plan=told.append,
                        progress=lambda done, total: progress_before_plan.append(not told))
    assert len(calls) == 1 and len(told) == 1 and not any(progress_before_plan)
    monkeypatch.setattr(bvh_module, "_plan", real)
    assert told[0] == import_plan(FIXTURE)  # what the dry run says
    assert told[0]["frames"] == clip.num_frames and told[0]["up"] == clip.params["up"]
