"""rsl_amp on a dummy VecEnv (no MuJoCo): AMPPPO, PFNN blending, gradient penalty, replay buffer."""

import copy

import pytest
import torch
from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner
from tensordict import TensorDict

from rsl_amp import (AMPConfig, PFNNDiscriminator, ReplayBuffer, catmull_rom_coefficients, discriminator_loss,
                     gradient_penalty, make_discriminator)


class DummyAMPEnv(VecEnv):
    """A point that drifts with the actions; its AMP frame is the state itself. Experts sit near +1."""

    def __init__(self, num_envs=8, seed=0):
        self.num_envs, self.num_actions, self.device, self.cfg = num_envs, 2, "cpu", {}
        self.max_episode_length = 20
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.amp_dim = 3
        self.gen = torch.Generator().manual_seed(seed)
        self.state = torch.zeros(num_envs, 3)

    def get_observations(self):
        return TensorDict({"policy": self.state.clone(), "critic": self.state.clone(), "amp": self.state.clone()},
                          batch_size=[self.num_envs])

    def step(self, actions):
        prev = self.state.clone()
        self.state = self.state + 0.1 * torch.cat([actions, actions[:, :1]], dim=1).clamp(-1, 1)
        self.episode_length_buf += 1
        time_outs = self.episode_length_buf >= self.max_episode_length
        pair = torch.cat([prev, self.state], dim=1)
        self.state[time_outs] = 0.0
        self.episode_length_buf[time_outs] = 0
        extras = {"time_outs": time_outs, "amp_obs": pair,
                  "amp_phase": (self.episode_length_buf.float() / self.max_episode_length), "log": {}}
        return self.get_observations(), -actions.pow(2).sum(1), time_outs, extras

    def sample_expert_amp(self, n):
        s = 1.0 + 0.1 * torch.randn(n, 3, generator=self.gen)
        return torch.cat([s, s], dim=1), torch.rand(n, generator=self.gen)


def _cfg(discriminator="mlp"):
    return {"num_steps_per_env": 8, "save_interval": 2, "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "algorithm": {"class_name": "rsl_amp:AMPPPO", "num_learning_epochs": 2, "num_mini_batches": 2,
                          "learning_rate": 1e-3,
                          "amp_cfg": {"discriminator": discriminator, "hidden_dims": [32, 32], "batch_size": 32,
                                      "replay_size": 100, "disc_steps": 2, "learning_rate": 1e-3}},
            "actor": {"class_name": "MLPModel", "hidden_dims": [32], "distribution_cfg": {"class_name":
                                                                                          "GaussianDistribution"}},
            "critic": {"class_name": "MLPModel", "hidden_dims": [32]}}


def _runner(env, discriminator="mlp", log_dir=None) -> OnPolicyRunner:
    """The stock runner with AMPPPO on a dummy env."""
    return OnPolicyRunner(env, copy.deepcopy(_cfg(discriminator)), log_dir=None if log_dir is None else str(log_dir),
                          device="cpu")


@pytest.mark.parametrize("discriminator", ["mlp", "pfnn"])
def test_ampppo_trains_saves_and_resumes(tmp_path, discriminator):
    torch.manual_seed(0)
    env = DummyAMPEnv()
    runner = _runner(env, discriminator, tmp_path)
    alg = runner.alg
    probe = env.sample_expert_amp(64)
    before = alg.style_reward(*probe).detach().clone()
    runner.learn(4)
    after = alg.style_reward(*probe).detach()
    assert not torch.allclose(before, after)  # rewards use the trained discriminator, not the initial one
    assert alg.replay.size == 100  # 4 rollouts of 64 rows, the last 100 kept
    ckpt = torch.load(tmp_path / "model_3.pt", weights_only=False)
    for key in ("discriminator_state_dict", "discriminator_optimizer_state_dict", "amp_normalizer_state_dict"):
        assert key in ckpt
    again = OnPolicyRunner(DummyAMPEnv(), copy.deepcopy(_cfg(discriminator)), log_dir=str(tmp_path / "b"), device="cpu")
    again.load(str(tmp_path / "model_3.pt"))
    torch.testing.assert_close(again.alg.style_reward(*probe), after)
    again.learn(2)  # resume continues from the saved iteration
    assert again.current_learning_iteration == 4 and (tmp_path / "b" / "model_4.pt").is_file()


