"""Experiment behind the default of ``PointingEnvCfg.goal_gate``: pay r_G only in the hold, or always?

The AMP learner lands later (issue 5), so the style reward r_I is stood in for by a pose-imitation
reward of the same weight: r_I' = exp(−4 · mean_j (q_j − q_ref,j(t))²), q_ref the episode's reference
clip at the env's clip time (DeepMimic's pose term; like AMP's r_I it rewards moving like the clip
and is indifferent to the target). Reward = 0.5 r_G + 0.5 r_I' (the paper's w_G = w_I = 0.5).
Plain rsl-rl PPO trains ``Pointing-All-v0`` (upper body) for the same wall time under each gate;
the deterministic policy is then rolled out on the same fixed targets (the test clips' targets,
timed by the nearest training clip) and judged on

* ``hold_r_pt``: max r_pt of the pointing hand inside the reference hold window (accuracy);
* ``hold_angle_deg``: the matching angle;
* ``outside_pointing``: fraction of the steps outside the hold window (raise, retract, idle) in which
  the forearm points within 15° of the target (1.0 = the arm never leaves the pointing pose);
* ``outside_pose_error_deg``: RMS joint-angle distance to the reference clip outside the hold.

The ``reference`` row is the anchor: the reference clip itself, tracked by the PD controllers.

    python benchmarks/goal_gate_experiment.py [--minutes 5] [--envs 256] [--seed 0] [--gates hold none]
        [--style-weight 0.5] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time

import numpy as np
import torch
from tensordict import TensorDict

PPO_CFG = {
    "num_steps_per_env": 24, "save_interval": 1000, "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
    "algorithm": {"class_name": "PPO", "num_learning_epochs": 5, "num_mini_batches": 4, "clip_param": 0.2,
                  "gamma": 0.99, "lam": 0.95, "value_loss_coef": 1.0, "entropy_coef": 0.002,
                  "learning_rate": 3e-4, "max_grad_norm": 1.0, "schedule": "adaptive", "desired_kl": 0.01},
    "actor": {"class_name": "MLPModel", "hidden_dims": [256, 128], "activation": "elu", "obs_normalization": True,
              "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 0.3}},
    "critic": {"class_name": "MLPModel", "hidden_dims": [256, 128], "activation": "elu", "obs_normalization": True},
}


class ImitationProxy:
    """Wraps the pointing VecEnv: reward = w_G r_G + w_I exp(−4 · mean (q − q_ref)²)."""

    def __init__(self, env, w_goal: float = 0.5, w_style: float = 0.5):
        self.env, self.w_goal, self.w_style = env, w_goal, w_style
        self.num_envs, self.num_actions, self.device = env.num_envs, env.num_actions, env.device
        self.max_episode_length, self.cfg = env.max_episode_length, env.cfg

    @property
    def episode_length_buf(self):
        return self.env.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value):
        self.env.episode_length_buf = value

    def get_observations(self) -> TensorDict:
        return self.env.get_observations()

    def step(self, actions):
        env = self.env
        clip, t = env._clip.copy(), env._time + env.step_dt
        obs, r_goal, dones, extras = env.step(actions)
        q_ref, _ = env.library.joint_state(clip, t)
        q = extras.pop("pre_reset_joint_pos")
        style = np.exp(-4.0 * np.mean((q - q_ref) ** 2, axis=1))
        extras["log"]["/proxy/style_reward"] = float(style.mean())
        reward = self.w_goal * r_goal + self.w_style * torch.from_numpy(style.astype(np.float32))
        return obs, reward, dones, extras


def _pre_reset_joints(env):
    """Make env.step report the pre-reset hinge angles (the imitation term needs s_t+1)."""
    advance = env.advance

    def advance_and_keep(actions):
        tr = advance(actions)
        env._last_joint_pos = env._qpos[:, env._hinge_q].copy()
        return tr

    env.advance = advance_and_keep
    step = env.step

    def step_with_joints(actions):
        obs, rew, dones, extras = step(actions)
        extras["pre_reset_joint_pos"] = env._last_joint_pos
        return obs, rew, dones, extras

    env.step = step_with_joints


def train(gate: str, minutes: float, num_envs: int, seed: int, style_weight: float = 0.5):
    from rsl_rl.runners import OnPolicyRunner

    from experiments.train import use_update_threads
    from pointing_task import make_vec_env

    torch.manual_seed(seed)
    env = make_vec_env("Pointing-All-v0", num_envs, goal_gate=gate, seed=seed)
    _pre_reset_joints(env)
    proxy = ImitationProxy(env, w_goal=1.0 - style_weight if style_weight < 1 else 0.5, w_style=style_weight)
    runner = OnPolicyRunner(proxy, copy.deepcopy(PPO_CFG), log_dir=None, device="cpu")
    start, iterations = time.perf_counter(), 0
    use_update_threads(runner, 2)
    while time.perf_counter() - start < 60 * minutes:
        runner.learn(10, init_at_random_ep_len=iterations == 0)
        iterations += 10
        print(f"  [{gate}] {iterations} iterations, {iterations * num_envs * 24 / 1e6:.2f} M samples, "
              f"{(time.perf_counter() - start) / 60:.1f} min", file=sys.stderr, flush=True)
    return runner.get_inference_policy(), iterations * num_envs * PPO_CFG["num_steps_per_env"]


class ReferenceReplay:
    """The anchor row: PD targets = the reference clip's next pose (the clip, physically simulated)."""

    def __init__(self):
        self.env = None

    def __call__(self, obs):
        env = self.env
        q_ref, _ = env.library.joint_state(env._clip, env._time + env.step_dt)
        return torch.from_numpy((q_ref[:, env._act_hinge] / env._act_scale).astype(np.float32))


