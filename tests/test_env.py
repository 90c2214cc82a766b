"""The pointing VecEnv: invariants over every registered task, and the parts checked by hand."""

import math

import mujoco
import numpy as np
import pytest
import torch

import pointing_task
import pointing_task.gym_env  # noqa: F401  (registers the tasks with gymnasium)
from motions.features import amp_frame_features
from pointing_task import kernels
from pointing_task.config import TargetError, WORKSPACE, PointingEnvCfg, validate_targets
from pointing_task.env import PointingVecEnv
from pointing_task.registry import TaskError, list_tasks, make_env_cfg, make_vec_env
from pointing_task.rewards import R_PT_MAX, pointing_reward

N = 6


def _rollout(env, steps, seed):
    gen = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(steps):
        a = 0.3 * torch.randn(env.num_envs, env.num_actions, generator=gen)
        obs, rew, dones, extras = env.step(a)
        out.append((obs, rew, dones, extras))
    return out


@pytest.mark.parametrize("task_id", list_tasks())
def test_task_invariants(task_id):
    env = make_vec_env(task_id, N, seed=11, nthread=1)
    first = env.get_observations()
    assert first["policy"].shape == (N, env.num_policy_obs) and first["critic"].shape == (N, env.num_critic_obs)
    assert first["amp"].shape == (N, env.amp_dim)
    clips_seen = set(env._clip.tolist())
    steps = _rollout(env, 40, seed=3)
    for obs, rew, dones, extras in steps:
        for group in ("policy", "critic", "amp"):
            assert torch.isfinite(obs[group]).all(), group
        assert rew.shape == (N,) and torch.all(rew >= 0) and torch.all(rew <= R_PT_MAX + 1e-6)
        assert extras["amp_obs"].shape == (N, 2 * env.amp_dim) and torch.isfinite(extras["amp_obs"]).all()
        assert extras["time_outs"].dtype == torch.bool and torch.all(~extras["time_outs"] | dones)
        assert torch.all((extras["amp_phase"] >= 0) & (extras["amp_phase"] <= 1))
    # targets stay within the 20 cm cube around the clip target, inside the workspace
    offset = env.targets - env.library.targets[env._clip]
    assert np.all(np.abs(offset) <= 0.1 + 1e-12)
    # determinism under a seed, and different seeds give different resets
    again = make_vec_env(task_id, N, seed=11, nthread=1)
    torch.testing.assert_close(again.get_observations()["policy"], first["policy"], rtol=0, atol=0)
    rerun = _rollout(again, 40, seed=3)
    torch.testing.assert_close(rerun[-1][0]["critic"], steps[-1][0]["critic"], rtol=0, atol=0)
    other = make_vec_env(task_id, N, seed=12, nthread=1)
    assert not torch.equal(other.get_observations()["policy"], first["policy"])
    clips_seen |= set(env._clip.tolist())
    assert len(clips_seen) > 1 or env.library.num_clips == 1  # resets draw varying clips


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
@pytest.mark.parametrize("task_id", list_tasks())
def test_gymnasium_task_passes_check_env(task_id):
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    check_env(gymnasium.make(task_id).unwrapped, skip_render_check=True)


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
def test_gymnasium_full_body_and_render():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    check_env(gymnasium.make("Pointing-K3-Cluster0-v0", embodiment="full_body").unwrapped, skip_render_check=True)
    env = gymnasium.make("Pointing-All-v0", render_mode="rgb_array", embodiment="full_body")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.std() > 10  # the character on the floor, not a blank
    env.close()


def test_gymnasium_rollout_with_random_actions():
    import gymnasium

    env = gymnasium.make("Pointing-Cluster0-v0")
    env.action_space.seed(0)
    obs, info = env.reset(seed=5)
    episodes, total, steps = 0, 0.0, 0
    while episodes < 2:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and 0.0 <= reward <= R_PT_MAX
        total += reward
        steps += 1
        if terminated or truncated:
            episodes += 1
            obs, info = env.reset()
    assert steps > 100 and total > 0
    # a given target (evaluation) is honoured, without offset
    obs, info = env.reset(options={"target": [2.0, -0.5, 1.4]})
    np.testing.assert_allclose(info["target"], [2.0, -0.5, 1.4])


def test_reward_is_r_pt_of_the_clip_hand_and_gated_to_the_hold():
    env = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="none", nthread=1)
    hold = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="hold", nthread=1)
    a = torch.zeros(8, env.num_actions)
    for _ in range(60):
        tr_env_clip = env._clip.copy()
        _, r, _, _ = env.step(a)
        _, r_hold, _, _ = hold.step(a)
        data = [env._batch.get_data(i) for i in range(8)]
        for i, d in enumerate(data):
            hand = env.library.hands[tr_env_clip[i]]
            m = env.model
            elbow = d.site_xpos[m.site(f"{hand}_elbow").id]
            wrist = d.site_xpos[m.site(f"{hand}_wrist").id]
            if env._steps[i] > 0:  # not reset in this step: the state is the one rewarded
                assert r[i].item() == pytest.approx(float(pointing_reward(elbow, wrist, env.targets[i])), abs=1e-6)
        _, start, end = hold._hold
        inside = (hold._time >= start[hold._clip]) & (hold._time <= end[hold._clip])
        outside = ~inside & (hold._steps > 0)
        assert torch.all(r_hold[torch.from_numpy(outside)] == 0)