def test_the_discriminator_learns_to_tell_expert_from_policy():
    torch.manual_seed(1)
    env = DummyAMPEnv(num_envs=16)
    runner = OnPolicyRunner(env, copy.deepcopy(_cfg()), log_dir=None, device="cpu")
    alg = runner.alg
    expert_pairs, phases = env.sample_expert_amp(64)
    start_pairs = torch.zeros(64, 6)  # where every episode starts, far from the experts (at +1)
    gap_before = (alg.style_reward(expert_pairs, phases) - alg.style_reward(start_pairs, phases)).mean().item()
    for _ in range(15):
        runner.learn(1)
    with torch.no_grad():
        d_expert = alg.discriminator(alg.amp_normalizer(expert_pairs), phases)
        d_start = alg.discriminator(alg.amp_normalizer(start_pairs), phases)
        gap_after = (alg.style_reward(expert_pairs, phases) - alg.style_reward(start_pairs, phases)).mean().item()
    assert (d_expert > d_start).float().mean() > 0.9
    assert gap_after > gap_before + 0.1  # the style reward now prefers expert-like transitions


class DummyWindowEnv(DummyAMPEnv):
    """The dummy env with windows of 3 frames (``amp_steps``): [s_t−1, s_t, s_t+1]."""

    amp_steps = 3

    def __init__(self, num_envs=8, seed=0):
        super().__init__(num_envs, seed)
        self.before = torch.zeros(num_envs, 3)

    def step(self, actions):
        before = self.before
        self.before = self.state.clone()
        obs, rewards, dones, extras = super().step(actions)
        extras["amp_obs"] = torch.cat([before, extras["amp_obs"]], dim=1)
        self.before[dones] = 0.0
        return obs, rewards, dones, extras

    def sample_expert_amp(self, n):
        s = 1.0 + 0.1 * torch.randn(n, 3, generator=self.gen)
        return torch.cat([s, s, s], dim=1), torch.rand(n, generator=self.gen)


@pytest.mark.parametrize("discriminator", ["mlp", "pfnn"])
def test_ampppo_takes_the_windows_length_from_the_env(tmp_path, discriminator):
    torch.manual_seed(0)
    env = DummyWindowEnv()
    runner = _runner(env, discriminator, tmp_path)
    alg = runner.alg
    assert (alg.amp_cfg.amp_steps, alg.amp_cfg.amp_dim) == (3, 3)
    x = torch.zeros(5, 9)
    assert alg.discriminator(x, torch.zeros(5)).shape == (5,)  # K·F inputs
    runner.learn(3)
    assert alg.replay.pairs.shape[1] == 9 and alg.replay.size == 100  # full (3 rollouts of 64 rows)
    again = _runner(DummyWindowEnv(), discriminator)
    again.load(str(tmp_path / "model_2.pt"))
    probe = env.sample_expert_amp(16)
    torch.testing.assert_close(again.alg.style_reward(*probe), alg.style_reward(*probe))
    with pytest.raises(RuntimeError, match="size mismatch"):  # a pair discriminator does not load a window's
        _runner(DummyAMPEnv(), discriminator).load(str(tmp_path / "model_2.pt"))


