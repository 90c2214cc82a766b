"""Where an AMP training iteration spends its time: every phase of rsl-rl's ``OnPolicyRunner.learn``
timed over a few iterations (policy act, env step, the style reward, the PPO update, the
discriminator update and its expert sampling), in ms per iteration, after a warm-up iteration.

    OMP_NUM_THREADS=1 python benchmarks/learner_profile.py experiments/amp_pfnn_8.yaml
        [--task Pointing-K8-Cluster3-v0] [--iterations 6] [--set KEY=VALUE ...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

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

    from common import amp_runner, write_json
    from experiments.train import learn_more

    exp, env, runner = amp_runner(args.experiment, args.task, args.set)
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
        write_json(args.out, {"args": vars(args), "ms_per_iteration": per_it, "env_steps_per_s": rate})
    return 0


if __name__ == "__main__":
    sys.exit(main())
