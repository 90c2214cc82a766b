"""End-to-end AMP training throughput against env-only stepping, in one run (issue goal ≥ 6 k env-steps/s).

Cases, interleaved over repeats (median reported):
* ``env_only``: the VecEnv stepped with the policy's act() (collection without learning).
* ``amp_train``: full rsl-rl iterations with AMPPPO (collection + PPO update + discriminator update).

    python benchmarks/amp_throughput.py experiments/amp_pfnn_8.yaml [--task Pointing-K8-Cluster3-v0]
        [--iterations 6] [--repeats 3] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import time
from pathlib import Path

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
    from rsl_rl.runners import OnPolicyRunner

    from experiments.config import load_experiment, train_cfg
    from experiments.train import learn_more, use_update_threads
    from pointing_task import make_vec_env

    exp = load_experiment(args.experiment, args.set)
    env = make_vec_env(args.task, exp["num_envs"], seed=0, **exp["env"])
    runner = OnPolicyRunner(env, copy.deepcopy(train_cfg(exp)), log_dir=None, device="cpu")
    use_update_threads(runner, exp["update_threads"])
    steps = exp["runner"]["num_steps_per_env"]
    runner.learn(1)  # warm-up (numba compile, allocations)
    policy = runner.get_inference_policy()

    def env_only():
        obs = env.get_observations()
        for _ in range(args.iterations * steps):
            with torch.inference_mode():
                obs, _, _, _ = env.step(policy(obs))

    def amp_train():
        learn_more(runner, args.iterations, continuing=True)

    rates = {"env_only": [], "amp_train": []}
    for rep in range(args.repeats):
        for name, fn in (("env_only", env_only), ("amp_train", amp_train)):
            t = time.perf_counter()
            fn()
            rates[name].append(args.iterations * steps * exp["num_envs"] / (time.perf_counter() - t))
        print(f"repeat {rep + 1}: " + ", ".join(f"{k} {v[-1]:,.0f}" for k, v in rates.items()), file=sys.stderr)
    result = {k: statistics.median(v) for k, v in rates.items()}
    result["ratio"] = result["amp_train"] / result["env_only"]
    print(f"env-only {result['env_only']:,.0f} env-steps/s, AMP training {result['amp_train']:,.0f} env-steps/s "
          f"(learning takes {100 * (1 - result['ratio']):.0f}% of the time); {exp['name']} on {args.task}, "
          f"{exp['num_envs']} envs")
    if args.out:
        from motions.clip import atomic_write_bytes

        atomic_write_bytes(Path(args.out), (json.dumps({"args": vars(args), **result}, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