def test_catmull_rom_blend_hits_control_points_and_is_continuous():
    phase = torch.tensor([0.0, 1 / 3, 2 / 3, 1.0])
    torch.testing.assert_close(catmull_rom_coefficients(phase), torch.eye(4))  # clamped: p_k = k/3
    p = torch.linspace(0, 1, 301)
    coef = catmull_rom_coefficients(p)
    torch.testing.assert_close(coef.sum(1), torch.ones(301))
    assert (coef[1:] - coef[:-1]).abs().max() < 0.02  # no jumps
    # halfway between points 1 and 2: Catmull-Rom basis at t = ½ is (−1/16, 9/16, 9/16, −1/16)
    torch.testing.assert_close(catmull_rom_coefficients(torch.tensor([0.5]))[0],
                               torch.tensor([-1 / 16, 9 / 16, 9 / 16, -1 / 16]))
    cyc = catmull_rom_coefficients(torch.tensor([0.0, 1.0]), cyclic=True)
    torch.testing.assert_close(cyc[0], cyc[1])  # cyclic: the end is the start


def test_pfnn_layer_at_a_control_point_is_that_weight_set():
    torch.manual_seed(0)
    disc = PFNNDiscriminator(6, hidden_dims=(5,), num_points=4)
    x = torch.randn(3, 6)
    layer, head = disc.layers[0], disc.head
    for k, p in enumerate([0.0, 1 / 3, 2 / 3, 1.0]):
        expected = head.weight[k].T @ torch.relu(x @ layer.weight[k] + layer.bias[k]).T + head.bias[k][:, None]
        torch.testing.assert_close(disc(x, torch.full((3,), p)), expected[0], atol=1e-5, rtol=1e-5)
    a = disc(x, torch.full((3,), 0.4))
    b = disc(x, torch.full((3,), 0.4 + 1e-4))
    assert (a - b).abs().max() < 1e-2
    with pytest.raises(ValueError, match="phase"):
        disc(x)


def test_gradient_penalty_of_a_known_function():
    a = torch.tensor([1.0, -2.0, 3.0])
    x = torch.randn(10, 3, requires_grad=True)
    logits = (x * a).sum(1) + 0.5 * (x[:, 0] ** 2)  # ∂/∂x = a + (x₀, 0, 0)
    expected = ((a + torch.stack([x[:, 0], torch.zeros(10), torch.zeros(10)], 1)) ** 2).sum(1).mean()
    torch.testing.assert_close(gradient_penalty(logits, x), expected.detach())


def test_replay_buffer_is_fifo_and_samples_only_held_rows():
    buf = ReplayBuffer(5, 2)
    with pytest.raises(RuntimeError):
        buf.sample(1)
    buf.insert(torch.arange(6.0).reshape(3, 2), torch.tensor([0.0, 1.0, 2.0]))
    assert buf.size == 3
    buf.insert(torch.arange(6.0, 14.0).reshape(4, 2), torch.tensor([3.0, 4.0, 5.0, 6.0]))
    assert buf.size == 5 and sorted(buf.phases.tolist()) == [2.0, 3.0, 4.0, 5.0, 6.0]  # 0 and 1 overwritten
    pairs, phases = buf.sample(200, torch.Generator().manual_seed(0))
    assert set(phases.tolist()) == {2.0, 3.0, 4.0, 5.0, 6.0}
    torch.testing.assert_close(pairs[:, 0], 2 * phases)  # rows stay paired with their phase
    buf.insert(torch.zeros(12, 2), torch.full((12,), 9.0))  # more than capacity: only the newest stay
    assert buf.phases.tolist() == [9.0] * 5


def test_amp_config_is_strict():
    with pytest.raises(ValueError, match="unknown amp_cfg key"):
        AMPConfig.from_dict({"grad_penalty": 1.0, "gradient_penalty": 2.0})
    with pytest.raises(ValueError, match="discriminator"):
        AMPConfig.from_dict({"discriminator": "transformer"})
    assert AMPConfig.from_dict({"hidden_dims": [8, 8]}).hidden_dims == (8, 8)


