"""Actions about the rest pose, the action-rate penalty, the latch gate, the aim bonus and the data's
hand choice: each checked by hand against the environment."""

import math

import numpy as np
import pytest
import torch

from motions.dataset import load_dataset
from motions.kinematics import full_body_qpos_names
from pointing_task import kernels
from pointing_task.actions import MIN_ACTION_REACH
from pointing_task.handedness import data_hand, fit_switch_azimuth, target_azimuth_deg
from pointing_task.registry import make_vec_env
from pointing_task.rewards import R_PT_MAX

REST = dict(action_offset="rest", action_scale=1.5, random_start_fraction=0.0, nthread=1)


def test_rest_offsets_are_the_clips_mean_first_frame_and_reach():
    env = make_vec_env("Pointing-All-v0", 2, seed=0, **REST)
    train = load_dataset().split("train")
    cols = [full_body_qpos_names().index(env.model.joint(j).name) for j in env.model.actuator_trnid[:, 0]]
    rest = np.mean([c.qpos[0, cols] for c in train], axis=0)
    reach = np.max([np.abs(c.qpos[:, cols] - rest).max(axis=0) for c in train], axis=0)
    np.testing.assert_allclose(env._act_offset, rest)
    np.testing.assert_allclose(env._act_scale, 1.5 * np.maximum(reach, MIN_ACTION_REACH))
    # the trunk (which the clips keep still) gets the floor, the pointing shoulder its ~2.4 rad of flexion
    trunk = [i for i in range(env.model.nu) if env.model.actuator(i).name.startswith("abdomen_x")]
    shoulder = [i for i in range(env.model.nu) if env.model.actuator(i).name == "right_shoulder_y"]
    assert env._act_scale[trunk[0]] == pytest.approx(1.5 * MIN_ACTION_REACH)
    assert env._act_scale[shoulder[0]] > 3.0


def test_zero_action_holds_the_rest_pose():
    env = make_vec_env("Pointing-All-v0", 4, seed=0, **REST)
    env.reset()
    for _ in range(45):  # 1.5 s of a = 0
        env.step(torch.zeros(4, env.num_actions))
        np.testing.assert_allclose(env._ctrl, np.broadcast_to(np.clip(env._act_offset, env._act_lo, env._act_hi),
                                                              env._ctrl.shape))
    hinges = env._qpos[:, env._hinge_q][:, env._act_hinge]
    assert np.abs(hinges - env._act_offset).max() < 0.05  # standing still at the rest pose (rad)
    # and the old convention: a = 0 is joint angle 0, the arms straight down
    zero = make_vec_env("Pointing-All-v0", 4, seed=0, random_start_fraction=0.0, nthread=1)
    zero.step(torch.zeros(4, zero.num_actions))
    np.testing.assert_allclose(zero._ctrl, np.clip(0.0, zero._act_lo, zero._act_hi)[None].repeat(4, 0))


def test_action_history_starts_at_the_start_pose():
    env = make_vec_env("Pointing-All-v0", 8, seed=3, random_start_fraction=1.0, action_offset="rest",
                       action_scale=1.5, nthread=1)
    env.reset()
    start = env._ctrl.copy()  # PD targets of the start pose (mid-clip starts)
    # the history is the action whose PD target is that pose: the first a = history costs no rate penalty
    np.testing.assert_allclose(env._act_offset + env._action_prev * env._act_scale, start, atol=1e-9)
    np.testing.assert_allclose(env._action_before, env._action_prev)


