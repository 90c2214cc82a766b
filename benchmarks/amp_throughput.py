"""End-to-end AMP training throughput against env-only stepping, in one run (issue 19: ≥ 15 k
env-steps/s, learning ≤ 50 % of the loop).

Cases, interleaved over repeats (median reported):
* ``env_only``: the VecEnv stepped with the policy's act() (collection without learning).
* ``amp_train``: full rsl-rl iterations with AMPPPO (collection + PPO update + discriminator update);
  the update is timed inside them: ``update_share`` is its part of the loop (learning), and 1 − ratio
  to env-only is everything beyond stepping (learning, the style reward, storage, bookkeeping).

``--baseline KEY=VALUE`` (repeatable) adds a third case, ``baseline_train``: the same training with
those settings as well (a second trainer, built alongside), interleaved with the others, so that a
change's speed-up is a ratio measured in one run (``speedup`` = amp_train / baseline_train).

``--processes P`` (P > 1) measures the machine the way ``pointing train --workers P`` trains on it:
P trainers side by side, each on ``cores / P`` threads (torch, the update and the physics), every
case started in all of them at once; a case's rate is the sum of theirs (env-steps/s of the
machine), and the update share is their median.

    python benchmarks/amp_throughput.py experiments/amp_pfnn_8.yaml [--task Pointing-K8-Cluster3-v0]
        [--iterations 6] [--repeats 3] [--processes 1] [--set K=V ...] [--baseline K=V ...] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import sys
import time

import torch

CASES = ("env_only", "amp_train")


def _cases(args) -> tuple[str, ...]:
    return CASES + (("baseline_train",) if args.baseline else ())


def _repeat_line(out: dict, i: int, cases) -> str:
    return f"repeat {i + 1}: " + ", ".join(f"{k} {out[k][i]:,.0f}" for k in cases)


def measure(args, threads: int | None = None, barrier=None) -> dict:
    """{case: [env-steps/s per repeat]} and "update_share": [per repeat] of one trainer, on the
    experiment's threads or on ``threads``; with a barrier, each case starts when every process is
    ready for it."""
    torch.set_num_threads(1)
    sets = list(args.set)
    if threads is not None:  # as experiments.fanout gives each worker its share of the cores
        sets += [f"env.nthread={threads}", f"update_threads={threads}"]
    from common import amp_runner
    from experiments.train import learn_more

    exp, env, runner = amp_runner(args.experiment, args.task, sets)
    steps = exp["runner"]["num_steps_per_env"]
    policy = runner.get_inference_policy()
    baseline = amp_runner(args.experiment, args.task, sets + list(args.baseline))[2] if args.baseline else None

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

    cases = [("env_only", env_only), ("amp_train", amp_train)]
    if baseline is not None:
        cases.append(("baseline_train", lambda: learn_more(baseline, args.iterations, continuing=True)))
    out = {**{name: [] for name, _ in cases}, "update_share": [], "num_envs": exp["num_envs"], "name": exp["name"]}
    for rep in range(args.repeats):
        for name, fn in cases:
            if barrier is not None:
                barrier.wait()
            t = time.perf_counter()
            fn()
            seconds = time.perf_counter() - t
            out[name].append(args.iterations * steps * exp["num_envs"] / seconds)
            if name == "amp_train":
                out["update_share"].append(update_seconds[-1] / seconds)
        if barrier is None:
            print(_repeat_line(out, rep, _cases(args)), file=sys.stderr)
    return out


def _worker(args, threads, barrier, queue) -> None:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    try:
        queue.put(measure(args, threads, barrier))
    except BaseException as e:  # the parent reports it; the barrier is broken so the others stop too
        barrier.abort()
        queue.put({"error": f"{type(e).__name__}: {e}"})


def measure_processes(args) -> dict:
    """The per-repeat sums over ``args.processes`` side-by-side trainers (module docstring)."""
    cores = os.cpu_count() or 1
    threads = max(1, cores // args.processes)
    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(args.processes), ctx.Queue()
    procs = [ctx.Process(target=_worker, args=(args, threads, barrier, queue)) for _ in range(args.processes)]
    for p in procs:
        p.start()
    results = [queue.get() for _ in procs]
    for p in procs:
        p.join()
    errors = [r["error"] for r in results if "error" in r]
    if errors:
        raise SystemExit(f"amp_throughput: a trainer failed: {errors[0]}")
    out = {k: [sum(r[k][i] for r in results) for i in range(args.repeats)] for k in _cases(args)}
    out["update_share"] = [s for r in results for s in r["update_share"]]
    out["num_envs"], out["name"], out["threads_each"] = results[0]["num_envs"], results[0]["name"], threads
    for i in range(args.repeats):
        print(_repeat_line(out, i, _cases(args)) + f" (sum of {args.processes} trainers)", file=sys.stderr)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("experiment")
    parser.add_argument("--task", default="Pointing-K8-Cluster3-v0")
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--processes", type=int, default=1,
                        help="trainers side by side, cores/P threads each, as `pointing train --workers P` (default 1)")
    parser.add_argument("--set", action="append", default=[])
    parser.add_argument("--baseline", action="append", default=[],
                        help="KEY=VALUE on top of --set for a third case, the baseline to compare with")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    if args.processes < 1 or args.iterations < 1 or args.repeats < 1:
        parser.error("--processes, --iterations and --repeats must be at least 1")
    from common import write_json

    runs = measure(args) if args.processes == 1 else measure_processes(args)
    result = {k: statistics.median(runs[k]) for k in _cases(args)}
    result["ratio"] = result["amp_train"] / result["env_only"]
    if args.baseline:  # the per-repeat ratio: both measured back to back
        result["speedup"] = statistics.median(a / b for a, b in zip(runs["amp_train"], runs["baseline_train"]))
    result["update_share"] = statistics.median(runs["update_share"])
    result["processes"] = args.processes
    where = f"{runs['name']} on {args.task}, {runs['num_envs']} envs" + (
        f" per trainer, {args.processes} trainers side by side ({runs['threads_each']} thread(s) each)"
        if args.processes > 1 else "")
    print(f"env-only {result['env_only']:,.0f} env-steps/s, AMP training {result['amp_train']:,.0f} env-steps/s; "
          f"learning (the PPO and discriminator update) takes {100 * result['update_share']:.0f}% of the time, and "
          f"everything beyond stepping the env with the policy {100 * (1 - result['ratio']):.0f}% (the style reward, "
          f"storage, bookkeeping too); {where}")
    if args.baseline:
        print(f"baseline ({' '.join(args.baseline)}) {result['baseline_train']:,.0f} env-steps/s: AMP training is "
              f"{result['speedup']:.2f}× the baseline (median of the per-repeat ratios)")
    if args.out:
        write_json(args.out, {"args": vars(args), **result})
    return 0


if __name__ == "__main__":
    sys.exit(main())
