"""Env-steps/s of the pointing VecEnv vs raw ``mj_step`` of the same model, and vs gymnasium.

All cases run in one process, interleaved (case A rep 1, case B rep 1, ..., A rep 2, ...) so machine
noise hits them alike; the table gives the median over repeats of wall-clock rates, the ratios
per repeat (median), the share of the VecEnv's step spent inside MuJoCo's batch step ("physics"),
the CPU cores the process got (CPU seconds / wall second) and the load average.

* raw: ``mujoco.batch.Batch`` of ``pointing_task.build_model(embodiment)`` (the env's model, with its
  sensors), the same substeps (4 = 30 Hz control), the same threads, the env's action → PD-target map
  applied to the same random actions, nothing else.
* vecenv: ``pointing_task.make_vec_env("Pointing-All-v0", N)`` with the same threads: physics,
  observations, r_G, AMP pairs, resets, TensorDict.
* gym_sync: gymnasium ``SyncVectorEnv`` of N ``gymnasium.make("Pointing-All-v0")`` (one simulation
  each, stepped one after another).

    python benchmarks/env_throughput.py [--envs 64 256] [--embodiments upper_body full_body]
        [--repeats 3] [--seconds 1.5] [--threads 2] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
import torch


def _timed(fn, steps: int) -> tuple[float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    fn(steps)
    return time.perf_counter() - wall, time.process_time() - cpu


class _TimedBatch:
    """Forwards to a ``mujoco.batch.Batch`` and adds up the wall time spent in ``step``."""

    def __init__(self, batch):
        self._batch, self.seconds = batch, 0.0

    def __getattr__(self, name):
        return getattr(self._batch, name)

    def step(self, **kw):
        t = time.perf_counter()
        out = self._batch.step(**kw)
        self.seconds += time.perf_counter() - t
        return out


def make_cases(embodiment: str, num_envs: int, threads: int, rng: np.random.Generator):
    import gymnasium
    import mujoco
    import mujoco.batch

    import pointing_task

    env = pointing_task.make_vec_env("Pointing-All-v0", num_envs, embodiment=embodiment, nthread=threads, seed=0)
    env._batch = timed = _TimedBatch(env._batch)
    actions = [torch.from_numpy((0.3 * rng.standard_normal((num_envs, env.num_actions))).astype(np.float32))
               for _ in range(64)]
    model = pointing_task.build_model(embodiment)
    batch = mujoco.batch.Batch(model, num_envs, nthread=threads, persistent=True)
    ctrl = batch.bind("ctrl")
    controls = [np.clip(a.numpy() * env._act_scale, env._act_lo, env._act_hi) for a in actions]
    substeps = env.cfg.substeps

    def raw(steps):
        for i in range(steps):
            ctrl[:] = controls[i % 64]
            batch.step(nstep=substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)

    def vecenv(steps):
        for i in range(steps):
            env.step(actions[i % 64])

    vecenv.timed = timed

    gym_env = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make("Pointing-All-v0", embodiment=embodiment) for _ in range(num_envs)],
        autoreset_mode=gymnasium.vector.AutoresetMode.NEXT_STEP)
    gym_env.reset(seed=0)
    gym_actions = [a.numpy() for a in actions]

    def gym_sync(steps):
        for i in range(steps):
            gym_env.step(gym_actions[i % 64])

    return {"raw": raw, "vecenv": vecenv, "gym_sync": gym_sync}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--embodiments", nargs="+", default=["upper_body", "full_body"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=1.5, help="approximate wall time per case and repeat")
    parser.add_argument("--threads", type=int, default=2, help="physics threads (raw and vecenv)")
    parser.add_argument("--out", help="write the results as JSON here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    load_before = os.getloadavg()
    results = []
    for embodiment in args.embodiments:
        for n in args.envs:
            print(f"[{embodiment}, {n} envs] building cases ...", file=sys.stderr, flush=True)
            cases = make_cases(embodiment, n, args.threads, rng)
            steps = {}
            for name, fn in cases.items():  # warm up and size each case to ~args.seconds
                fn(5)
                wall, _ = _timed(fn, 20)
                steps[name] = max(10, int(args.seconds / (wall / 20)))
            rates = {name: [] for name in cases}
            util = {name: [] for name in cases}
            physics_share = []
            for rep in range(args.repeats):
                for name, fn in cases.items():
                    before = fn.timed.seconds if hasattr(fn, "timed") else 0.0
                    wall, cpu = _timed(fn, steps[name])
                    if hasattr(fn, "timed"):
                        physics_share.append((fn.timed.seconds - before) / wall)
                    rates[name].append(steps[name] * n / wall)
                    util[name].append(cpu / wall)
                print(f"  repeat {rep + 1}/{args.repeats}: " + ", ".join(
                    f"{k} {v[-1]:,.0f}" for k, v in rates.items()) + " env-steps/s", file=sys.stderr, flush=True)
            row = {"embodiment": embodiment, "num_envs": n, "threads": args.threads,
                   **{f"{k}_env_steps_per_s": statistics.median(v) for k, v in rates.items()},
                   **{f"{k}_cores_used": statistics.median(v) for k, v in util.items()},
                   "vecenv_physics_share": statistics.median(physics_share),
                   "vecenv_over_raw": statistics.median(a / b for a, b in zip(rates["vecenv"], rates["raw"])),
                   "vecenv_over_gym_sync": statistics.median(
                       a / b for a, b in zip(rates["vecenv"], rates["gym_sync"]))}
            results.append(row)
    load_after = os.getloadavg()
    print(f"\n{'embodiment':11s} {'envs':>5s} {'raw':>9s} {'vecenv':>9s} {'gym_sync':>9s} "
          f"{'vec/raw':>8s} {'vec/gym':>8s} {'physics':>8s}  cores (raw/vec/gym)")
    for r in results:
        print(f"{r['embodiment']:11s} {r['num_envs']:5d} {r['raw_env_steps_per_s']:9,.0f} "
              f"{r['vecenv_env_steps_per_s']:9,.0f} {r['gym_sync_env_steps_per_s']:9,.0f} "
              f"{r['vecenv_over_raw']:8.2f} {r['vecenv_over_gym_sync']:8.1f} {r['vecenv_physics_share']:8.0%}  "
              f"{r['raw_cores_used']:.2f}/{r['vecenv_cores_used']:.2f}/{r['gym_sync_cores_used']:.2f}")
    print(f"load average (1, 5, 15 min) before {tuple(round(x, 2) for x in load_before)}, "
          f"after {tuple(round(x, 2) for x in load_after)}; {os.cpu_count()} CPUs")
    if args.out:
        from motions.clip import atomic_write_bytes
        from pathlib import Path

        doc = {"results": results, "load_before": load_before, "load_after": load_after,
               "cpus": os.cpu_count(), "args": vars(args)}
        atomic_write_bytes(Path(args.out), (json.dumps(doc, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