def test_action_rate_penalty_by_hand():
    base = make_vec_env("Pointing-All-v0", 6, seed=0, **REST)
    rate = make_vec_env("Pointing-All-v0", 6, seed=0, action_rate_weight=0.05, **REST)
    gen = torch.Generator().manual_seed(0)
    prev = base._action_prev.copy()
    before = base._action_before.copy()
    checked = 0
    for _ in range(40):
        a = torch.clamp(0.3 * torch.randn(6, base.num_actions, generator=gen), -2, 2)
        _, r, _, _ = base.step(a)
        _, r_rate, _, _ = rate.step(a)
        clipped = np.clip(a.numpy().astype(np.float64), -1.0, 1.0)
        # ‖a − a₋₁‖² + ‖a − 2a₋₁ + a₋₂‖², by hand
        expected = ((clipped - prev) ** 2).sum(1) + ((clipped - 2 * prev + before) ** 2).sum(1)
        np.testing.assert_allclose(rate._action_rate, expected, rtol=1e-9)
        np.testing.assert_allclose((r - r_rate).numpy(), 0.05 * expected, rtol=1e-5, atol=1e-6)
        checked += 6
        before, prev = prev, clipped
        reset = rate._steps == 0  # a reset restarts the history at the new start pose
        prev = np.where(reset[:, None], rate._action_prev, prev)
        before = np.where(reset[:, None], rate._action_before, before)
    assert checked == 240
    # the kernel alone: a constant action after a constant history costs nothing; a zig-zag the most
    out, ctrl = np.zeros(1), np.zeros((1, 1))
    p, b = np.array([[0.5]]), np.array([[0.5]])
    kernels.apply_actions(np.array([[0.5]]), 1.0, np.zeros(1), np.ones(1), -np.ones(1), np.ones(1), ctrl, p, b, out)
    assert out[0] == 0.0 and ctrl[0, 0] == 0.5
    p, b = np.array([[-0.5]]), np.array([[0.5]])
    kernels.apply_actions(np.array([[0.5]]), 1.0, np.zeros(1), np.ones(1), -np.ones(1), np.ones(1), ctrl, p, b, out)
    assert out[0] == pytest.approx(1.0 + 4.0)  # (0.5 + 0.5)² + (0.5 + 1.0 + 0.5)²


def paired_rewards(reference, variant, steps: int, seed: int):
    """Step two envs with the same random actions (0.3 σ); yield each step's (reference r, variant r)."""
    gen = torch.Generator().manual_seed(seed)
    for _ in range(steps):
        a = 0.3 * torch.randn(reference.num_envs, reference.num_actions, generator=gen)
        yield reference.step(a)[1], variant.step(a)[1]


def test_latch_gate_pays_the_holds_best_after_it():
    ramp = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", random_start_fraction=0.0, nthread=1)
    latch = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="latch", random_start_fraction=0.0, nthread=1)
    after_hold = 0
    for r_ramp, r_latch in paired_rewards(ramp, latch, 150, seed=1):
        c, t = latch._clip, latch._time
        end = latch._hold[2][c]
        keep = latch._steps > 0
        after = keep & (t > end)
        before = keep & (t <= end)
        # up to the hold's end the latch is the ramp; after it, the hold's best r_pt whatever the pose
        np.testing.assert_allclose(r_latch.numpy()[before], r_ramp.numpy()[before], atol=1e-6)
        np.testing.assert_allclose(r_latch.numpy()[after], latch._hold_best[after], atol=1e-6)
        after_hold += int(after.sum())
    assert after_hold > 0
    assert kernels.goal_weight(3, 1.5, 1.0, 2.0, 3.0) == pytest.approx(0.5)  # the ramp's weights


def test_a_start_inside_the_hold_must_still_point():
    env = make_vec_env("Pointing-All-v0", 64, seed=5, random_start_fraction=1.0, goal_gate="latch", nthread=1)
    env.reset()
    _, start, end = env._hold
    c, t = env._clip, env._time
    after = t > end[c]
    assert after.any() and (~after).any()
    assert np.all(env._hold_best[after] == R_PT_MAX) and np.all(env._hold_best[~after] == 0.0)


