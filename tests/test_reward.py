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
