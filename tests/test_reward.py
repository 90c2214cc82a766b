import math

import numpy as np
import pytest
import torch

from pointing_task.rewards import R_PT_MAX, pointing_angle, pointing_reward, reward_to_angle_deg


def test_hand_computed_values():
    elbow, wrist = np.zeros(3), np.array([1.0, 0.0, 0.0])
    # aligned: θ̂ = 1 → (e − 1)/e = 0.63212
    assert pointing_reward(elbow, wrist, np.array([3.0, 0.0, 0.0])) == pytest.approx(0.632120558, abs=1e-9)
    # 90°: θ̂ = 0.5 → (e^0.5 − 1)/e = (1.648721 − 1)/2.718282 = 0.238651
    assert pointing_reward(elbow, wrist, np.array([1.0, 2.0, 0.0])) == pytest.approx(0.238651219, abs=1e-9)
    # opposite: θ̂ = 0 → 0
    assert pointing_reward(elbow, wrist, np.array([-4.0, 0.0, 0.0])) == pytest.approx(0.0, abs=1e-12)
    assert R_PT_MAX == pytest.approx((math.e - 1) / math.e)


def test_broadcasting_and_torch_agree():
    rng = np.random.default_rng(0)
    elbow, wrist = rng.normal(size=(5, 1, 3)), rng.normal(size=(5, 1, 3))
    target = rng.normal(size=(1, 7, 3))
    r_np = pointing_reward(elbow, wrist, target)
    assert r_np.shape == (5, 7)
    r_t = pointing_reward(torch.tensor(elbow), torch.tensor(wrist), torch.tensor(target))
    np.testing.assert_allclose(r_t.numpy(), r_np, atol=1e-12)
    assert np.all((r_np >= 0) & (r_np <= R_PT_MAX))


def test_angle_and_inverse():
    # 2.2° mean error is the paper's 0.62 (reward → angle → reward round trip)
    assert reward_to_angle_deg(0.62) == pytest.approx(2.195, abs=0.01)
    angle = math.radians(10)
    wrist = np.array([1.0, 0.0, 0.0])
    target = wrist + np.array([math.cos(angle), math.sin(angle), 0.0])
    assert pointing_angle(np.zeros(3), wrist, target) == pytest.approx(angle)
    assert reward_to_angle_deg(pointing_reward(np.zeros(3), wrist, target)) == pytest.approx(10.0)


def test_compiled_scalars_equal_the_numpy_definitions():
    from motions.reward import angle_between, r_pt_of_angle, reward_from_angle, vector_angle

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    a[0], b[0] = [1, 0, 0], [2, 0, 0]  # parallel and opposite: the atan2 form is exact there
    a[1], b[1] = [1, 0, 0], [-3, 0, 0]
    ref = angle_between(a, b)
    got = np.array([vector_angle(*x, *y) for x, y in zip(a, b)])
    np.testing.assert_allclose(got, ref, atol=1e-12, rtol=0)
    assert got[0] == 0.0 and got[1] == pytest.approx(math.pi)
    np.testing.assert_allclose([r_pt_of_angle(x) for x in ref], reward_from_angle(ref), atol=1e-12, rtol=0)