def test_aim_bonus_by_hand():
    plain = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", random_start_fraction=0.0, nthread=1)
    aim = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", random_start_fraction=0.0,
                       aim_sigma_deg=5.0, nthread=1)
    paid = 0
    for r, r_aim in paired_rewards(plain, aim, 120, seed=2):
        c, t = aim._clip, aim._time
        weight = np.array([kernels.goal_weight(2, t[i], *(h[c[i]] for h in aim._hold)) for i in range(8)])
        # R_PT_MAX · exp(−(θ / 5°)²), weighted as r_pt is
        expected = weight * R_PT_MAX * np.exp(-(aim._out["angle_deg"] / 5.0) ** 2)
        keep = aim._steps > 0
        np.testing.assert_allclose((r_aim - r).numpy()[keep], expected[keep], atol=1e-6)
        paid += int((expected[keep] > 0).sum())
    assert paid > 0  # steps with r_pt paid also carried the bonus (tiny for random arms, but not zero)


def test_aim_bonus_in_hold_only_by_hand():
    kw = dict(goal_gate="cap_latch", random_start_fraction=0.5, aim_sigma_deg=20.0, nthread=1)
    plain = make_vec_env("Pointing-All-v0", 8, seed=0, **kw)
    hold = make_vec_env("Pointing-All-v0", 8, seed=0, aim_in_hold=True, **kw)
    raised = held = 0
    for r, r_hold in paired_rewards(plain, hold, 120, seed=2):
        c, t = hold._clip, hold._time
        raise_start, hold_start, hold_end = (h[c] for h in hold._hold)
        bonus = R_PT_MAX * np.exp(-(hold._out["angle_deg"] / 20.0) ** 2)
        weight = np.array([kernels.goal_weight(5, t[i], raise_start[i], hold_start[i], hold_end[i]) for i in range(8)])
        in_hold = (hold_start <= t) & (t <= hold_end)
        # the plain env pays weight · bonus over the raise and the hold; the hold-only one the hold's share alone
        expected = np.where((weight > 0) & ~in_hold & (t <= hold_end), -weight * bonus, 0.0)
        keep = hold._steps > 0
        np.testing.assert_allclose((r_hold - r).numpy()[keep], expected[keep], atol=1e-6)
        raised += int((expected[keep] < -1e-4).sum())
        held += int((keep & in_hold).sum())
    assert raised > 0 and held > 0  # both the raise's (withheld) and the hold's (kept) bonus were reached


def test_hand_choice_follows_the_data():
    # constructed: right hand for azimuths below +10°, left above; the fitted switch lies between
    az = np.radians(np.r_[np.linspace(-80, 5, 30), np.linspace(15, 80, 30)])
    targets = np.stack([2 * np.cos(az), 2 * np.sin(az), np.full_like(az, 1.4)], axis=1)
    hands = ["right"] * 30 + ["left"] * 30
    switch = fit_switch_azimuth(targets, hands)
    assert 5.0 < switch < 15.0
    assert list(data_hand(targets, switch)) == hands
    with pytest.raises(ValueError, match="both hands"):
        fit_switch_azimuth(targets, ["right"] * 60)
    with pytest.raises(ValueError, match="'left' or 'right'"):
        fit_switch_azimuth(targets, ["rigth"] * 60)
    assert target_azimuth_deg(np.array([[1.0, -1.0, 0.0]]))[0] == pytest.approx(-45.0)
    # the shipped data: mirrored, so the switch is the midline; the README's target on the right gets
    # a right-hand clip even in a cluster whose nearest clip is a left-hand one
    env = make_vec_env("Pointing-K8-Cluster3-v0", 1, nthread=1)
    assert abs(env.switch_azimuth_deg) < 1.0
    target = np.array([[2.0, -0.5, 1.4]])
    nearest_any = int(np.argmin(np.linalg.norm(env.library.targets - target, axis=1)))
    assert env.library.hands[nearest_any] == "left"  # what picked the left hand before
    chosen = int(env.nearest_clip(target)[0])
    assert env.library.hands[chosen] == "right"
    right_clips = [i for i, h in enumerate(env.library.hands) if h == "right"]
    assert chosen == min(right_clips, key=lambda i: np.linalg.norm(env.library.targets[i] - target[0]))
    every = make_vec_env("Pointing-All-v0", 1, nthread=1)
    assert every.library.hands[int(every.nearest_clip(np.array([[2.0, 0.5, 1.4]]))[0])] == "left"