def test_input_noise_blurs_what_the_discriminator_trains_on():
    # two sets 0.5 apart in every one of 4 normalised inputs: separable without noise; with noise of
    # std 2 the discriminator's training loss stays near BCE's chance value ln 2 ≈ 0.693
    def trained_loss(noise: float) -> float:
        torch.manual_seed(0)
        cfg = AMPConfig.from_dict({"amp_dim": 2, "hidden_dims": [16], "input_noise": noise, "grad_penalty": 0.0})
        disc = make_discriminator(cfg)
        opt = torch.optim.Adam(disc.parameters(), lr=1e-2)
        policy, expert = torch.zeros(256, 4), torch.full((256, 4), 0.5)
        phase = torch.zeros(256)
        for _ in range(200):
            total, stats = discriminator_loss(disc, cfg, policy, phase, expert, phase)
            opt.zero_grad()
            total.backward()
            opt.step()
        return stats["amp_disc"]

    assert trained_loss(0.0) < 0.1 and trained_loss(2.0) > 0.5
    with pytest.raises(ValueError, match="input_noise"):
        AMPConfig.from_dict({"input_noise": -1.0})


def test_update_hooks_see_every_update_on_the_update_threads(tmp_path):
    torch.manual_seed(0)
    runner = OnPolicyRunner(DummyAMPEnv(), copy.deepcopy(_cfg()), log_dir=None, device="cpu")
    seen = []
    runner.alg.update_threads = 2
    runner.alg.update_hooks.append(lambda losses: seen.append((torch.get_num_threads(), dict(losses))))
    torch.set_num_threads(1)
    runner.learn(3)
    assert len(seen) == 3  # one call per iteration, after the update, with its loss dict
    assert all("amp_disc" in losses and "surrogate" in losses for _, losses in seen)
    assert torch.get_num_threads() == 1  # the rollout is back on one thread


def test_the_trainer_uses_the_seam_not_a_wrapper():
    from experiments.train import use_update_threads

    runner = OnPolicyRunner(DummyAMPEnv(), copy.deepcopy(_cfg()), log_dir=None, device="cpu")
    record, ticks = {}, []
    use_update_threads(runner, 1, record=record, on_update=lambda: ticks.append(1))
    assert "update" not in vars(runner.alg)  # the method itself is untouched
    runner.learn(2)
    assert len(ticks) == 2 and "amp_acc_policy" in record


def _trained_actor(steps: int = 3, **amp) -> tuple[torch.Tensor, OnPolicyRunner]:
    torch.manual_seed(0)
    cfg = _cfg()
    cfg["algorithm"]["amp_cfg"].update(amp)
    runner = OnPolicyRunner(DummyAMPEnv(), cfg, log_dir=None, device="cpu")
    runner.learn(steps)  # 24 steps: the dummy's episodes time out at 20, so the time-out bootstrap is used
    return torch.cat([p.detach().flatten() for p in runner.alg.actor.parameters()]), runner


def test_batched_values_train_the_same_policy_as_per_step_values():
    per_step, _ = _trained_actor(batched_values=False, fused_adam=False)
    batched, runner = _trained_actor(batched_values=True, fused_adam=False)
    torch.testing.assert_close(batched, per_step, rtol=0.0, atol=1e-6)
    with torch.inference_mode():
        runner.alg.act(runner.env.get_observations())
    assert not runner.alg.transition.values.any()  # act left the critic to compute_returns


def test_fused_adam_is_adam():
    unfused, _ = _trained_actor(batched_values=True, fused_adam=False)
    fused, runner = _trained_actor(batched_values=True, fused_adam=True)
    assert runner.alg.optimizer.defaults["fused"] and runner.alg.disc_optimizer.defaults["fused"]
    torch.testing.assert_close(fused, unfused, rtol=0.0, atol=1e-5)  # the same update rule, other rounding
    assert not torch.equal(fused, _trained_actor(steps=2)[0])  # and it trained