def test_the_capped_gate_pays_keeping_up_with_the_ramp_and_nothing_for_being_ahead():
    from pointing_task.rewards import ClipTiming, goal_reward, reward_from_angle

    clip = ClipTiming(raise_start=0.1, hold_start=1.1, hold_end=2.1, rest=3.0)
    on_target, at_rest = 0.0, math.radians(90.0)  # r_pt 0.632 and (e^0.5 − 1)/e = 0.2387
    assert reward_from_angle(at_rest) == pytest.approx((math.exp(0.5) - 1) / math.e)
    # a quarter into the raise the ramp's weight is 0.25: "latch" pays 0.25·r_pt, "cap_latch" min(r_pt, 0.25·R_PT_MAX)
    t = 0.35
    assert goal_reward(on_target, t, clip, gate="latch")[0] == pytest.approx(0.25 * R_PT_MAX)
    assert goal_reward(on_target, t, clip, gate="cap_latch")[0] == pytest.approx(0.25 * R_PT_MAX)
    assert goal_reward(at_rest, t, clip, gate="latch")[0] == pytest.approx(0.25 * 0.2387, abs=1e-4)
    assert goal_reward(at_rest, t, clip, gate="cap_latch")[0] == pytest.approx(0.1580, abs=1e-4)  # 0.25·0.632
    # three quarters in (cap 0.474): an arm already on target earns what one at r_pt 0.474 does
    t = 0.85
    keeping_up = math.radians(180.0 * (1.0 - math.log(1.0 + math.e * 0.75 * R_PT_MAX)))
    assert reward_from_angle(keeping_up) == pytest.approx(0.75 * R_PT_MAX)
    ahead = goal_reward(on_target, t, clip, gate="cap_latch")[0]
    assert ahead == pytest.approx(goal_reward(keeping_up, t, clip, gate="cap_latch")[0]) == pytest.approx(0.474, abs=1e-3)
    assert goal_reward(at_rest, t, clip, gate="cap_latch")[0] == pytest.approx(0.2387, abs=1e-4)  # behind: its own r_pt
    # before the raise nothing; in the hold r_pt itself; after it the hold's best, as "latch"
    assert goal_reward(on_target, 0.05, clip, gate="cap_latch")[0] == 0.0
    assert goal_reward(on_target, 1.5, clip, gate="cap_latch") == pytest.approx((R_PT_MAX, R_PT_MAX))
    assert goal_reward(at_rest, 2.5, clip, gate="cap_latch", hold_best=0.6)[0] == pytest.approx(0.6)


def test_the_way_back_pays_its_share_capped_by_the_ramp():
    from pointing_task.rewards import ClipTiming, goal_reward

    clip = ClipTiming(raise_start=0.1, hold_start=1.1, hold_end=2.1, rest=3.1)  # 1 s back to rest
    kw = dict(gate="latch", hold_best=0.5, rest_sigma_m=0.25, rest_progress=True, retract_from_m=0.8)
    angle = math.radians(60.0)  # the pose no longer matters after the hold (latched at 0.5)
    # 0.3 s after the hold the ramp is 0.3: an arm 0.4 m from rest is half-way back (0.5 > 0.3) → 0.3·R_PT_MAX
    r, _ = goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.4, **kw)
    assert r == pytest.approx(0.5 + 0.3 * R_PT_MAX)
    # behind: still 0.7 m away (1/8 of the way) → 0.125·R_PT_MAX; at rest it earns the ramp, not more
    assert goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.7, **kw)[0] == pytest.approx(0.5 + 0.125 * R_PT_MAX)
    assert goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.0, **kw)[0] == pytest.approx(0.5 + 0.3 * R_PT_MAX)
    # farther than where the clip's hold ended: nothing; after the clip is back, all of it at rest
    assert goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.9, **kw)[0] == pytest.approx(0.5)
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, **kw)[0] == pytest.approx(0.5 + R_PT_MAX)
    # rest_after_point's gain scales it: a hold no better than the start pose earns none of it
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, rest_after_point=True, start_r_pt=0.5,
                       **kw)[0] == pytest.approx(0.5)
    # without rest_progress: the Gaussian, weighted by the ramp (0.3·R_PT_MAX·e^(−(0.4/0.25)²))
    plain = {**kw, "rest_progress": False}
    assert goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.4, **plain)[0] == pytest.approx(
        0.5 + 0.3 * R_PT_MAX * math.exp(-(0.4 / 0.25) ** 2))


def test_the_way_back_from_the_own_hold_end_pays_nothing_for_sinking_in_the_hold():
    from pointing_task.rewards import ClipTiming, goal_reward, retract_own

    clip = ClipTiming(raise_start=0.1, hold_start=1.1, hold_end=2.1, rest=3.1)
    # d₀ is unset through the hold, then the wrist's distance at the first step past it, then kept
    assert math.isnan(retract_own(math.nan, 2.0, clip, 0.5))
    assert retract_own(math.nan, 2.13, clip, 0.5) == 0.5
    assert retract_own(0.5, 2.3, clip, 0.2) == 0.5
    assert retract_own(math.nan, 2.13, clip, 0.01) == 0.05  # the floor, as the clip's d₀
    kw = dict(gate="latch", hold_best=0.5, rest_sigma_m=0.25, rest_progress=True)
    angle = math.radians(60.0)
    # a hold that sank from the clip's 0.8 m to 0.5 m: 0.1 s past the hold (ramp 0.1), 0.48 m from rest.
    # From the clip's d₀ it is 0.4 of the way back, paid the ramp's 0.1 at once; from its own, 0.04
    r_clip, _ = goal_reward(angle, 2.2, clip, wrist_to_rest_m=0.48, retract_from_m=0.8, **kw)
    r_own, _ = goal_reward(angle, 2.2, clip, wrist_to_rest_m=0.48, retract_from_m=0.5, **kw)
    assert r_clip == pytest.approx(0.5 + 0.1 * R_PT_MAX) and r_own == pytest.approx(0.5 + 0.04 * R_PT_MAX)


