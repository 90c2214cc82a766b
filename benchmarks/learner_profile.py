"""Where an AMP training iteration spends its time: every phase of rsl-rl's ``OnPolicyRunner.learn``
timed over a few iterations (policy act, env step, the style reward, the PPO update, the
discriminator update and its expert sampling), in ms per iteration, after a warm-up iteration.

    OMP_NUM_THREADS=1 python benchmarks/learner_profile.py experiments/amp_pfnn_8.yaml
        [--task Pointing-K8-Cluster3-v0] [--iterations 6] [--set KEY=VALUE ...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import collections
import copy
import json
import sys
import time
from pathlib import Path

import torch


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiment")
    parser.add_argument("--task", default="Pointing-K8-Cluster3-v0")
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from rsl_rl.algorithms import PPO
    from rsl_rl.runners import OnPolicyRunner

    from experiments.config import load_experiment, train_cfg
    from experiments.train import learn_more, use_update_threads
    from pointing_task import make_vec_env

    exp = load_experiment(args.experiment, args.set)
    env = make_vec_env(args.task, exp["num_envs"], seed=0, **exp["env"])
    runner = OnPolicyRunner(env, copy.deepcopy(train_cfg(exp)), log_dir=None, device="cpu")
    use_update_threads(runner, exp["update_threads"])
    runner.learn(1)  # warm-up (numba compile, allocations)
    seconds: dict[str, float] = collections.defaultdict(float)

    def timed(obj, name: str, key: str) -> None:
        inner = getattr(obj, name)

        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return inner(*a, **k)
            finally:
                seconds[key] += time.perf_counter() - t
        setattr(obj, name, wrapper)

    alg = runner.alg
    timed(alg, "act", "policy act")
    timed(env, "step", "env step")
    timed(alg, "style_reward", "style reward")
    timed(alg, "update", "update (PPO + discriminator)")
    timed(alg, "expert", "expert sampling")
    ppo_update = PPO.update

    def ppo_timed(self):
        t = time.perf_counter()
        try:
            return ppo_update(self)
        finally:
            seconds["PPO update"] += time.perf_counter() - t
    PPO.update = ppo_timed
    t0 = time.perf_counter()
    learn_more(runner, args.iterations, continuing=True)
    total = time.perf_counter() - t0
    PPO.update = ppo_update
    n = args.iterations
    per_it = {k: 1000.0 * v / n for k, v in seconds.items()}
    per_it["discriminator update"] = per_it["update (PPO + discriminator)"] - per_it["PPO update"]
    per_it["iteration"] = 1000.0 * total / n
    rate = n * exp["num_envs"] * exp["runner"]["num_steps_per_env"] / total
    for k, v in per_it.items():
        print(f"{k:32s} {v:7.1f} ms")
    print(f"{rate:,.0f} env-steps/s; the update is {100 * per_it['update (PPO + discriminator)'] / per_it['iteration']:.0f}% "
          f"of the iteration ({exp['name']} on {args.task}, {exp['num_envs']} envs)")
    if args.out:
        Path(args.out).write_text(json.dumps({"args": vars(args), "ms_per_iteration": per_it, "env_steps_per_s": rate},
                                             indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