def test_ramp_gate_weights_r_pt_over_the_raise():
    # weight by hand for a clip with raise 1.0 s, hold 2.0–3.0 s: t = 0.5 → 0, 1.5 → 0.5, 2.5 → 1, 3.5 → 0
    for t, w in ((0.5, 0.0), (1.5, 0.5), (2.0, 1.0), (2.5, 1.0), (3.5, 0.0)):
        assert kernels.goal_weight(2, t, 1.0, 2.0, 3.0) == pytest.approx(w)
        assert kernels.goal_weight(1, t, 1.0, 2.0, 3.0) == (1.0 if 2.0 <= t <= 3.0 else 0.0)
        assert kernels.goal_weight(0, t, 1.0, 2.0, 3.0) == 1.0
    free = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="none", nthread=1)
    ramp = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", nthread=1)
    a = torch.zeros(8, free.num_actions)
    for _ in range(60):
        _, r, _, _ = free.step(a)
        _, r_ramp, _, _ = ramp.step(a)
        rise, start, end = ramp._hold
        c = ramp._clip
        weight = np.clip((ramp._time - rise[c]) / (start[c] - rise[c]), 0.0, 1.0) * (ramp._time <= end[c])
        keep = torch.from_numpy(ramp._steps > 0)
        assert torch.allclose(r_ramp[keep], (r * torch.from_numpy(weight).float())[keep], atol=1e-6)


def test_episode_length_reference_init_and_time_outs():
    cfg = make_env_cfg("Pointing-Cluster5-v0", random_start_fraction=0.0, seed=2, nthread=1)
    env = PointingVecEnv(cfg, 4)
    lib = env.library
    # reference state initialisation: the sim starts in the clip's pose at t = 0, AMP features match
    expected = amp_frame_features(lib.state(env._clip, np.zeros(4)))
    np.testing.assert_allclose(env.get_observations()["amp"].numpy(), expected, atol=2e-4)
    limit = np.ceil((lib.clip_duration[env._clip] + cfg.episode_margin_s) / env.step_dt - 1e-9).astype(int)
    a = torch.zeros(4, env.num_actions)
    dones_at = {}
    for t in range(1, env.max_episode_length + 2):
        _, _, dones, extras = env.step(a)
        for i in np.flatnonzero(dones.numpy()):
            dones_at.setdefault(int(i), (t, bool(extras["time_outs"][i])))
    for i in range(4):
        assert dones_at[i] == (limit[i], True)  # upper body: only time-outs


def test_phase_input_switch_and_layout():
    with_phase = make_vec_env("Pointing-All-v0", 2, nthread=1)
    without = make_vec_env("Pointing-All-v0", 2, phase_input=False, nthread=1)
    assert with_phase.num_policy_obs == without.num_policy_obs + 1
    assert [n for n, _ in with_phase.observation_layout][-1] == "phase"
    phase = with_phase.get_observations()["policy"][:, -1]
    np.testing.assert_allclose(phase.numpy(), with_phase._phase(), atol=1e-6)
    # the critic always sees the phase, even without policy phase input
    assert without.get_observations()["critic"].shape[1] == without.num_policy_obs + 3


def test_segment_phase_reaches_the_policy_and_the_discriminator():
    """With ``segment_phase`` the policy's phase, the critic's, the discriminator's (``amp_phase``)
    and the expert pairs' all come from ``MotionLibrary.phase``: each clip's hold ends at one phase."""
    env = make_vec_env("Pointing-All-v0", 2, segment_phase=True, nthread=1)
    lib = env.library
    clips = np.array([0, 1])
    hold_end = lib.phase_knots[clips, 3]
    env.reset_to(lib.targets[clips], clip_ids=clips, start_time=0.0)
    steps = int(np.ceil(hold_end.max() / env.step_dt))
    for _ in range(steps):
        prev = env.get_observations()["policy"][:, -1].numpy().copy()
        _, _, _, extras = env.step(torch.zeros(2, env.num_actions))
        np.testing.assert_allclose(extras["amp_phase"].numpy(), prev, atol=1e-6)
    phase = env.get_observations()["policy"][:, -1].numpy()
    np.testing.assert_allclose(phase, lib.phase(clips, env._time[:2]), atol=1e-6)
    assert np.all(phase >= lib.phase_canon[3] - 1e-6)  # both clips are past their hold's end
    _, expert_phase = env.sample_expert_amp(256)
    plain = make_vec_env("Pointing-All-v0", 2, nthread=1).library
    assert not np.allclose(lib.phase(clips, hold_end), plain.phase(clips, hold_end))
    assert np.allclose(lib.phase(clips, hold_end), lib.phase_canon[3])
    assert torch.all((expert_phase >= 0) & (expert_phase <= 1))


def test_sensor_observations_match_hand_computation():
    env = make_vec_env("Pointing-All-v0", 3, embodiment="full_body", seed=4, nthread=1)
    _rollout(env, 5, seed=0)
    obs = env.get_observations()["policy"].numpy()
    layout = dict(env.observation_layout)
    names = [n for n, _ in env.observation_layout]
    start = {n: sum(layout[m] for m in names[:names.index(n)]) for n in names}
    m = env.model
    for i in range(3):
        d = env._batch.get_data(i)
        pelvis, hand = m.body("pelvis").id, m.body("right_hand").id
        rot = d.xmat[pelvis].reshape(3, 3)
        b = list(env.model.body(j).name for j in range(m.nbody)).index("right_hand") - pelvis - 1
        pos = obs[i, start["body_pos"] + 3 * b: start["body_pos"] + 3 * b + 3]
        np.testing.assert_allclose(pos, rot.T @ (d.xpos[hand] - d.xpos[pelvis]), atol=1e-5)
        np.testing.assert_allclose(obs[i, start["root_up"]:start["root_up"] + 3], rot[2], atol=1e-6)
        np.testing.assert_allclose(obs[i, 0], d.qpos[2], atol=1e-6)
        np.testing.assert_allclose(obs[i, start["target"]:start["target"] + 3],
                                   rot.T @ (env.targets[i] - d.xpos[pelvis]), atol=1e-5)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, pelvis, vel, 1)  # local frame
        np.testing.assert_allclose(obs[i, start["root_lin_vel"]:start["root_lin_vel"] + 3], vel[3:], atol=1e-5)
        # aim: the clip hand's forearm and wrist→target directions, root frame
        side = "right" if env._clip_right[env._clip[i]] else "left"
        elbow, wrist = d.site_xpos[m.site(f"{side}_elbow").id], d.site_xpos[m.site(f"{side}_wrist").id]
        unit = lambda v: v / np.linalg.norm(v)  # noqa: E731
        np.testing.assert_allclose(obs[i, start["aim"]:start["aim"] + 3], rot.T @ unit(wrist - elbow), atol=1e-5)
        np.testing.assert_allclose(obs[i, start["aim"] + 3:start["aim"] + 6], rot.T @ unit(env.targets[i] - wrist),
                                   atol=1e-5)


