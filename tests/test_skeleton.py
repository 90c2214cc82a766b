"""Joint maps told from names and hierarchy (motions/skeleton.py), on BVH skeletons written here in
the published joint naming of ten conventions, with T and A rest poses, y or z up, and four units."""

import numpy as np
import pytest

from motions.bvh import bvh_positions, parse_bvh
from motions.skeleton import detect_joint_map, detect_up_and_scale, tokens

# per convention: pelvis, spine joints (last = where the arms meet), neck, head, collar (or None),
# upper arm, forearm, twist between forearm and hand (or None), hand, index finger (or None),
# thigh, shin, foot, toe (or None); "{S}" is the side as the convention writes it
CONVENTIONS = {
    "biovision": ("Hips", ["Chest", "Chest2"], "Neck", "Head", "{S}Collar", "{S}Shoulder", "{S}Elbow", None,
                  "{S}Wrist", None, "{S}Hip", "{S}Knee", "{S}Ankle", None, ("Left", "Right")),
    "cmu": ("Hips", ["LowerBack", "Spine", "Spine1"], "Neck", "Head", "{S}Shoulder", "{S}Arm", "{S}ForeArm", None,
            "{S}Hand", "{S}HandIndex1", "{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase", ("Left", "Right")),
    "mixamo": ("mixamorig:Hips", ["mixamorig:Spine", "mixamorig:Spine1", "mixamorig:Spine2"], "mixamorig:Neck",
               "mixamorig:Head", "mixamorig:{S}Shoulder", "mixamorig:{S}Arm", "mixamorig:{S}ForeArm", None,
               "mixamorig:{S}Hand", "mixamorig:{S}HandIndex1", "mixamorig:{S}UpLeg", "mixamorig:{S}Leg",
               "mixamorig:{S}Foot", "mixamorig:{S}ToeBase", ("Left", "Right")),
    "humanik": ("Hips", ["Spine", "Spine1", "Spine2"], "Neck", "Head", "{S}Shoulder", "{S}Arm", "{S}ForeArm",
                "{S}ForeArmRoll", "{S}Hand", "{S}HandIndex1", "{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase",
                ("Left", "Right")),
    "motive": ("Skeleton_Hip", ["Skeleton_Ab", "Skeleton_Chest"], "Skeleton_Neck", "Skeleton_Head",
               "Skeleton_{S}Shoulder", "Skeleton_{S}UArm", "Skeleton_{S}FArm", None, "Skeleton_{S}Hand", None,
               "Skeleton_{S}Thigh", "Skeleton_{S}Shin", "Skeleton_{S}Foot", "Skeleton_{S}Toe", ("L", "R")),
    "rokoko": ("Hips", ["Spine1", "Spine2", "Spine3", "Spine4"], "Neck", "Head", "{S}Shoulder", "{S}Arm",
               "{S}ForeArm", "{S}ForeArmTwist", "{S}Hand", "{S}IndexProximal", "{S}UpLeg", "{S}Leg", "{S}Foot",
               "{S}ToeBase", ("Left", "Right")),
    "xsens": ("Pelvis", ["L5", "L3", "T12", "T8"], "Neck", "Head", "{S}Shoulder", "{S}UpperArm", "{S}Forearm",
              None, "{S}Hand", None, "{S}UpperLeg", "{S}LowerLeg", "{S}Foot", "{S}Toe", ("Left", "Right")),
    "lafan1": ("Hips", ["Spine", "Spine1", "Spine2"], "Neck", "Head", "{S}Shoulder", "{S}Arm", "{S}ForeArm", None,
               "{S}Hand", None, "{S}UpLeg", "{S}Leg", "{S}Foot", "{S}Toe", ("Left", "Right")),
    "sfu": ("Hips", ["Spine", "Spine1"], "Neck", "Head", "{S}Shoulder", "{S}Arm", "{S}ForeArm", None, "{S}Hand",
            "{S}HandIndex1", "{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase", ("Left", "Right")),
    "smpl": ("pelvis", ["spine1", "spine2", "spine3"], "neck", "head", "{S}_collar", "{S}_shoulder", "{S}_elbow",
             None, "{S}_wrist", None, "{S}_hip", "{S}_knee", "{S}_ankle", "{S}_foot", ("left", "right")),
}
# (convention, rest pose, up axis, file units per metre)
CASES = [("biovision", "T", "y", 100.0), ("cmu", "T", "y", 100.0 / 2.54), ("mixamo", "A", "y", 100.0),
         ("humanik", "T", "z", 100.0), ("motive", "A", "y", 1.0), ("rokoko", "T", "y", 100.0),
         ("xsens", "A", "z", 1.0), ("lafan1", "T", "y", 100.0), ("sfu", "A", "y", 1000.0), ("smpl", "T", "z", 1.0)]