@pytest.mark.parametrize("field, value", [("action_offset", "mean"), ("action_scale", 0.0),
                                          ("action_rate_weight", -1.0), ("aim_sigma_deg", 120.0),
                                          ("goal_gate", "latched")])
def test_bad_action_and_shaping_settings_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        make_vec_env("Pointing-All-v0", 1, **{field: value})


def test_overspeed_penalty_by_hand():
    base = make_vec_env("Pointing-All-v0", 6, seed=0, **REST)
    fast = make_vec_env("Pointing-All-v0", 6, seed=0, overspeed_weight=0.5, **REST)
    # the limit is the fastest clip's pointing wrist over one control step, forward differences at 30 Hz
    speeds = []
    for c in fast.library.clips:
        w = c.keypoints[:, list(c.keypoint_names).index(f"{c.hand}_wrist")]
        step = int(round(c.fps / fast.cfg.control_hz))  # the clips are at a multiple of the control rate
        speeds.append(np.linalg.norm(w[step::step] - w[:-step:step], axis=1).max() * fast.cfg.control_hz)
    assert fast.wrist_speed_limit_mps == pytest.approx(max(speeds), rel=1e-9)
    assert 1.0 < fast.wrist_speed_limit_mps < 3.0
    gen = torch.Generator().manual_seed(0)
    paid = 0
    for _ in range(12):
        hand = fast._clip_right[fast._clip].astype(np.int64)
        before = fast._site_xpos[np.arange(6), fast._wrist[hand]].copy()
        a = torch.where(torch.rand(6, base.num_actions, generator=gen) < 0.5, -1.0, 1.0)  # bang-bang: fast
        _, r, _, _ = base.step(a)
        _, r_fast, _, _ = fast.step(a)
        after = fast._site_xpos[np.arange(6), fast._wrist[hand]]
        v = np.linalg.norm(after - before, axis=1) / fast.step_dt
        expected = 0.5 * np.maximum(v - fast.wrist_speed_limit_mps, 0.0) ** 2
        live = fast._steps > 0  # (a reset moves the wrist to the new start pose after the step)
        np.testing.assert_allclose((r - r_fast).numpy()[live], expected[live], rtol=1e-5, atol=1e-6)
        paid += int((expected[live] > 0).sum())
    assert paid > 0  # full-range actions move some wrists faster than any clip does
    still = make_vec_env("Pointing-All-v0", 4, seed=0, overspeed_weight=0.5, **REST)
    plain = make_vec_env("Pointing-All-v0", 4, seed=0, **REST)
    zero = torch.zeros(4, still.num_actions)
    for _ in range(5):  # a = 0 holds the rest pose: nothing to pay
        torch.testing.assert_close(still.step(zero)[1], plain.step(zero)[1])


def _clip_step_speed_limit(env, select) -> float:
    """The fastest any of the env's clips moves its pointing wrist between consecutive control-rate
    frames that ``select(frames, clip)`` keeps, m/s (forward differences, by hand)."""
    limits = []
    for c in env.library.clips:
        w = c.keypoints[:, list(c.keypoint_names).index(f"{c.hand}_wrist")]
        frames = np.arange(0, len(w), int(round(c.fps / env.cfg.control_hz)))
        kept = frames[select(frames, c)]
        limits.append(np.linalg.norm(w[kept[1:]] - w[kept[:-1]], axis=1).max() * env.cfg.control_hz)
    return max(limits)


def _paired_steps(base, variant, steps: int, actions):
    """Step ``base`` and ``variant`` (the same env plus a charge) with the same ``actions()``; yield
    each step's (r, r_variant, v, live, t, clip): both rewards, the variant's pointing-wrist speed
    over the step (m/s), which envs did not reset, their clip time after the step (−1 where reset)
    and the clip each stepped in."""
    rows = np.arange(variant.num_envs)
    for _ in range(steps):
        hand = variant._clip_right[variant._clip].astype(np.int64)
        before = variant._site_xpos[rows, variant._wrist[hand]].copy()
        clip = variant._clip.copy()
        a = actions()
        _, r, _, _ = base.step(a)
        _, r_variant, _, _ = variant.step(a)
        v = np.linalg.norm(variant._site_xpos[rows, variant._wrist[hand]] - before, axis=1) / variant.step_dt
        live = variant._steps > 0
        yield r, r_variant, v, live, np.where(live, variant._time, -1.0), clip