def test_aim_input_switch():
    on = make_vec_env("Pointing-All-v0", 2, nthread=1)
    off = make_vec_env("Pointing-All-v0", 2, aim_input=False, nthread=1)
    assert on.num_policy_obs == off.num_policy_obs + 6 and "aim" not in dict(off.observation_layout)
    names = [n for n, _ in on.observation_layout]
    aim = sum(size for _, size in on.observation_layout[:names.index("aim")])
    a, b = on.get_observations()["policy"].numpy(), off.get_observations()["policy"].numpy()
    np.testing.assert_array_equal(np.delete(a, np.arange(aim, aim + 6), axis=1), b)  # the rest is unchanged
    np.testing.assert_allclose(np.linalg.norm(a[:, aim:aim + 6].reshape(2, 2, 3), axis=2), 1.0, atol=1e-6)


def test_blow_up_resets_that_env_only_and_is_counted():
    env = make_vec_env("Pointing-All-v0", 4, seed=1, nthread=1)
    a = torch.zeros(4, env.num_actions)
    env.step(a)
    env._qvel[2, 5] = np.nan
    env._qvel[1, 3] = 1e6  # huge, not NaN
    before = env._steps.copy()
    obs, rew, dones, extras = env.step(a)
    assert dones.tolist() == [False, True, True, False]
    assert not extras["time_outs"][1] and not extras["time_outs"][2]  # terminal, not a time-out
    assert extras["log"]["/env/blowups"] == 2 and env.counts["blowups"] == 2
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(extras["amp_obs"]).all()
    assert rew[1] == 0 and rew[2] == 0
    assert env._steps[1] == 0 and env._steps[0] == before[0] + 1
    for _ in range(5):  # training goes on
        obs, rew, dones, extras = env.step(a)
        assert torch.isfinite(obs["policy"]).all()


def test_full_body_falls_terminate():
    env = make_vec_env("Pointing-All-v0", 4, embodiment="full_body", seed=0, nthread=1)
    env._qpos[0, 2] = 0.3  # lying on the floor: pelvis low, body horizontal
    env._qpos[0, 3:7] = [math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0]
    _, _, dones, extras = env.step(torch.zeros(4, env.num_actions))
    assert dones[0] and not extras["time_outs"][0] and extras["log"]["/env/falls"] >= 1
    assert extras["log"]["/env/blowups"] == 0


def test_targets_are_validated():
    lo, hi = WORKSPACE["radius_m"]
    validate_targets(np.array([[2.0, 0.0, 1.5]]))
    for bad in ([np.nan, 0, 1], [hi + 1, 0, 1.0], [2.0, 0, -0.5], [-2.0, 0.1, 1.0]):
        with pytest.raises(TargetError):
            validate_targets(np.array([bad], dtype=float))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the error
        with pytest.raises(TargetError, match=r"\[1e\+308, 0.6, 1.7\] is outside the workspace: a coordinate beyond 1 km"):
            validate_targets(np.array([[1e308, 0.6, 1.7]]))
    env = make_vec_env("Pointing-All-v0", 2, nthread=1)
    with pytest.raises(TargetError, match="not finite"):
        env.reset_to(np.array([[2.0, 0.0, 1.0], [np.nan, 0.0, 1.0]]))
    env.reset_to(np.array([[2.0, 0.0, 1.0], [1.5, 1.0, 2.0]]))
    np.testing.assert_allclose(env.targets, [[2.0, 0.0, 1.0], [1.5, 1.0, 2.0]])


def test_registry_and_overrides():
    ids = list_tasks()
    assert ids[0] == "Pointing-All-v0" and "Pointing-K8-Cluster7-v0" in ids and "Pointing-K3-Cluster2-v0" in ids
    with pytest.raises(TaskError, match="unknown task"):
        make_env_cfg("Pointing-Nope-v0")
    with pytest.raises(TaskError, match="unknown override 'embodyment'"):
        make_env_cfg("Pointing-All-v0", embodyment="full_body")
    with pytest.raises(ValueError, match="goal_gate"):
        make_env_cfg("Pointing-All-v0", goal_gate="sometimes")
    with pytest.raises(ValueError, match="amp_steps"):
        make_env_cfg("Pointing-All-v0", amp_steps=1)
    with pytest.raises(TaskError, match="already registered"):
        from pointing_task.registry import TaskSpec, register_task
        register_task(TaskSpec("Pointing-All-v0", "dup", PointingEnvCfg))
    assert pointing_task.build_model("full_body").nu == 30
    assert make_env_cfg("Pointing-K8-Cluster2-v0").cluster == 2


def test_expert_samples_come_from_the_task_clips():
    env = make_vec_env("Pointing-Cluster2-v0", 2, nthread=1)
    pairs, phase = env.sample_expert_amp(64)
    assert pairs.shape == (64, 2 * env.amp_dim) and phase.shape == (64,)
    assert env.library.num_clips == 4 and math.isclose(env.step_dt, 1 / 30)