def _skeleton_text(convention: str, pose: str, up: str, units: float, motion: dict | None = None,
                   frames: int = 2) -> tuple[str, dict]:
    """BVH text of the convention (``frames`` frames; ``motion``: {keypoint role: (frames, 3, 3) rotation
    matrices in our frame, x forward, y left, z up}; other joints at rest), and the joint each keypoint
    must be told as (and ``_offsets``: each joint's offset in metres, our frame)."""
    (pelvis, spine, neck, head, collar, upper, fore, twist, hand, index, thigh, shin, foot, toe,
     sides) = CONVENTIONS[convention]
    # our frame: x forward, y left, z up (metres); the file's: y-up → (left, up, forward), z-up → (forward, left, up)
    to_file = (lambda v: np.array([v[1], v[2], v[0]])) if up == "y" else (lambda v: np.array(v, dtype=float))
    down = np.radians(45.0 if pose == "A" else 0.0)
    lines, expect = ["HIERARCHY"], {"_offsets": {}}
    depth = [0]
    order: list[str] = []

    def open_joint(kind: str, name: str, offset) -> None:
        order.append(name)
        expect["_offsets"][name] = np.asarray(offset, dtype=float)
        pad = "  " * depth[0]
        lines.append(f"{pad}{kind} {name}")
        lines.append(f"{pad}{{")
        off = to_file(np.asarray(offset, dtype=float) * units)
        lines.append(f"{pad}  OFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}")
        chans = "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation" if kind == "ROOT" \
            else "3 Zrotation Xrotation Yrotation"
        lines.append(f"{pad}  CHANNELS {chans}")
        depth[0] += 1

    def end_site(offset) -> None:
        pad = "  " * depth[0]
        off = to_file(np.asarray(offset, dtype=float) * units)
        lines.extend([f"{pad}End Site", f"{pad}{{", f"{pad}  OFFSET {off[0]:.4f} {off[1]:.4f} {off[2]:.4f}", f"{pad}}}"])

    def close(n: int = 1) -> None:
        for _ in range(n):
            depth[0] -= 1
            lines.append("  " * depth[0] + "}")

    open_joint("ROOT", pelvis, [0, 0, 1.0])
    expect["pelvis"] = pelvis
    for k, name in enumerate(spine):
        open_joint("JOINT", name, [0, 0, 0.45 / len(spine)])
    expect["chest"] = spine[-1]
    open_joint("JOINT", neck, [0, 0, 0.1])
    open_joint("JOINT", head, [0, 0, 0.12])
    end_site([0, 0, 0.15])
    close(2)
    expect["head"] = head
    arm = np.array([0.0, np.cos(down), -np.sin(down)])
    for side_word, side, sign in ((sides[0], "left", 1.0), (sides[1], "right", -1.0)):
        n = lambda t: t.replace("{S}", side_word)  # noqa: E731
        opened = 0
        if collar:
            open_joint("JOINT", n(collar), [0, sign * 0.05, 0.05])
            opened += 1
        d = arm * [1, sign, 1]
        open_joint("JOINT", n(upper), [0, sign * 0.12, 0] if collar else [0, sign * 0.17, 0.05])
        open_joint("JOINT", n(fore), d * 0.28)
        opened += 2
        if twist:
            open_joint("JOINT", n(twist), d * 0.12)
            open_joint("JOINT", n(hand), d * 0.13)
            opened += 2
        else:
            open_joint("JOINT", n(hand), d * 0.25)
            opened += 1
        if index:
            open_joint("JOINT", n(index), d * 0.08)
            end_site(d * 0.09)
            close()
        else:
            end_site(d * 0.17)
        close(opened)
        expect[f"{side}_shoulder"], expect[f"{side}_elbow"], expect[f"{side}_wrist"] = n(upper), n(fore), n(hand)
    close(len(spine))
    for side_word, side, sign in ((sides[0], "left", 1.0), (sides[1], "right", -1.0)):
        n = lambda t: t.replace("{S}", side_word)  # noqa: E731
        open_joint("JOINT", n(thigh), [0, sign * 0.09, -0.05])
        open_joint("JOINT", n(shin), [0, 0, -0.45])
        open_joint("JOINT", n(foot), [0, 0, -0.42])
        if toe:
            open_joint("JOINT", n(toe), [0.12, 0, -0.06])
            end_site([0.05, 0, 0])
            close(4)
        else:
            end_site([0.15, 0, -0.06])
            close(3)
        expect[f"{side}_hip"], expect[f"{side}_knee"], expect[f"{side}_ankle"] = n(thigh), n(shin), n(foot)
    close()
    from scipy.spatial.transform import Rotation

    perm = np.stack([to_file(e) for e in np.eye(3)], axis=1)  # columns: our axes in file coordinates
    rows = []
    for t in range(frames):
        values = []
        for name in order:
            role = next((k for k, v in expect.items() if v == name and k != "_offsets"), None)
            values += [0.0, 0.0, 0.0] if name == order[0] else []  # the root's position
            if motion and role in motion:
                r_file = perm @ motion[role][t] @ perm.T
                values += list(Rotation.from_matrix(r_file).as_euler("ZXY", degrees=True))
            else:
                values += [0.0, 0.0, 0.0]
        rows.append(" ".join(f"{v:.5f}" for v in values))
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0083333", *rows]
    return "\n".join(lines) + "\n", expect


