import math

import numpy as np
import pytest
import torch

from motions.features import KEY_KEYPOINTS, amp_feature_size, amp_frame_features, amp_pair_features
from motions.library import MotionLibrary, quat_multiply


@pytest.fixture(scope="module")
def library(shipped):
    return MotionLibrary(shipped.split("train"), "upper_body")


def test_sampling_and_interpolation(library):
    rng = np.random.default_rng(0)
    ids = library.sample_clips(64, rng)
    times = library.sample_times(ids, rng)
    assert np.all(times >= 0) and np.all(times <= library.clip_duration[ids])
    clip = library.clips[3]
    joint_cols = [clip.qpos_names.index(n) for n in library.joint_names]
    at_frames = library.state(np.full(3, 3), np.array([0.0, 10 / clip.fps, 11 / clip.fps]))
    np.testing.assert_allclose(at_frames.joint_pos, clip.qpos[[0, 10, 11]][:, joint_cols], atol=1e-12)
    mid = library.state(np.array([3]), np.array([10.5 / clip.fps]))
    np.testing.assert_allclose(mid.joint_pos[0], clip.qpos[[10, 11]][:, joint_cols].mean(0), atol=1e-12)
    assert library.phase(np.array([3, 3]), np.array([0.0, 1e9])).tolist() == [0.0, 1.0]


def test_expert_pairs(library):
    feats, phase = library.sample_expert_pairs(256, 1 / 30, np.random.default_rng(1))
    size = amp_feature_size(len(library.joint_names), len(KEY_KEYPOINTS["upper_body"]))
    assert feats.shape == (256, 2 * size) and feats.dtype == torch.float32
    assert torch.isfinite(feats).all() and ((phase >= 0) & (phase <= 1)).all()
    again, _ = library.sample_expert_pairs(256, 1 / 30, np.random.default_rng(1))
    assert torch.equal(feats, again)


def test_expert_windows_are_frames_one_step_apart_and_repeat_the_first_before_the_start(library):
    dt, k = 1 / 30, 5
    pairs, phase = library.sample_expert_pairs(128, dt, np.random.default_rng(2))
    windows, phase_w = library.sample_expert_pairs(128, dt, np.random.default_rng(2), steps=k)
    f = pairs.shape[1] // 2
    assert windows.shape == (128, k * f)
    # the same draws: the window's last two frames are the pair, and the phase is s_t's
    torch.testing.assert_close(windows[:, -2 * f:], pairs, rtol=0, atol=1e-6)
    assert torch.equal(phase, phase_w)
    # by hand: clip 3 at 2 frames (1/15 s) in, frames at −2, −1, 0, 1, 2 steps; the first two clamp to t = 0
    w = library.window_features(np.array([3]), np.array([-2 * dt]), dt, k)[0].reshape(k, f)
    frames = amp_frame_features(library.state(np.full(k, 3), np.array([0.0, 0.0, 0.0, dt, 2 * dt])))
    np.testing.assert_array_equal(w, frames)
    assert np.array_equal(w[0], w[1]) and not np.array_equal(w[2], w[4])


def test_the_hold_still_phase_stops_its_clock_through_the_hold(shipped):
    still = MotionLibrary(shipped.split("train"), "upper_body", hold_still_phase=True)
    c = 3
    _, _, hs, he, _, end = still.phase_knots[c]
    ids = np.full(5, c)
    # by hand: before the hold t / (T − H); through it the hold-start value; after it (t − H) / (T − H)
    times = np.array([0.5 * hs, hs, 0.5 * (hs + he), he, 0.5 * (he + end)])
    span = end - (he - hs)
    expected = np.array([0.5 * hs, hs, hs, hs, 0.5 * (he + end) - (he - hs)]) / span
    np.testing.assert_allclose(still.phase(ids, times), expected, atol=1e-12)
    assert still.phase(np.array([c]), np.array([end]))[0] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="alternatives"):
        MotionLibrary(shipped.split("train")[:2], "upper_body", segment_phase=True, hold_still_phase=True)


def test_velocities_match_finite_differences(library):
    clip = library.clips[0]
    a = library.state(np.array([0]), np.array([1.0]))
    b = library.state(np.array([0]), np.array([1.0 + 1 / clip.fps]))
    fd = (b.joint_pos - a.joint_pos) * clip.fps
    np.testing.assert_allclose(a.joint_vel, fd, atol=0.2)


def _state(yaw=0.0):
    half = yaw / 2
    q = np.array([[math.cos(half), 0, 0, math.sin(half)]])
    rot = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    return (np.array([[1.0, 2.0, 0.9]]), q, (rot @ [0.5, 0, 0])[None], np.array([[0, 0, 0.3]]),
            np.array([[0.1, -0.2]]), np.array([[1.0, 2.0]]), (np.array([[1.0, 2.0, 0.9]]) + (rot @ [0.3, 0, 0.5]))[None])