def evaluate(policy, gate: str) -> dict:
    from motions.dataset import load_dataset
    from pointing_task import make_vec_env
    from pointing_task.rewards import R_PT_MAX, reward_from_angle

    test = load_dataset().targets("test")  # 20 held-out targets, each also moved inside the 20 cm cube
    targets = np.concatenate([test] + [test + np.random.default_rng(k).uniform(-0.1, 0.1, test.shape)
                                       for k in range(4)])
    env = make_vec_env("Pointing-All-v0", len(targets), goal_gate=gate, seed=123)
    if isinstance(policy, ReferenceReplay):
        policy.env = env
    obs = env.reset_to(targets)
    _, start, end = env._hold
    clip = env._clip.copy()
    steps = int(env._limit.max())
    in_hold_best = np.zeros(len(targets))
    outside, outside_pointing, pose_sq = 0, 0, []
    for _ in range(steps):
        with torch.inference_mode():
            actions = policy(obs)
        tr = env.advance(actions)
        t = env._time
        live = env._steps <= env._limit
        hold = (t >= start[clip]) & (t <= end[clip]) & live
        r = reward_from_angle(np.radians(tr.angle_deg))
        in_hold_best = np.where(hold, np.maximum(in_hold_best, r), in_hold_best)
        out = ~hold & live
        outside += int(out.sum())
        outside_pointing += int((out & (tr.angle_deg < 15)).sum())
        q_ref, _ = env.library.joint_state(clip, t)
        err = env._qpos[:, env._hinge_q] - q_ref
        pose_sq.extend(np.mean(err[out] ** 2, axis=1).tolist())
        obs = env.get_observations()
    hold_r = float(in_hold_best.mean())
    return {"hold_r_pt": hold_r, "hold_angle_deg": float(np.degrees((1 - np.log(hold_r * math.e + 1)) * math.pi)),
            "hold_r_pt_fraction_of_max": hold_r / R_PT_MAX, "outside_pointing": outside_pointing / max(outside, 1),
            "outside_pose_error_deg": float(np.degrees(math.sqrt(np.mean(pose_sq))))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=5.0, help="training wall time per gate")
    parser.add_argument("--envs", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gates", nargs="+", default=["hold", "none"], choices=["hold", "none"])
    parser.add_argument("--style-weight", type=float, default=0.5,
                        help="w_I of the imitation proxy; w_G = 1 − w_I (0: task reward only)")
    parser.add_argument("--out", help="write the results as JSON here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = {"reference": {"samples": 0, **evaluate(ReferenceReplay(), "none")}}
    for gate in args.gates:
        policy, samples = train(gate, args.minutes, args.envs, args.seed, args.style_weight)
        results[gate] = {"samples": samples, **evaluate(policy, gate)}
        print(gate, json.dumps(results[gate]), flush=True)
    print(f"\n{'gate':6s} {'samples':>9s} {'hold r_pt':>9s} {'angle°':>7s} {'outside pointing':>17s} {'pose err°':>9s}")
    for gate, r in results.items():
        print(f"{gate:6s} {r['samples'] / 1e6:8.2f}M {r['hold_r_pt']:9.3f} {r['hold_angle_deg']:7.1f} "
              f"{r['outside_pointing']:17.2f} {r['outside_pose_error_deg']:9.1f}")
    if args.out:
        from pathlib import Path

        from motions.clip import atomic_write_bytes

        atomic_write_bytes(Path(args.out), (json.dumps({"args": vars(args), "results": results}, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