@pytest.mark.parametrize("convention,pose,up,units", CASES, ids=[c[0] for c in CASES])
def test_each_convention_is_told_without_a_map(convention, pose, up, units):
    text, expect = _skeleton_text(convention, pose, up, units)
    bvh = parse_bvh(text, convention)
    found, notes = detect_joint_map(bvh, convention)
    for key, joint in expect.items():
        if key != "_offsets":
            assert found.get(key) == joint, (convention, key, found.get(key), joint)
    assert found["right_index_tip"].endswith("/end") and notes
    joints, ends = bvh_positions(bvh)
    frame0 = {"head": joints[expect["head"]][0], "pelvis": joints[expect["pelvis"]][0],
              **{name: p[0] for name, p in joints.items()}}
    detected_up, scale, why = detect_up_and_scale(frame0)
    assert detected_up == up and scale == pytest.approx(1.0 / units, rel=1e-6), why


def test_name_tokens_and_sides():
    assert tokens("mixamorig:LeftHandIndex1") == ("left", ["hand", "index", "1", "handindex1"])
    assert tokens("RUArm")[0] == "right" and tokens("Skeleton_LFArm")[0] == "left"
    assert tokens("left_wrist") == ("left", ["wrist"])
    assert tokens("RightForeArmRoll")[0] == "right" and "roll" in tokens("RightForeArmRoll")[1]
    assert tokens("Root")[0] is None and tokens("LowerBack")[0] is None and tokens("Leg")[0] is None


def test_import_bvh_dry_run_prints_the_choice_and_writes_nothing(tmp_path):
    import subprocess
    import sys

    text, _ = _skeleton_text("biovision", "A", "z", 100.0)
    path = tmp_path / "take.bvh"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "data", "import-bvh", str(path), "--target", "0", "0",
                        "100", "--dry-run"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "up z" in r.stdout and "centimetres" in r.stdout and "right_elbow=RightElbow" in r.stdout
    assert "right_shoulder=RightShoulder" in r.stdout  # Biovision's upper arm, under the Collar
    assert not list(tmp_path.glob("*.npz"))