def test_rest_after_raise_pays_the_way_back_to_an_arm_that_rose_however_it_pointed():
    from pointing_task.config import PointingEnvCfg
    from pointing_task.rewards import RAISE_SHARE, ClipTiming, goal_reward, hold_raise

    assert RAISE_SHARE == 0.5
    clip = ClipTiming(raise_start=0.1, hold_start=1.1, hold_end=2.1, rest=3.1)
    # the clip's wrist ended its hold 0.8 m from rest: a hold 0.4 m out (half of it) or more earns all of it
    kw = dict(gate="latch", hold_best=0.2, rest_sigma_m=0.25, rest_progress=True, retract_from_m=0.8,
              rest_after_raise=True, start_r_pt=0.3)  # it pointed worse than the start pose: rest_after_point's gain 0
    angle = math.radians(60.0)
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, hold_raise_m=0.6, **kw)[0] == pytest.approx(0.2 + R_PT_MAX)
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, hold_raise_m=0.4, **kw)[0] == pytest.approx(0.2 + R_PT_MAX)
    # 0.2 m out: half the gain; 0.3 s after the hold, at rest, half of the ramp's 0.3
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, hold_raise_m=0.2, **kw)[0] == pytest.approx(
        0.2 + 0.5 * R_PT_MAX)
    assert goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.0, hold_raise_m=0.2, **kw)[0] == pytest.approx(
        0.2 + 0.5 * 0.3 * R_PT_MAX)
    # never raised: none of it
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, hold_raise_m=0.0, **kw)[0] == pytest.approx(0.2)
    # the state: the farthest distance from rest, counted only in the hold
    assert hold_raise(0.3, 1.5, clip, 0.5) == 0.5
    assert hold_raise(0.3, 1.5, clip, 0.1) == 0.3
    assert hold_raise(0.3, 2.5, clip, 0.9) == 0.3
    assert hold_raise(0.0, 0.5, clip, 0.9) == 0.0
    with pytest.raises(ValueError, match="rest_after_raise"):
        PointingEnvCfg(rest_sigma_m=0.25, rest_after_point=True, rest_after_raise=True).check()


def test_rest_settle_pays_the_last_centimetres_once_the_clip_is_back():
    from pointing_task.rewards import ClipTiming, goal_reward

    clip = ClipTiming(raise_start=0.1, hold_start=1.1, hold_end=2.1, rest=3.1)
    kw = dict(gate="latch", hold_best=0.5, rest_sigma_m=0.25, rest_progress=True, retract_from_m=0.8,
              rest_settle_sigma_m=0.1)
    angle = math.radians(60.0)
    # on the way back it is still the share (0.3 s after the hold: 0.3·R_PT_MAX at rest)
    assert goal_reward(angle, 2.4, clip, wrist_to_rest_m=0.0, **kw)[0] == pytest.approx(0.5 + 0.3 * R_PT_MAX)
    # once the clip is back: 12 cm short earns e^(−1.44) of it, where the share paid 1 − 0.12/0.8 = 85 %
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.12, **kw)[0] == pytest.approx(
        0.5 + R_PT_MAX * math.exp(-1.44))
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.0, **kw)[0] == pytest.approx(0.5 + R_PT_MAX)
    off = {**kw, "rest_settle_sigma_m": 0.0}
    assert goal_reward(angle, 3.5, clip, wrist_to_rest_m=0.12, **off)[0] == pytest.approx(0.5 + 0.85 * R_PT_MAX)