def test_retract_overspeed_penalty_by_hand():
    cfg = {**REST, "random_start_fraction": 1.0}
    base = make_vec_env("Pointing-All-v0", 8, seed=4, **cfg)
    back = make_vec_env("Pointing-All-v0", 8, seed=4, retract_overspeed_weight=0.5, **cfg)
    # the limit: the clips' fastest control step from their hold's end on
    limit = _clip_step_speed_limit(back, lambda frames, c: frames >= c.phase_bounds[2])
    assert back.retract_speed_limit_mps == pytest.approx(limit, rel=1e-9)
    assert 0.5 < back.retract_speed_limit_mps < back.wrist_speed_limit_mps  # the clips go back slower than they raise
    gen = torch.Generator().manual_seed(0)
    paid = spared = 0
    bang = lambda: torch.where(torch.rand(8, base.num_actions, generator=gen) < 0.5, -1.0, 1.0)  # noqa: E731 (fast)
    for r, r_back, v, live, t, clip in _paired_steps(base, back, 24, bang):
        going_back = t > back._hold[2][clip]
        expected = np.where(going_back, 0.5 * np.maximum(v - back.retract_speed_limit_mps, 0.0) ** 2, 0.0)
        np.testing.assert_allclose((r - r_back).numpy()[live], expected[live], rtol=1e-5, atol=1e-6)
        paid += int((expected[live] > 0).sum())
        spared += int((live & ~going_back & (v > back.retract_speed_limit_mps)).sum())
    assert paid > 0 and spared > 0  # a fast wrist pays after the clip's hold only
    with pytest.raises(ValueError, match="retract_overspeed_weight"):
        make_vec_env("Pointing-All-v0", 2, retract_overspeed_weight=-1.0, **REST)