def test_frame_features_hand_computed():
    from motions.features import HumanoidState

    f = amp_frame_features(HumanoidState(*_state(0.0)))[0]
    # height 0.9 | tilt: x axis (1,0,0), z axis (0,0,1) | lin vel (0.5,0,0) | ang vel (0,0,0.3)
    # | joints 0.1 −0.2 | joint vel 1 2 | key (0.3, 0, 0.5)
    expected = [0.9, 1, 0, 0, 0, 0, 1, 0.5, 0, 0, 0, 0, 0.3, 0.1, -0.2, 1, 2, 0.3, 0, 0.5]
    np.testing.assert_allclose(f, expected, atol=1e-6)


def test_features_are_heading_invariant():
    from motions.features import HumanoidState

    a = amp_frame_features(HumanoidState(*_state(0.0)))
    b = amp_frame_features(HumanoidState(*_state(1.1)))
    np.testing.assert_allclose(a, b, atol=1e-5, rtol=0)
    pair = amp_pair_features(HumanoidState(*_state(0.0)), HumanoidState(*_state(0.3)))
    assert pair.shape == (1, 40)


def test_quaternion_product():
    i = np.array([0.0, 1, 0, 0])
    j = np.array([0.0, 0, 1, 0])
    np.testing.assert_allclose(quat_multiply(i, j), [0, 0, 0, 1])  # i·j = k


def test_expert_pairs_are_one_step_of_real_motion_drawn_from_every_clip(library):
    """Black-box: the sampler must not pair a state with itself, nor draw from a few clips only."""
    dt, n = 1 / 30, 600
    feats, phase = library.sample_expert_pairs(n, dt, np.random.default_rng(2))
    feats = feats.numpy().astype(np.float64)
    d = len(library.joint_names)
    size = feats.shape[1] // 2
    q0, qd0, q1 = feats[:, 13:13 + d], feats[:, 13 + d:13 + 2 * d], feats[:, size + 13:size + 13 + d]
    # s_t+1 is the clip dt later: its joint angles moved by about the joint velocity × dt
    moving = np.abs(qd0) > 0.5
    assert moving.sum() > 100
    step = (q1 - q0)[moving] / dt
    assert np.corrcoef(step, qd0[moving])[0, 1] > 0.9
    assert np.median(np.abs(step - qd0[moving]) / np.abs(qd0[moving])) < 0.2
    # each sample's joint angles lie on some clip's trajectory; those clips cover most of the library
    frames = [library.state(np.full(c.num_frames, k), np.arange(c.num_frames) / c.fps).joint_pos
              for k, c in enumerate(library.clips)]
    owner = np.array([np.argmin([np.min(np.linalg.norm(f - q, axis=1)) for f in frames]) for q in q0[:200]])
    assert len(np.unique(owner)) >= 0.5 * min(library.num_clips, 200)
    assert phase.min() < 0.1 and phase.max() > 0.9  # the whole clip, not one moment


def test_segment_phase_maps_each_clips_knots_to_the_median_phase(shipped):
    import dataclasses

    a, b = shipped.split("train")[:2]
    a = dataclasses.replace(a, phase_bounds=np.array([60, 120, 150, 180]))  # 1, 2, 2.5, 3 s at 60 fps
    b = dataclasses.replace(b, phase_bounds=np.array([30, 60, 120, 150]))  # 0.5, 1, 2, 2.5 s
    lib = MotionLibrary([a, b], "upper_body", segment_phase=True)
    ta, tb = lib.clip_duration
    expect = [0.0] + [(x / ta + y / tb) / 2 for x, y in zip((1, 2, 2.5, 3), (0.5, 1, 2, 2.5))] + [1.0]
    np.testing.assert_allclose(lib.phase_canon, expect, atol=1e-12)
    # every knot lands on its canonical phase, and a time halfway between knots halfway between them
    np.testing.assert_allclose(lib.phase(np.zeros(6, int), lib.phase_knots[0]), expect, atol=1e-12)
    np.testing.assert_allclose(lib.phase(np.ones(2, int), np.array([1.5, 0.25])),
                               [(expect[2] + expect[3]) / 2, expect[1] / 2], atol=1e-12)
    # the same stage of the gesture has one phase in both clips (the plain phase does not)
    ends = np.array([2.5, 2.0])
    assert lib.phase(np.arange(2), ends)[0] == lib.phase(np.arange(2), ends)[1]
    plain = MotionLibrary([a, b], "upper_body")
    np.testing.assert_allclose(plain.phase(np.arange(2), ends), ends / lib.clip_duration)
    assert lib.phase(np.array([0, 0]), np.array([-1.0, 1e9])).tolist() == [0.0, 1.0]