def test_stock_rsl_rl_runner_trains_on_the_env(tmp_path):
    from rsl_rl.runners import OnPolicyRunner

    env = make_vec_env("Pointing-Cluster2-v0", 16, seed=0, nthread=1)
    cfg = {"num_steps_per_env": 8, "save_interval": 10, "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
           "algorithm": {"class_name": "PPO", "num_learning_epochs": 1, "num_mini_batches": 2},
           "actor": {"class_name": "MLPModel", "hidden_dims": [32, 32], "obs_normalization": True,
                     "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3}},
           "critic": {"class_name": "MLPModel", "hidden_dims": [32, 32], "obs_normalization": True}}
    runner = OnPolicyRunner(env, cfg, log_dir=str(tmp_path), device="cpu")
    runner.learn(3, init_at_random_ep_len=True)
    assert (tmp_path / "model_2.pt").is_file()
    assert int(env.episode_length_buf.max()) <= env.max_episode_length  # adopted, then advanced
    policy = runner.get_inference_policy()
    with torch.inference_mode():
        assert policy(env.get_observations()).shape == (16, env.num_actions)


def test_amp_pairs_are_taken_before_the_reset():
    env = make_vec_env("Pointing-Cluster5-v0", 4, random_start_fraction=1.0, seed=3, nthread=1)
    f = env.amp_dim
    prev = env.get_observations()["amp"]
    saw_done = False
    for _ in range(env.max_episode_length + 1):
        obs, _, dones, extras = env.step(torch.zeros(4, env.num_actions))
        pair = extras["amp_obs"]
        torch.testing.assert_close(pair[:, :f], prev, rtol=0, atol=0)  # s_t = the last observation
        live = ~dones
        torch.testing.assert_close(pair[live, f:], obs["amp"][live], rtol=0, atol=0)
        if dones.any():  # a done env's s_t+1 is the end of its episode, not the new start
            saw_done = True
            assert not torch.allclose(pair[dones, f:], obs["amp"][dones])
        prev = obs["amp"]
    assert saw_done


def test_amp_windows_hold_the_last_frames_and_start_from_the_clip():
    k = 4
    env = make_vec_env("Pointing-Cluster5-v0", 4, random_start_fraction=1.0, seed=3, nthread=1, amp_steps=k)
    f, dt = env.amp_dim, env.step_dt
    # at a reset the frames before s_0 are the clip's own, one control step apart (not copies of s_0)
    before = env.library.window_features(env.clip_ids, env._time - (k - 2) * dt, dt, k - 2)
    seen = [env.get_observations()["amp"]]
    saw_done = False
    for step in range(env.max_episode_length + 1):
        obs, _, dones, extras = env.step(torch.zeros(4, env.num_actions))
        window = extras["amp_obs"]
        assert window.shape == (4, k * f)
        torch.testing.assert_close(window[:, -2 * f:-f], seen[-1], rtol=0, atol=0)  # s_t
        if step == 0:
            torch.testing.assert_close(window[:, :(k - 2) * f], torch.from_numpy(before), rtol=0, atol=0)
        if step >= k - 2:
            fresh = torch.from_numpy(env._steps <= k - 2)  # rows whose window reaches back past a reset
            for j in range(k - 2):
                old = seen[-(k - 1) + j]
                assert torch.equal(window[~fresh & ~dones, j * f:(j + 1) * f], old[~fresh & ~dones])
        if dones.any():  # the reset rows' next windows start from their new clip
            saw_done = True
            rows = np.flatnonzero(dones.numpy())
            hist = env.library.window_features(env.clip_ids[rows], env._time[rows] - (k - 2) * dt, dt, k - 2)
            np.testing.assert_array_equal(env._amp_hist[rows].reshape(len(rows), -1), hist)
        seen.append(obs["amp"])
    assert saw_done
    expert, phase = env.sample_expert_amp(32)
    assert expert.shape == (32, k * f) and phase.shape == (32,)


@pytest.mark.parametrize("discriminator", ["mlp", "pfnn"])
def test_ampppo_runs_on_the_pointing_env(discriminator):
    from rsl_rl.runners import OnPolicyRunner

    env = make_vec_env("Pointing-Cluster2-v0", 8, seed=0, nthread=1)
    cfg = {"num_steps_per_env": 8, "save_interval": 10, "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
           "algorithm": {"class_name": "rsl_amp:AMPPPO", "num_learning_epochs": 1, "num_mini_batches": 2,
                         "amp_cfg": {"discriminator": discriminator, "hidden_dims": [32, 32], "batch_size": 64,
                                     "replay_size": 256, "disc_steps": 1}},
           "actor": {"class_name": "MLPModel", "hidden_dims": [32], "obs_normalization": True,
                     "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3}},
           "critic": {"class_name": "MLPModel", "hidden_dims": [32], "obs_normalization": True}}
    runner = OnPolicyRunner(env, cfg, log_dir=None, device="cpu")
    assert runner.alg.amp_cfg.amp_dim == env.amp_dim
    runner.learn(2)
    assert runner.alg.replay.size == 128 and torch.isfinite(runner.alg.replay.pairs[:128]).all()


def clip_hand_wrists(env) -> np.ndarray:
    """(N, 3) world position of each env's clip-hand wrist, read from MuJoCo's data."""
    return np.array([env._batch.get_data(i).site_xpos[env.model.site(f"{env.library.hands[env._clip[i]]}_wrist").id]
                     for i in range(env.num_envs)])


def pointing_reward_of_clip_hand(env) -> np.ndarray:
    """(N,) r_pt of each env's clip hand in its current state, from MuJoCo's data."""
    out = []
    for i in range(env.num_envs):
        d, hand = env._batch.get_data(i), env.library.hands[env._clip[i]]
        out.append(float(pointing_reward(d.site_xpos[env.model.site(f"{hand}_elbow").id],
                                         d.site_xpos[env.model.site(f"{hand}_wrist").id], env.targets[i])))
    return np.array(out)


def rest_reward_by_hand(env, sigma: float, scale: np.ndarray | float = 1.0) -> np.ndarray:
    """(N,) the rest reward of this step computed by hand: the weight from the hold's end (0) to the
    clip's rest (1), times ``scale``, times R_PT_MAX·exp(−(d/σ)²) of the clip-hand wrist's distance to rest."""
    c, t = env._clip, env._time
    _, _, end = env._hold
    w = np.clip((t - end[c]) / (env._rest_end[c] - end[c]), 0.0, 1.0) * scale
    d2 = ((clip_hand_wrists(env) - env._rest_wrist[c]) ** 2).sum(axis=1)
    return w * R_PT_MAX * np.exp(-d2 / sigma ** 2)


def test_rest_reward_after_the_hold_by_hand():
    # rest weight by hand: hold ends 3.0 s, clip rests at 4.0 s: t = 2.5 → 0, 3.5 → 0.5, 4.5 → 1
    for t, w in ((2.5, 0.0), (3.5, 0.5), (4.5, 1.0)):
        assert kernels.rest_weight(t, 3.0, 4.0) == pytest.approx(w)
    plain = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", nthread=1)
    rest = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", rest_sigma_m=0.1, nthread=1)
    a = torch.zeros(8, plain.num_actions)
    seen = 0
    for _ in range(150):
        _, r, _, _ = plain.step(a)
        _, r_rest, _, _ = rest.step(a)
        expected = rest_reward_by_hand(rest, 0.1)
        keep = rest._steps > 0
        np.testing.assert_allclose((r_rest - r).numpy()[keep], expected[keep], atol=1e-5)
        seen += int((expected[keep] > 0).sum())
    assert seen > 0  # some steps were after a hold


def test_rest_after_point_pays_as_much_as_the_hold_pointed():
    cfg = dict(goal_gate="ramp", rest_sigma_m=0.1, random_start_fraction=0.0, nthread=1)
    plain = make_vec_env("Pointing-All-v0", 8, seed=0, goal_gate="ramp", random_start_fraction=0.0, nthread=1)
    rest = make_vec_env("Pointing-All-v0", 8, seed=0, rest_after_point=True, **cfg)
    gen = torch.Generator().manual_seed(4)
    best = np.zeros(8)  # by hand: the best r_pt of the hold so far (in the hold, the ramp's r_G is r_pt)
    start_r = pointing_reward_of_clip_hand(rest)  # r_pt of each episode's start pose
    checked = never_raised = 0
    for _ in range(150):
        a = 0.5 * torch.randn(8, plain.num_actions, generator=gen)
        a[:4] = 0.0  # half the arms hang still (they never point), half move at random
        _, r, _, _ = plain.step(a)
        _, r_rest, _, _ = rest.step(a)
        c, t = rest._clip, rest._time
        _, start, end = rest._hold
        keep = rest._steps > 0  # (an env reset in this step starts afresh: its reward was its old episode's)
        in_hold = (t >= start[c]) & (t <= end[c])
        best = np.where(keep, np.where(in_hold, np.maximum(best, r.numpy()), best), rest._hold_best)
        np.testing.assert_allclose(rest._hold_best, best, atol=1e-6)
        # how much better than the start pose the hold pointed, in [0, 1]
        gain = np.clip((best - start_r) / (R_PT_MAX - start_r), 0.0, 1.0)
        expected = rest_reward_by_hand(rest, 0.1, gain)
        np.testing.assert_allclose((r_rest - r).numpy()[keep], expected[keep], atol=1e-5)
        checked += int((expected[keep] > 0).sum())
        never_raised += int((keep & (gain == 0) & (t > end[c])).sum())
        start_r = np.where(keep, start_r, pointing_reward_of_clip_hand(rest))  # the new episodes' start poses
    assert checked > 0 and never_raised > 0  # a hold no better than the start pays no rest reward


def test_rest_before_raise_pays_the_rest_reward_until_the_clip_raises():
    cfg = dict(goal_gate="latch", rest_sigma_m=0.1, random_start_fraction=0.0, nthread=1)
    plain = make_vec_env("Pointing-All-v0", 8, seed=0, **cfg)
    early = make_vec_env("Pointing-All-v0", 8, seed=0, rest_before_raise=True, **cfg)
    gen = torch.Generator().manual_seed(5)
    checked = 0
    for _ in range(40):
        a = 0.3 * torch.randn(8, plain.num_actions, generator=gen)
        a[:4] = 0.0  # half hold the rest pose (full rest reward), half move away from it
        _, r, _, _ = plain.step(a)
        _, r_early, _, _ = early.step(a)
        c, t = early._clip, early._time
        raise_start = early._hold[0][c]
        keep = early._steps > 0
        # by hand: before the raise, R_PT_MAX·exp(−(d/σ)²) of the wrist's distance to the clip's rest, weight 1
        d2 = ((clip_hand_wrists(early) - early._rest_wrist[c]) ** 2).sum(axis=1)
        expected = np.where(t < raise_start, R_PT_MAX * np.exp(-d2 / 0.1 ** 2), 0.0)
        np.testing.assert_allclose((r_early - r).numpy()[keep], expected[keep], atol=1e-5)
        checked += int((keep & (t < raise_start)).sum())
    assert checked > 0
    still = (t < raise_start)[:4]
    if still.any():  # an arm held at rest earns nearly all of it
        assert np.all(expected[:4][still] > 0.9 * R_PT_MAX)


def test_lead_in_penalty_is_zero_at_rest_and_bounded_before_the_raise():
    cfg = dict(goal_gate="latch", random_start_fraction=0.0, nthread=1)
    plain = make_vec_env("Pointing-All-v0", 8, seed=0, **cfg)
    lead = make_vec_env("Pointing-All-v0", 8, seed=0, lead_in_sigma_m=0.05, **cfg)
    gen = torch.Generator().manual_seed(7)
    before = after = 0
    for _ in range(45):
        a = 0.3 * torch.randn(8, plain.num_actions, generator=gen)
        a[:4] = torch.from_numpy(lead._action_prev[:4].astype(np.float32))  # hold the start pose
        _, r, _, _ = plain.step(a)
        _, r_lead, _, _ = lead.step(a)
        c, t = lead._clip, lead._time
        keep = lead._steps > 0
        d2 = ((clip_hand_wrists(lead) - lead._rest_wrist[c]) ** 2).sum(axis=1)
        early = t < lead._hold[0][c]
        # by hand: −R_PT_MAX·(1 − exp(−(d/σ)²)) before the clip raises, nothing after
        expected = np.where(early, -R_PT_MAX * (1.0 - np.exp(-d2 / 0.05 ** 2)), 0.0)
        diff = (r_lead - r).numpy()
        np.testing.assert_allclose(diff[keep], expected[keep], atol=1e-5)
        assert np.all(diff >= -R_PT_MAX - 1e-6)
        before += int((keep & early).sum())
        after += int((keep & ~early).sum())
        if (keep & early)[:4].any():  # the held start pose pays (almost) nothing
            assert np.all(diff[:4][(keep & early)[:4]] > -0.02)
    assert before > 0 and after > 0


REFERENCE_CONFIGS = [  # env options the plain-Python r_G (pointing_task.rewards.goal_reward) is checked under
    dict(goal_gate="latch", rest_sigma_m=0.25, rest_after_point=True, action_rate_weight=0.05, action_offset="rest",
         random_start_fraction=0.5),
    dict(goal_gate="none", aim_sigma_deg=5.0, random_start_fraction=0.5),
    dict(goal_gate="ramp", rest_sigma_m=0.1, rest_before_raise=True, random_start_fraction=0.0),
    dict(goal_gate="latch", rest_sigma_m=0.25, rest_after_point=True, lead_in_sigma_m=0.05, random_start_fraction=0.3),
    dict(goal_gate="cap_latch", rest_sigma_m=0.25, rest_after_point=True, action_rate_weight=0.05,
         action_offset="rest", trim_lead_in=True, random_start_fraction=0.5),
    dict(goal_gate="hold_latch", rest_sigma_m=0.25, rest_after_point=True, random_start_fraction=0.3),
    dict(goal_gate="cap_latch", rest_sigma_m=0.25, rest_after_point=True, rest_progress=True, trim_lead_in=True,
         random_start_fraction=0.7),
    dict(goal_gate="cap_latch", rest_sigma_m=0.25, rest_after_raise=True, rest_progress=True, trim_lead_in=True,
         random_start_fraction=0.7),
    dict(goal_gate="cap_latch", rest_sigma_m=0.25, rest_after_point=True, rest_progress=True, rest_settle_sigma_m=0.1,
         trim_lead_in=True, random_start_fraction=0.9),
    dict(goal_gate="cap_latch", rest_sigma_m=0.25, rest_after_point=True, rest_progress=True, pace_by_clip=True,
         trim_lead_in=True, random_start_fraction=0.5),
    dict(goal_gate="cap_latch", aim_sigma_deg=20.0, aim_in_hold=True, trim_lead_in=True, random_start_fraction=0.5),
    dict(goal_gate="cap_latch", rest_sigma_m=0.25, rest_after_point=True, rest_progress=True, rest_progress_own=True,
         trim_lead_in=True, random_start_fraction=0.7),
]


@pytest.mark.parametrize("options", REFERENCE_CONFIGS,
                         ids=["latch_rest_rate", "none_aim", "ramp_rest_before", "latch_lead_in", "cap_latch_trimmed", "hold_latch",
                              "rest_progress", "rest_after_raise", "rest_settle", "paced", "aim_in_hold",
                              "rest_progress_own"])
def test_kernel_reward_equals_the_plain_python_reference(options):
    from motions.reward import pointing_angle
    from pointing_task.rewards import ClipTiming, goal_reward, hold_raise, retract_own

    env = make_vec_env("Pointing-All-v0", 8, seed=3, nthread=1, **options)
    cfg = env.cfg
    gen = torch.Generator().manual_seed(6)
    start_r = pointing_reward_of_clip_hand(env)
    compared = paid = 0  # paid: steps that reach the option's own branch
    for _ in range(120):
        hold_best_before, hold_raise_before, own_before = env._hold_best.copy(), env._hold_raise.copy(), env._retract_own.copy()
        a = 0.4 * torch.randn(8, env.num_actions, generator=gen)
        a[:3] = 0.0
        _, r, _, _ = env.step(a)
        keep = env._steps > 0  # an env reset in this step starts afresh
        wrists = clip_hand_wrists(env)
        for i in np.flatnonzero(keep):
            c, hand = env._clip[i], env.library.hands[env._clip[i]]
            d = env._batch.get_data(i)
            angle = float(pointing_angle(d.site_xpos[env.model.site(f"{hand}_elbow").id], wrists[i], env.targets[i]))
            timing = ClipTiming(env._hold[0][c], env._hold[1][c], env._hold[2][c], env._rest_end[c])
            to_rest = float(np.linalg.norm(wrists[i] - env._rest_wrist[c]))
            raised = hold_raise(float(hold_raise_before[i]), float(env._time[i]), timing, to_rest)
            own = retract_own(float(own_before[i]), float(env._time[i]), timing, to_rest) if cfg.rest_progress_own else np.nan
            d0 = own if cfg.rest_progress_own and not np.isnan(own) else float(env._retract_from[c])
            expected, best = goal_reward(
                angle, float(env._time[i]), timing, gate=cfg.goal_gate, hold_best=float(hold_best_before[i]),
                start_r_pt=float(start_r[i]), wrist_to_rest_m=to_rest,
                rest_sigma_m=cfg.rest_sigma_m, rest_after_point=cfg.rest_after_point,
                rest_before_raise=cfg.rest_before_raise, rest_progress=cfg.rest_progress,
                retract_from_m=d0, lead_in_sigma_m=cfg.lead_in_sigma_m,
                rest_after_raise=cfg.rest_after_raise, hold_raise_m=raised, rest_settle_sigma_m=cfg.rest_settle_sigma_m,
                aim_sigma_deg=cfg.aim_sigma_deg, aim_in_hold=cfg.aim_in_hold,
                action_rate=float(env._action_rate[i]), action_rate_weight=cfg.action_rate_weight,
                ramp_t=paced_by_hand(env, c, float(env._time[i])) if cfg.pace_by_clip else None)
            assert float(r[i]) == pytest.approx(expected, abs=1e-5)
            assert env._hold_best[i] == pytest.approx(best, abs=1e-9)
            if cfg.rest_after_raise:
                assert env._hold_raise[i] == pytest.approx(raised, abs=1e-9)
                paid += bool(env._time[i] > env._hold[2][c])  # where the gain is paid (partial ones: test_reward)
            if cfg.rest_settle_sigma_m > 0:
                paid += bool(env._time[i] >= env._rest_end[c])
            if cfg.rest_progress_own:
                assert np.isnan(own) == np.isnan(env._retract_own[i]) and (np.isnan(own) or env._retract_own[i] == pytest.approx(own))
                paid += bool(not np.isnan(own) and abs(own - env._retract_from[c]) > 0.02)  # its d₀ is not the clip's
            compared += 1
        start_r = np.where(keep, start_r, pointing_reward_of_clip_hand(env))
    assert compared > 500
    if cfg.rest_after_raise or cfg.rest_settle_sigma_m > 0 or cfg.rest_progress_own:
        assert paid > 20


def paced_by_hand(env, c: int, t: float) -> float:
    """``pace_by_clip``'s clock: the env's table of clip ``c`` interpolated at ``t`` (its own time past the clip)."""
    n = env.library.clip_frames[c]
    f = t * env.library.clip_fps[c]
    return t if f >= n - 1 else float(np.interp(f, np.arange(n), env._pace[c, :n]))


def test_pace_table_is_each_clips_share_of_the_way_by_hand():
    env = make_vec_env("Pointing-K8-Cluster3-v0", 2, nthread=1, pace_by_clip=True, trim_lead_in=True)
    for c, clip in enumerate(env.library.clips):
        w = clip.keypoints[:, list(clip.keypoint_names).index(f"{clip.hand}_wrist")]
        d = [float(np.linalg.norm(x - w[0])) for x in w]
        rs, hs, he, re = (int(b) for b in clip.phase_bounds)
        fps, table = clip.fps, env._pace[c]
        assert table[clip.num_frames:].tolist() == [-1.0] * (table.shape[0] - clip.num_frames)
        for f in (0, rs, hs, (hs + he) // 2, he, re, clip.num_frames - 1):  # the knots and the rest: the frame's time
            assert table[f] == pytest.approx(f / fps, abs=1e-9)
        for f in range(rs, hs + 1):  # the raise: the share of the farthest distance so far
            share = (max(d[rs:f + 1]) - d[rs]) / (max(d[rs:hs + 1]) - d[rs])
            assert table[f] == pytest.approx((rs + share * (hs - rs)) / fps, abs=1e-9)
        for f in range(he, re + 1):  # the retraction: the share of the closest approach to rest so far
            share = (d[he] - min(d[he:f + 1])) / (d[he] - min(d[he:re + 1]))
            assert table[f] == pytest.approx((he + share * (re - he)) / fps, abs=1e-9)
        mid = (rs + hs) // 2  # the clips' strokes start slowly: at mid-raise the clip is past half its way
        assert table[mid] > mid / fps
    off = make_vec_env("Pointing-K8-Cluster3-v0", 2, nthread=1)
    assert off._pace.shape[1] == 0 and kernels.paced_time(off._pace, off.library.clip_fps, 0, 0.7) == 0.7


def test_read_only_accessors_match_the_simulation():
    env = make_vec_env("Pointing-Cluster2-v0", 3, seed=0, nthread=1)
    env.reset()
    assert env.episode_steps.shape == (3,) and (env.episode_steps > 0).all()
    assert env.clip_hands == [env.library.hands[c] for c in env.clip_ids]
    d = env.sim_data(1)
    np.testing.assert_allclose(env.site_positions[1], d.site_xpos, atol=1e-12)
    np.testing.assert_allclose(env.qpos[1], d.qpos, atol=1e-12)
    steps = env.episode_steps
    steps[:] = 0  # copies: the env's own state is untouched
    assert (env.episode_steps > 0).all()


def test_a_trimmed_lead_in_starts_every_clock_shortly_before_the_raise():
    from pointing_task.evaluation.policy import rollout_motions

    cfg = dict(goal_gate="latch", random_start_fraction=0.0, nthread=1)
    whole = make_vec_env("Pointing-All-v0", 4, seed=0, **cfg)
    trim = make_vec_env("Pointing-All-v0", 4, seed=0, trim_lead_in=True, lead_in_keep_s=0.1, **cfg)
    fps = whole.library.clip_fps
    raise_whole, raise_trim = whole._hold[0], trim._hold[0]
    # every clip now raises 0.1 s (6 frames at 60 fps) after its start, and lost exactly what came before
    np.testing.assert_allclose(raise_trim, 6 / fps)
    np.testing.assert_allclose(trim.lead_in_trimmed_s, raise_whole - 6 / fps)
    np.testing.assert_allclose(trim.library.clip_duration, whole.library.clip_duration - trim.lead_in_trimmed_s)
    assert np.all(whole.lead_in_trimmed_s == 0.0)
    # the expert's phase 0 is the trimmed start: the first pair of a clip is its pose 0.1 s before the raise
    clip = trim.library.clips[0]
    np.testing.assert_array_equal(clip.keypoints[0], whole.library.clips[0].keypoints[clip.params["trimmed_lead_in_frames"]])
    assert trim.max_episode_length < whole.max_episode_length
    # evaluation shows the dropped stand first, as the start pose held still, then the episode
    targets = trim.library.targets[:4]
    motions = rollout_motions(lambda obs: torch.zeros(4, trim.num_actions), trim, targets)
    stand = np.rint(trim.clip_lead_in_s * trim.cfg.control_hz).astype(int)
    assert np.all(stand > 0)
    # the gesture ends with its clip: the episode's 0.5 s margin (15 steps at 30 Hz) is not part of it
    np.testing.assert_array_equal(trim.clip_steps, trim.episode_steps - 15)
    np.testing.assert_array_equal(trim.clip_steps, np.ceil(trim.library.clip_duration[trim.clip_ids] * 30 - 1e-9))
    for m, n, steps in zip(motions, stand, trim.clip_steps):
        assert len(m.keypoints) == n + steps + 1
        np.testing.assert_array_equal(m.keypoints[:n + 1], np.repeat(m.keypoints[:1], n + 1, axis=0))
        assert np.all(m.qpos[:n + 1] == m.qpos[0])
    longer = rollout_motions(lambda obs: torch.zeros(4, trim.num_actions), trim, targets, through_margin=True)
    for m, whole_episode, n in zip(longer, trim.episode_steps, stand):
        assert len(m.keypoints) == n + whole_episode + 1
    for short, long in zip(motions, longer):  # the same gesture, the margin's frames after it
        np.testing.assert_allclose(short.keypoints, long.keypoints[:len(short.keypoints)], atol=1e-12)
    with pytest.raises(ValueError, match="lead_in_keep_s"):
        PointingEnvCfg(lead_in_keep_s=-0.1).check()


def test_region_targets_are_the_dispatch_region_with_their_nearest_clip():
    from motions.dataset import load_dataset
    from pointing_task.clusters import nearest_cluster
    from pointing_task.evaluation.accuracy import cylinder_ranges

    off = make_vec_env("Pointing-K8-Cluster1-v0", 8, nthread=1)
    assert off._region_targets.shape == (0, 3)  # off: no pool, the box sampler alone
    env = make_vec_env("Pointing-K8-Cluster1-v0", 64, nthread=1, target_region_fraction=1.0)
    env.reset()
    targets, clips = env._targets.copy(), env._clip.copy()
    # every episode's target lies where evaluation sends this policy, in the half-cylinder ...
    assert np.all(np.asarray(nearest_cluster(targets, 8)) == 1)
    ranges = cylinder_ranges(load_dataset().targets("train"))
    azimuth = np.degrees(np.arctan2(targets[:, 1], targets[:, 0]))
    assert np.all((azimuth >= ranges["azimuth_deg"][0] - 1e-9) & (azimuth <= ranges["azimuth_deg"][1] + 1e-9))
    assert np.all((targets[:, 2] >= ranges["height_m"][0]) & (targets[:, 2] <= ranges["height_m"][1]))
    # ... with the clip evaluation would pair it with, and spread beyond the clips' ±10 cm boxes
    assert np.array_equal(clips, env.nearest_clip(targets))
    assert np.abs(targets - env.library.targets[clips]).max() > 0.3
    with pytest.raises(ValueError, match="target_region_fraction"):
        make_env_cfg("Pointing-All-v0", target_region_fraction=1.5).check()


def test_validation_draws_the_region_share_of_its_targets_from_the_region():
    from experiments.validation import PolicyValidator
    from pointing_task.clusters import nearest_cluster

    exp = {"seed": 0, "env": {"nthread": 1, "target_region_fraction": 0.5}}
    v = PolicyValidator("Pointing-K8-Cluster1-v0", exp, 8)
    box = np.abs(v.targets[:, None] - v.env.library.targets[None]).max(axis=-1).min(axis=1) <= 0.1 + 1e-9
    assert box[4:].all()  # the clip-target boxes, as without the option
    pool = v.env._region_targets
    assert all(np.isclose(pool, t).all(axis=1).any() for t in v.targets[:4])  # the region's share
    assert np.all(np.asarray(nearest_cluster(v.targets[:4], 8)) == 1)


def test_target_conditioned_discriminator_sees_the_episode_and_clip_targets():
    plain = make_vec_env("Pointing-K8-Cluster1-v0", 4, nthread=1, seed=2)
    env = make_vec_env("Pointing-K8-Cluster1-v0", 4, nthread=1, seed=2, disc_target_input=True)
    f = env.amp_dim
    assert f == plain.amp_dim + 3
    targets = env.targets
    _, _, dones, extras = env.step(torch.zeros(4, env.num_actions))
    pair = extras["amp_obs"].numpy()
    _, _, _, plain_extras = plain.step(torch.zeros(4, plain.num_actions))
    g = plain.amp_dim
    # φ(s) is unchanged; each frame of the pair carries the target of the episode the pair belongs to
    np.testing.assert_array_equal(np.concatenate([pair[:, :g], pair[:, f:f + g]], axis=1), plain_extras["amp_obs"].numpy())
    np.testing.assert_allclose(pair[:, g:f], targets, atol=1e-6)
    np.testing.assert_allclose(pair[:, f + g:], targets, atol=1e-6)
    # expert pairs: their clip's target plus an offset within the target box, in both frames
    expert, phase = env.sample_expert_amp(256)
    e = expert.numpy()
    assert e.shape == (256, 2 * f) and phase.shape == (256,)
    np.testing.assert_array_equal(e[:, g:f], e[:, f + g:])
    gap = np.abs(e[:, None, g:f] - env.library.targets[None]).max(axis=-1).min(axis=1)
    assert gap.max() <= env.cfg.target_box_m / 2 + 1e-6
    assert len(np.unique(np.round(e[:, g:f], 3), axis=0)) > 200  # jittered, not the 17 clip targets
