"""Does a policy's hold sag follow its phase input? Roll it out twice on its own clips' targets.

A retracting AMP policy lowers its pointing wrist through the clip's hold with the forearm kept on
the target (docs/learner.md, "The hold sags"), where the clips hold still. The policy sees the
clip's phase p = t / T_clip (``phase_input``). This probe rolls the deterministic policy of a trained
task folder out on targets drawn from its task's clips (each with its own clip for timing and start
pose, ± 5 cm), once as it is and once with the phase input held at its value at the clip's hold
start for the rest of the hold; after the hold it runs as trained. It prints the median over the
gestures of the pointing wrist's speed in the hold (forward differences at the control rate, from
0.1 s after the hold starts to its end) and of the wrist's height change over that span. A sag
that vanishes with the phase frozen is driven by the phase: the policy moves its arm as time
passes, not because the physics or its own state pull it down.

    python benchmarks/hold_phase_probe.py RUN_TASK_FOLDER [--gestures 64] [--seed 0] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch
from common import write_json


def rollout(policy, env, clips: np.ndarray, targets: np.ndarray, freeze: bool) -> tuple[float, float]:
    """(median hold speed m/s, median height change m) of the pointing wrist over the clips' holds."""
    col = 0
    for name, size in env.observation_layout:
        if name == "phase":
            break
        col += size
    else:
        raise SystemExit("the policy has no phase input (phase_input: false): nothing to freeze")
    n, lib = len(clips), env.library
    start, end = env._hold[1][clips], env._hold[2][clips]  # the clips' hold, seconds
    wrist = np.array([env.model.site(f"{lib.hands[c]}_wrist").id for c in clips])
    obs = env.reset_to(targets, clip_ids=clips)
    frozen = obs["policy"][:, col].clone()
    path = []
    for step in range(int(env.clip_steps.max())):
        t = step * env.step_dt
        if freeze:
            before = torch.from_numpy(t < start)
            frozen[before] = obs["policy"][before, col]  # the last value before the hold
            hold = torch.from_numpy((t >= start) & (t < end))
            obs["policy"][hold, col] = frozen[hold]
        path.append(env.site_positions[np.arange(n), wrist].copy())
        with torch.inference_mode():
            actions = policy(obs)
        obs = env.step(actions)[0]  # outside inference mode: the next phase is edited in place
    path = np.array(path)  # (T, n, 3)
    speed = np.linalg.norm(np.diff(path, axis=0), axis=2) / env.step_dt
    time = np.arange(len(speed)) * env.step_dt
    speeds, drops = [], []
    for i in range(n):
        span = np.flatnonzero((time >= start[i] + 0.1) & (time < end[i]))
        if len(span) > 2:
            speeds.append(np.median(speed[span, i]))
            drops.append(path[span[-1], i, 2] - path[span[0], i, 2])
    return float(np.median(speeds)), float(np.median(drops))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", help="a trained task folder (config.yaml and policy.pt)")
    parser.add_argument("--gestures", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="write the figures as JSON here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from pointing_task.evaluation.policy import load_policy

    policy, env = load_policy(args.run, args.gestures)
    rng = np.random.default_rng(args.seed)
    clips = rng.integers(env.library.num_clips, size=args.gestures)
    targets = env.library.targets[clips] + rng.uniform(-0.05, 0.05, size=(args.gestures, 3))
    rows = {}
    for label, freeze in (("as trained", False), ("phase frozen in the hold", True)):
        speed, drop = rollout(policy, env, clips, targets, freeze)
        rows[label] = {"hold_speed_median_mps": speed, "hold_height_change_median_m": drop}
        print(f"{label:26s} hold speed {speed:.3f} m/s, wrist height change {100 * drop:+.1f} cm")
    if args.out:
        write_json(args.out, {"run": args.run, "gestures": args.gestures, "seed": args.seed, **rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
