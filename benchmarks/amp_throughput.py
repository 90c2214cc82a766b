"""End-to-end AMP training throughput against env-only stepping, in one run (issue 19: ≥ 15 k
env-steps/s, learning ≤ 50 % of the loop).

Cases, interleaved over repeats (median reported):
* ``env_only``: the VecEnv stepped with the policy's act() (collection without learning).
* ``amp_train``: full rsl-rl iterations with AMPPPO (collection + PPO update + discriminator update);
  the update is timed inside them: ``update_share`` is its part of the loop (learning), and 1 − ratio
  to env-only is everything beyond stepping (learning, the style reward, storage, bookkeeping).

    python benchmarks/amp_throughput.py experiments/amp_pfnn_8.yaml [--task Pointing-K8-Cluster3-v0]
        [--iterations 6] [--repeats 3] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import torch


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiment")
    parser.add_argument("--task", default="Pointing-K8-Cluster3-v0")
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from common import amp_runner, write_json
    from experiments.train import learn_more

    exp, env, runner = amp_runner(args.experiment, args.task, args.set)
    steps = exp["runner"]["num_steps_per_env"]
    policy = runner.get_inference_policy()

    def env_only():
        obs = env.get_observations()
        for _ in range(args.iterations * steps):
            with torch.inference_mode():
                obs, _, _, _ = env.step(policy(obs))

    update_seconds = []
    update = runner.alg.update

    def timed_update():
        t = time.perf_counter()
        losses = update()
        update_seconds[-1] += time.perf_counter() - t
        return losses

    runner.alg.update = timed_update

    def amp_train():
        update_seconds.append(0.0)
        learn_more(runner, args.iterations, continuing=True)

    rates = {"env_only": [], "amp_train": []}
    update_share = []
    for rep in range(args.repeats):
        for name, fn in (("env_only", env_only), ("amp_train", amp_train)):
            t = time.perf_counter()
            fn()
            seconds = time.perf_counter() - t
            rates[name].append(args.iterations * steps * exp["num_envs"] / seconds)
            if name == "amp_train":
                update_share.append(update_seconds[-1] / seconds)
        print(f"repeat {rep + 1}: " + ", ".join(f"{k} {v[-1]:,.0f}" for k, v in rates.items()), file=sys.stderr)
    result = {k: statistics.median(v) for k, v in rates.items()}
    result["ratio"] = result["amp_train"] / result["env_only"]
    result["update_share"] = statistics.median(update_share)
    print(f"env-only {result['env_only']:,.0f} env-steps/s, AMP training {result['amp_train']:,.0f} env-steps/s; "
          f"learning (the PPO and discriminator update) takes {100 * result['update_share']:.0f}% of the time, and "
          f"everything beyond stepping the env with the policy {100 * (1 - result['ratio']):.0f}% (the style reward, "
          f"storage, bookkeeping too); {exp['name']} on {args.task}, {exp['num_envs']} envs")
    if args.out:
        write_json(args.out, {"args": vars(args), **result})
    return 0


if __name__ == "__main__":
    sys.exit(main())