def test_overaccel_penalty_by_hand():
    base = make_vec_env("Pointing-All-v0", 6, seed=1, **{**REST, "random_start_fraction": 1.0})
    jerk = make_vec_env("Pointing-All-v0", 6, seed=1, overaccel_weight=1e-3, **{**REST, "random_start_fraction": 1.0})
    accels = []
    for c in jerk.library.clips:  # the limit: the clips' largest second difference at the control rate
        w = c.keypoints[:, list(c.keypoint_names).index(f"{c.hand}_wrist")]
        step = int(round(c.fps / jerk.cfg.control_hz))
        x = w[::step]
        accels.append(np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=1).max() * jerk.cfg.control_hz ** 2)
    assert jerk.wrist_accel_limit_mps2 == pytest.approx(max(accels), rel=1e-9)
    # an episode starts with its clip's wrist velocity there: the forward difference of its frame
    lib, clip, t = jerk.library, jerk._clip[0], jerk._time[0]
    c = lib.clips[clip]
    w = c.keypoints[:, list(c.keypoint_names).index(f"{c.hand}_wrist")]
    i = int(np.floor(t * c.fps))
    np.testing.assert_allclose(jerk._wrist_velocity[0], (w[i + 1] - w[i]) * c.fps, rtol=1e-9, atol=1e-12)
    gen = torch.Generator().manual_seed(0)
    paid = 0
    for _ in range(12):
        hand = jerk._clip_right[jerk._clip].astype(np.int64)
        before, v_before = jerk._site_xpos[np.arange(6), jerk._wrist[hand]].copy(), jerk._wrist_velocity.copy()
        a = torch.where(torch.rand(6, base.num_actions, generator=gen) < 0.5, -1.0, 1.0)
        _, r, _, _ = base.step(a)
        _, r_jerk, _, _ = jerk.step(a)
        v = (jerk._site_xpos[np.arange(6), jerk._wrist[hand]] - before) / jerk.step_dt
        expected = 1e-3 * np.maximum(np.linalg.norm(v - v_before, axis=1) / jerk.step_dt
                                     - jerk.wrist_accel_limit_mps2, 0.0) ** 2
        live = jerk._steps > 0
        np.testing.assert_allclose((r - r_jerk).numpy()[live], expected[live], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(jerk._wrist_velocity[live], v[live])
        paid += int((expected[live] > 0).sum())
    assert paid > 0  # full-range bang-bang actions change the wrist's speed faster than any clip


def test_action_filter_blends_the_pd_target_from_the_start_pose():
    plain = make_vec_env("Pointing-All-v0", 4, seed=0, **REST)
    filtered = make_vec_env("Pointing-All-v0", 4, seed=0, action_filter=0.5, **REST)
    target = filtered._ctrl.copy()
    np.testing.assert_allclose(target, plain._ctrl)  # both start at the start pose
    gen = torch.Generator().manual_seed(0)
    for _ in range(3):
        a = torch.clamp(0.5 * torch.randn(4, plain.num_actions, generator=gen), -1, 1)
        plain.advance(a)
        filtered.advance(a)
        target = 0.5 * target + 0.5 * plain._ctrl  # plain's ctrl is the unfiltered target of a
        np.testing.assert_allclose(filtered._ctrl, target, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="action_filter"):
        make_vec_env("Pointing-All-v0", 2, seed=0, action_filter=1.0, **REST)


def test_start_ramp_hands_the_arm_over_smoothly_from_a_rest_start():
    cfg = dict(REST, random_start_fraction=0.0)
    plain = make_vec_env("Pointing-All-v0", 4, seed=0, **cfg)
    ramped = make_vec_env("Pointing-All-v0", 4, seed=0, start_ramp_s=0.3, **cfg)
    start = ramped._ctrl.copy()
    np.testing.assert_allclose(start, plain._ctrl)
    assert ramped._rest_start.all()
    gen = torch.Generator().manual_seed(0)
    dt = ramped.step_dt
    for k in range(12):  # 0.4 s: the ramp (0.3 s = 9 steps at 30 Hz) and past it
        a = torch.clamp(0.5 * torch.randn(4, plain.num_actions, generator=gen), -1, 1)
        plain.advance(a)
        ramped.advance(a)
        tau = min((k + 1) * dt / 0.3, 1.0)  # step k's target acts over [k·dt, (k+1)·dt]
        w = 3 * tau ** 2 - 2 * tau ** 3  # first step: τ = 1/9, w = 3/81 − 2/729 = 0.0343
        np.testing.assert_allclose(ramped._ctrl, start + w * (plain._ctrl - start), rtol=1e-12, atol=1e-12)
    assert w == 1.0
    # an episode that starts mid-clip is moving already: never ramped
    mid = make_vec_env("Pointing-All-v0", 4, seed=0, start_ramp_s=0.3, **dict(REST, random_start_fraction=1.0))
    mid_plain = make_vec_env("Pointing-All-v0", 4, seed=0, **dict(REST, random_start_fraction=1.0))
    assert not mid._rest_start.any()
    a = torch.full((4, mid.num_actions), 0.5)
    mid.advance(a)
    mid_plain.advance(a)
    np.testing.assert_allclose(mid._ctrl, mid_plain._ctrl)
    with pytest.raises(ValueError, match="start_ramp_s"):
        make_vec_env("Pointing-All-v0", 2, seed=0, start_ramp_s=-0.1, **REST)


def test_free_arm_limit_by_hand():
    base = make_vec_env("Pointing-All-v0", 6, seed=2, **REST)
    free = make_vec_env("Pointing-All-v0", 6, seed=2, free_arm_weight=20.0, **REST)
    excursions = []  # the limit: the farthest any clip's free wrist gets from its first frame
    for c in free.library.clips:
        w = c.keypoints[:, list(c.keypoint_names).index(f"{'left' if c.hand == 'right' else 'right'}_wrist")]
        excursions.append(np.linalg.norm(w - w[0], axis=1).max())
    assert free.free_arm_limit_m == pytest.approx(max(excursions), rel=1e-12)
    assert 0.01 < free.free_arm_limit_m < 0.3
    clip = free._clip
    other = np.where(free._clip_right[clip], 0, 1)  # _wrist is (left, right)
    start = free._site_xpos[np.arange(6), free._wrist[other]]
    # an episode from the clip's start has its free wrist where the clip's is in its first frame
    np.testing.assert_allclose(start, free._free_rest[clip], atol=2e-3)
    gen = torch.Generator().manual_seed(1)
    paid = 0
    for _ in range(15):
        clip = free._clip.copy()
        a = torch.where(torch.rand(6, base.num_actions, generator=gen) < 0.5, -1.0, 1.0)  # wild: both arms fly
        _, r, _, _ = base.step(a)
        _, r_free, _, _ = free.step(a)
        live = free._steps > 0  # (a reset moves the arms to the new start pose after the step)
        wrist = free._site_xpos[np.arange(6), free._wrist[np.where(free._clip_right[clip], 0, 1)]]
        d = np.linalg.norm(wrist - free._free_rest[clip], axis=1)
        expected = 20.0 * np.maximum(d - free.free_arm_limit_m, 0.0) ** 2
        np.testing.assert_allclose((r - r_free).numpy()[live], expected[live], rtol=1e-5, atol=1e-6)
        paid += int((expected[live] > 0).sum())
    assert paid > 0  # full-range actions throw some free wrists farther than any clip does
    still = make_vec_env("Pointing-All-v0", 4, seed=0, free_arm_weight=20.0, **REST)
    plain = make_vec_env("Pointing-All-v0", 4, seed=0, **REST)
    zero = torch.zeros(4, still.num_actions)
    for _ in range(5):  # a = 0 holds the rest pose: nothing to pay
        torch.testing.assert_close(still.step(zero)[1], plain.step(zero)[1])
    with pytest.raises(ValueError, match="free_arm_weight"):
        make_vec_env("Pointing-All-v0", 2, free_arm_weight=-1.0, **REST)


def test_hold_still_penalty_by_hand():
    cfg = {**REST, "random_start_fraction": 1.0}
    base = make_vec_env("Pointing-All-v0", 8, seed=2, **cfg)
    still = make_vec_env("Pointing-All-v0", 8, seed=2, hold_still_weight=2.0, **cfg)
    # the limit: the clips' fastest control step inside their hold
    limit = _clip_step_speed_limit(still, lambda frames, c: (frames >= c.phase_bounds[1]) & (frames <= c.phase_bounds[2]))
    assert still.hold_speed_limit_mps == pytest.approx(limit, rel=1e-9)
    assert 0.0 < still.hold_speed_limit_mps < 0.2 < still.wrist_speed_limit_mps  # the clips hold still
    gen = torch.Generator().manual_seed(0)
    paid = spared = 0
    gentle = lambda: torch.clamp(0.3 * torch.randn(8, base.num_actions, generator=gen), -1, 1)  # noqa: E731
    for r, r_still, v, live, t, clip in _paired_steps(base, still, 16, gentle):
        holding = (t >= still._hold[1][clip]) & (t <= still._hold[2][clip])
        excess = np.maximum(v - still.hold_speed_limit_mps, 0.0)
        expected = np.where(holding, 2.0 * (1.0 - np.exp(-(excess / 0.1) ** 2)), 0.0)  # at most the weight, 2
        np.testing.assert_allclose((r - r_still).numpy()[live], expected[live], rtol=1e-5, atol=1e-6)
        paid += int((expected[live] > 0).sum())
        spared += int((live & ~holding & (v > still.hold_speed_limit_mps)).sum())
    assert paid > 0 and spared > 0  # a moving wrist pays in the hold only


def _hold_steps(variant, steps: int = 40):
    """Step a rest-pose env and ``variant`` (the same, plus a hold charge) with the same random actions;
    yield each step's (live, holding, d, charge): which envs did not reset, which are in their clip's
    hold (clip time after the step), the pointing wrist's distance from the clip's rest wrist, and
    what the variant's r_G lost."""
    base = make_vec_env("Pointing-All-v0", 8, seed=3, **{**REST, "random_start_fraction": 1.0})
    gen = torch.Generator().manual_seed(0)
    rows = np.arange(8)
    for _ in range(steps):
        clip = variant._clip.copy()
        a = torch.clamp(0.4 * torch.randn(8, base.num_actions, generator=gen), -1, 1)
        _, r, _, _ = base.step(a)
        _, r_variant, _, _ = variant.step(a)
        live = variant._steps > 0
        t = np.where(live, variant._time, -1.0)
        holding = (t >= variant._hold[1][clip]) & (t <= variant._hold[2][clip])
        hand = variant._clip_right[clip].astype(np.int64)
        d = np.linalg.norm(variant._site_xpos[rows, variant._wrist[hand]] - variant._rest_wrist[clip], axis=1)
        yield live, holding, d, (r - r_variant).numpy()


def _clip_hold_distances(clip) -> np.ndarray:
    """The clip's pointing wrist's distance from its first frame over its hold's frames."""
    w = clip.keypoints[:, list(clip.keypoint_names).index(f"{clip.hand}_wrist")]
    return np.linalg.norm(w - w[0], axis=1)[clip.phase_bounds[1]:clip.phase_bounds[2] + 1]


def test_hold_sag_penalty_by_hand():
    sag = make_vec_env("Pointing-All-v0", 8, seed=3, **{**REST, "random_start_fraction": 1.0}, hold_sag_weight=2.0)
    falls = []
    for c in sag.library.clips:  # the limit: the clips' farthest fall back from their reach in the hold
        best = 0.0
        for d in _clip_hold_distances(c):
            best = max(best, d)
            falls.append(best - d)
    assert sag.hold_sag_limit_m == pytest.approx(max(falls), rel=1e-9)
    assert 0.0 < sag.hold_sag_limit_m < 0.05  # the clips hold their reach
    reach = np.zeros(8)
    paid = spared = 0
    for live, holding, d, charge in _hold_steps(sag):
        reach = np.where(holding, np.maximum(reach, d), reach)
        fall = np.where(holding, np.maximum(reach - d - sag.hold_sag_limit_m, 0.0), 0.0)
        expected = 2.0 * (1.0 - np.exp(-(fall / 0.05) ** 2))  # at most the weight, 2
        np.testing.assert_allclose(charge[live], expected[live], rtol=1e-5, atol=1e-6)
        paid += int((expected[live] > 1e-3).sum())
        spared += int((live & ~holding).sum())
        reach[~live] = 0.0  # a reset starts a new hold
    assert paid > 0 and spared > 0  # a falling wrist pays in the hold only


def test_hold_fall_penalty_by_hand():
    fall_env = make_vec_env("Pointing-All-v0", 8, seed=3, **{**REST, "random_start_fraction": 1.0}, hold_fall_weight=0.1)
    falls = [d[0] - d for d in map(_clip_hold_distances, fall_env.library.clips)]  # from where the hold began
    assert fall_env.hold_fall_limit_m == pytest.approx(max(f.max() for f in falls), rel=1e-9)
    assert 0.0 < fall_env.hold_fall_limit_m < 0.05  # the clips hold their reach
    start = np.full(8, np.nan)
    paid = spared = 0
    for live, holding, d, charge in _hold_steps(fall_env):
        start = np.where(holding & np.isnan(start), d, start)  # the hold's first step
        fall = np.where(holding, np.maximum(start - d - fall_env.hold_fall_limit_m, 0.0), 0.0)
        expected = 0.1 * (fall / 0.05) ** 2  # squared, unbounded: 0.1 at 5 cm beyond the clips', 0.4 at 10
        np.testing.assert_allclose(charge[live], expected[live], rtol=1e-5, atol=1e-6)
        paid += int((expected[live] > 1e-3).sum())
        spared += int((live & ~holding).sum())
        start[~live] = np.nan  # a reset starts a new hold
    assert paid > 0 and spared > 0  # a falling wrist pays in the hold only
