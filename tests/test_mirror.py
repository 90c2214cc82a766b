import numpy as np

from motions.kinematics import full_body_kinematics
from motions.mirror import mirror_clip, mirror_keypoints, mirror_qpos


def test_mirror_twice_is_identity(shipped):
    clip = shipped.clips[0]
    twice = mirror_clip(mirror_clip(clip))
    np.testing.assert_array_equal(twice.qpos, clip.qpos)
    np.testing.assert_array_equal(twice.keypoints, clip.keypoints)
    np.testing.assert_array_equal(twice.target, clip.target)
    assert (twice.hand, twice.mirrored) == (clip.hand, clip.mirrored)
    assert twice.params == clip.params and "mirror_note" in mirror_clip(clip).params


def test_mirrored_keypoints_equal_fk_of_mirrored_qpos(shipped):
    fk = full_body_kinematics()
    for clip in shipped.clips[:4]:
        m = mirror_clip(clip)
        np.testing.assert_allclose(fk.keypoints(m.qpos), m.keypoints, atol=1e-5)
        assert m.hand != clip.hand and m.target[1] == -clip.target[1]


def test_random_configurations_mirror_exactly():
    fk = full_body_kinematics()
    rng = np.random.default_rng(3)
    q = np.tile(fk.model.qpos0, (6, 1))
    q[:, 7:] = rng.uniform(-0.7, 0.7, (6, fk.model.nq - 7))
    q[:, :3] += rng.normal(0, 0.3, (6, 3))
    quat = rng.normal(size=(6, 4))
    q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    np.testing.assert_allclose(mirror_keypoints(fk.keypoints(q), fk.keypoint_names),
                               fk.keypoints(mirror_qpos(q)), atol=1e-12)


def test_shipped_mirror_pairs(shipped):
    by_file = {rec["file"]: c for rec, c in zip(shipped.manifest["clips"], shipped.clips)}
    for rec in shipped.manifest["clips"]:
        if rec["mirror_of"]:
            original = by_file[rec["mirror_of"]]
            np.testing.assert_allclose(mirror_clip(original).qpos, by_file[rec["file"]].qpos, atol=1e-6)
