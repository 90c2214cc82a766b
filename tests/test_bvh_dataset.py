"""Bring your own mocap (issue 18): the closed-form arm retargeting, BVH export and re-import, and a
folder of takes with a targets CSV becoming a dataset that validates, registers tasks and trains."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motions.bvh import BVHError, retarget_bvh
from motions.bvh_dataset import read_targets_csv, split_takes
from motions.bvh_export import clip_to_bvh, export_takes, to_file_coordinates
from motions.reward import angle_between
from motions.retarget import _ry, _rx, _shoulder_branches, _turn, interpolate_qpos

ROOT = Path(__file__).resolve().parent.parent


def _cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "experiments.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd or ROOT)


def test_turn_hand_computed():
    # up → forward is a quarter turn about +y: (0, 0, 2) goes to (2, 0, 0), (0, 1, 0) stays
    now = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    np.testing.assert_allclose(_turn(np.array([0.0, 0.0, 1.0]), now, np.array([0.0, 0.0, 2.0])),
                               [[2.0, 0.0, 0.0], [0.0, 0.0, 2.0]], atol=1e-12)
    np.testing.assert_allclose(_turn(np.array([0.0, 0.0, 1.0]), now[:1], np.array([0.0, 1.0, 0.0])), [[0.0, 1.0, 0.0]],
                               atol=1e-12)
    np.testing.assert_allclose(_turn(np.array([0.0, 0.0, 1.0]), -now[1:], np.array([0.0, 0.0, 2.0])),
                               [[0.0, 0.0, -2.0]], atol=1e-12)  # opposite: flipped


@pytest.mark.parametrize("u", [(0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.6, -0.48, 0.64), (0.0, -1.0, 0.0), (-0.3, 0.9, 0.3)])
def test_both_shoulder_branches_put_the_arm_on_the_direction(u):
    u = np.asarray(u) / np.linalg.norm(u)
    branches = _shoulder_branches(u, prev_y=0.3)
    assert len(branches) == (1 if abs(u[1]) > 0.99 else 2)  # one at the gimbal (arm straight out)
    for y, x in branches:
        np.testing.assert_allclose(_ry(y) @ _rx(x) @ [0.0, 0.0, -1.0], u, atol=2e-3)


def test_interpolate_qpos_hand_computed():
    q = np.zeros((2, 37))
    q[:, 3] = 1.0
    q[1, 3:7] = [0.0, 0.0, 0.0, -1.0]  # 180° about z, written with w = 0 and a minus sign
    q[1, 0], q[1, 10] = 2.0, 1.0
    mid = interpolate_qpos(np.array([0.0, 2.0]), q, np.array([1.0]))[0]
    assert mid[0] == pytest.approx(1.0) and mid[10] == pytest.approx(0.5)
    np.testing.assert_allclose(np.abs(mid[3:7]), [np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)], atol=1e-12)  # 90° about z


def test_an_exported_clip_imports_back_to_the_same_motion(tmp_path, shipped):
    """Export a shipped clip as BVH (HumanIK names, y up, cm) and import it with nothing told: the
    joints, up axis and units are detected, and every keypoint but the eyes returns within 1 cm and
    the pointing angle within 0.5°."""
    clip = next(c for c in shipped.clips if c.hand == "right" and not c.mirrored)
    path = tmp_path / "take.bvh"
    path.write_text(clip_to_bvh(clip))
    back = retarget_bvh(path, to_file_coordinates(clip.target))
    assert back.hand == clip.hand and back.params["up"] == "y" and back.params["scale"] == pytest.approx(0.01)
    np.testing.assert_allclose(back.target, clip.target, atol=1e-9)
    kept = [i for i, n in enumerate(clip.keypoint_names) if n != "eyes"]
    assert np.linalg.norm(back.keypoints[:, kept] - clip.keypoints[:, kept], axis=-1).max() < 0.01

    def angle(c):
        w, e = c.keypoint("right_wrist"), c.keypoint("right_elbow")
        return np.degrees(angle_between(c.target - w, w - e))

    assert np.abs(angle(back) - angle(clip)).max() < 0.5


def test_targets_csv_errors_name_the_line(tmp_path):
    csv = tmp_path / "t.csv"
    csv.write_text("file,x,y\na.bvh,1,2\n")
    with pytest.raises(BVHError, match=r"missing \['z'\]"):
        read_targets_csv(csv)
    csv.write_text("file,x,y,z\na.bvh,1,2,3\nb.bvh,1,two,3\n")
    with pytest.raises(BVHError, match="line 3: x, y, z must be numbers"):
        read_targets_csv(csv)
    csv.write_text("File, X, Y, Z, Hand\na.bvh,1,2,3,\nb.bvh,1,2,3,left\n")  # header case and spaces, hand optional
    rows = read_targets_csv(csv)
    assert [(r.file, r.hand) for r in rows] == [("a.bvh", None), ("b.bvh", "left")]
    csv.write_text("file,x,y,z,hand\na.bvh,1,2,3,both\n")
    with pytest.raises(BVHError, match="line 2"):
        read_targets_csv(csv)


def test_split_is_seeded_and_keeps_both_splits():
    takes = [f"t{i}.bvh" for i in range(10)]
    a, b = split_takes(takes, 0.3, seed=4), split_takes(takes, 0.3, seed=4)
    assert a == b and list(a.values()).count("test") == 3
    assert split_takes(takes, 0.3, seed=5) != a
    assert list(split_takes(takes[:3], 0.01, seed=0).values()).count("test") == 1  # never an empty test split
    assert set(split_takes(takes[:3], 0.0, seed=0).values()) == {"train"}


def test_a_folder_of_takes_becomes_a_dataset_that_trains(tmp_path):
    """3 takes (exported from the shipped clips) + a corrupt take + a take the CSV does not list: the
    bad ones are named, the rest import (exit status 2 = two failed), and the dataset validates, has
    figures, registers tasks, and trains experiments/smoke.yaml with --set env.dataset."""
    takes = tmp_path / "session"
    r = _cli("data", "export-bvh", ROOT / "motions" / "synthetic", "--out", takes, "--takes", 3)
    assert r.returncode == 0, r.stderr
    csv = (takes / "targets.csv").read_text().splitlines()
    rows = [csv[0].replace(",hand", "")] + [line.rsplit(",", 1)[0] for line in csv[1:]]  # no hand column: inferred
    (takes / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n")
    rows.append("broken.bvh,0,100,100")
    (takes / "extra").mkdir()
    (takes / "extra" / "unlisted.bvh").write_text("HIERARCHY\n")
    (tmp_path / "targets.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "dataset"
    r = _cli("data", "import-bvh", takes, "--targets", tmp_path / "targets.csv", "--out", out, "--test", 0.34)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "failed: broken.bvh: unexpected end of file" in r.stderr
    assert "failed: extra/unlisted.bvh: no row in targets.csv" in r.stderr
    assert "3 takes (2 train, 1 test), 6 clips with mirrors; 2 failed" in r.stdout
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["source"] == "bvh" and sorted(manifest["failed_takes"]) == ["broken.bvh", "extra/unlisted.bvh"]
    originals = [c for c in manifest["clips"] if c["mirror_of"] is None]
    assert [c["hand"] for c in originals] == [line.rsplit(",", 1)[1] for line in csv[1:]]  # inferred = exported
    for rec in manifest["clips"]:
        twin = rec["mirror_of"] or rec["file"].replace(".npz", "_mirror.npz")
        assert next(c["split"] for c in manifest["clips"] if c["file"] == twin) == rec["split"]
    from motions.clip import load_clip

    assert load_clip(out / originals[0]["file"]).source == f"bvh:{originals[0]['take']}"
    assert (out / "clusters.json").is_file()

    r = _cli("data", "validate", out)
    assert r.returncode == 0 and json.loads(r.stdout)["train"] == 4, r.stderr
    r = _cli("data", "figures", out, "--out", tmp_path / "figures.png")
    assert r.returncode == 0 and (tmp_path / "figures.png").stat().st_size > 10_000, r.stderr
    r = _cli("tasks", "--dataset", out, "--json")
    tasks = {t["task"]: t["clips"] for t in json.loads(r.stdout)}
    assert tasks["Pointing-All-v0"] == 4 and tasks["Pointing-K3-Cluster0-v0"] >= 1
    r = _cli("train", ROOT / "experiments" / "smoke.yaml", "--set", f"env.dataset={out}", "--out", tmp_path / "runs",
             cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    train = json.loads(next((tmp_path / "runs" / "smoke").rglob("train.json")).read_text())
    assert train


def test_folder_import_refuses_bad_arguments_in_one_line(tmp_path):
    (tmp_path / "takes").mkdir()
    r = _cli("data", "import-bvh", tmp_path / "takes", "--out", tmp_path / "ds")
    assert r.returncode == 2 and "needs --targets CSV" in r.stderr and r.stderr.count("\n") == 1
    (tmp_path / "t.csv").write_text("file,x,y,z\n")
    r = _cli("data", "import-bvh", tmp_path / "takes", "--targets", tmp_path / "t.csv", "--out", tmp_path / "ds")
    assert r.returncode == 2 and "no takes listed" in r.stderr and not (tmp_path / "ds").exists()
    (tmp_path / "t.csv").write_text("file,x,y,z\nmissing.bvh,1,2,3\n")
    r = _cli("data", "import-bvh", tmp_path / "takes", "--targets", tmp_path / "t.csv", "--out", tmp_path / "ds")
    assert r.returncode == 1 and "missing.bvh: listed in the targets file but not found" in r.stderr
    assert not (tmp_path / "ds").exists()


def test_a_take_without_a_gesture_fails_by_name(tmp_path, shipped):
    from motions.bvh_dataset import import_bvh_folder

    originals = [c for c in shipped.clips if not c.mirrored]
    takes = tmp_path / "takes"
    export_takes([("a", originals[0]), ("b", originals[1])], takes)
    (takes / "still.bvh").write_text(clip_to_bvh(originals[0], qpos=np.repeat(originals[0].qpos[:1], 20, axis=0), fps=30.0))
    (takes / "targets.csv").write_text((takes / "targets.csv").read_text() + "still.bvh,0,150,100,right\n")
    result = import_bvh_folder(takes, takes / "targets.csv", tmp_path / "ds", test_fraction=0.0)
    assert result.imported == ["a.bvh", "b.bvh"] and "no pointing gesture" in result.failed["still.bvh"]
    assert (tmp_path / "ds" / "manifest.json").is_file()
    # with one take held out, one training take is left: too few, and nothing is written
    result = import_bvh_folder(takes, takes / "targets.csv", tmp_path / "ds2", test_fraction=0.5)
    assert result.out is None and "at least 2" in result.error and not (tmp_path / "ds2").exists()