def _arm_angles(shoulder, elbow, wrist) -> tuple[np.ndarray, np.ndarray]:
    """(elbow flexion, forearm elevation above the horizontal), degrees, per frame."""
    upper, fore = elbow - shoulder, wrist - elbow
    cos = np.sum(upper * fore, axis=-1) / np.linalg.norm(upper, axis=-1) / np.linalg.norm(fore, axis=-1)
    return np.degrees(np.arccos(np.clip(cos, -1, 1))), np.degrees(np.arcsin(fore[..., 2] / np.linalg.norm(fore, axis=-1)))


def _rotation(axis, degrees: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.radians(degrees) * np.asarray(axis, dtype=float)).as_matrix()


@pytest.mark.parametrize("convention,pose,up,units", CASES, ids=[c[0] for c in CASES])
def test_each_convention_imports_with_the_arm_angles_of_the_file(tmp_path, convention, pose, up, units):
    """The right arm rises to point forward and up while its elbow bends 35°; the left arm swings
    forward and a little up while its elbow bends 70°. The imported clip's elbow flexion and forearm
    elevation match the file's own kinematics (computed here, independently of motions.bvh:
    rotations composed down the chain) within 5°, on both arms and every frame (6 frames at 120 fps:
    the body is solved at frames 0, 4 and 5 and interpolated between)."""
    from motions.bvh import retarget_bvh

    frames = 6
    raise_deg = np.linspace(0.0, 1.0, frames)
    a_pose = 45.0 if pose == "A" else 0.0
    # per side: (turn from the side to the front about z, lift about the forward axis, elbow bend)
    plan = {"right": (80.0, -(40.0 + a_pose), -35.0), "left": (-50.0, 15.0 + a_pose, 70.0)}
    upper = {side: [_rotation([0, 0, 1], yaw * f) @ _rotation([1, 0, 0], lift * f) for f in raise_deg]
             for side, (yaw, lift, _) in plan.items()}
    fore = {side: [_rotation([1, 0, 0], bend * f) for f in raise_deg] for side, (_, _, bend) in plan.items()}
    motion = {f"{side}_{k}": np.array(v[side]) for side in plan for k, v in (("shoulder", upper), ("elbow", fore))}
    text, expect = _skeleton_text(convention, pose, up, units, motion=motion, frames=frames)
    path = tmp_path / f"{convention}.bvh"
    path.write_text(text)
    clip = retarget_bvh(path, target=[0.0, 0.0, 0.0], hand="right")
    off = expect["_offsets"]
    for side, word in (("right", "Right"), ("left", "Left")):
        # the file's own kinematics, in our frame: the shoulder fixed, the forearm and hand offsets rotated
        fore_off = off[expect[f"{side}_elbow"]]
        twist = [n for n in off if n.endswith(("ForeArmTwist", "ForeArmRoll")) and word in n]
        hand_off = off[expect[f"{side}_wrist"]] + (off[twist[0]] if twist else 0.0)
        s = np.zeros((frames, 3))
        e = np.array([s[t] + upper[side][t] @ fore_off for t in range(frames)])
        w = np.array([e[t] + upper[side][t] @ fore[side][t] @ hand_off for t in range(frames)])
        flex_file, elev_file = _arm_angles(s, e, w)
        kp = {n: clip.keypoints[:, clip.keypoint_names.index(f"{side}_{n}")] for n in ("shoulder", "elbow", "wrist")}
        flex_ours, elev_ours = _arm_angles(kp["shoulder"], kp["elbow"], kp["wrist"])
        np.testing.assert_allclose(flex_ours, flex_file, atol=5.0, err_msg=f"{convention} {side}: elbow flexion")
        np.testing.assert_allclose(elev_ours, elev_file, atol=5.0, err_msg=f"{convention} {side}: forearm elevation")
        assert np.ptp(elev_file) > 10.0 and np.ptp(flex_file) > 30.0  # the motion is not a rest pose
