"""When each policy of a training run learned to point, and when it also learned to retract.

Every ``validate_every`` iterations the validator records the deterministic policy's mean r_pt and
retracted fraction (train.json's ``validations``; experiments/validation.py). From those records this
prints, per task folder: the first validation at which the policy points (mean r_pt ≥ ``--points``),
the first at which it points and retracts (also retracted fraction ≥ ``--retracts``), the lag between
the two (iterations spent pointing without coming back), and the kept iteration and score. A policy
that points but stops short of rest for hundreds of iterations shows as a long lag, which the kept
score alone does not show (it is read at the end).

    python benchmarks/learning_milestones.py RUN [RUN ...] [--points 0.55] [--retracts 0.9] [--out FILE.json]

RUN is a run folder (every seed's tasks of a multi-seed run), one seed folder of it, or one task folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def milestones(validations: list[dict], points: float, retracts: float) -> dict:
    """The first validation iteration with mean r_pt ≥ ``points`` (``pointing``), the first with that
    and retracted fraction ≥ ``retracts`` (``complete``), and ``lag`` = complete − pointing; None
    where a milestone is never reached."""
    pointing = next((v["iteration"] for v in validations if v["mean_r_pt"] >= points), None)
    complete = next((v["iteration"] for v in validations
                     if v["mean_r_pt"] >= points and v["retracted_fraction"] >= retracts), None)
    lag = complete - pointing if pointing is not None and complete is not None else None
    return {"pointing": pointing, "complete": complete, "lag": lag}


def task_records(run: Path) -> list[tuple[str, dict]]:
    """(name relative to ``run``, train.json) of every task folder of ``run`` (a run folder, one seed
    folder of it, or one task folder) whose train.json has validation records, sorted by name; a mirrored
    twin (``mirror_of``: its source's records, mirrored at save) is left out."""
    from pointing_task.run_folder import FACTS_FILE, RunFolder

    if (run / FACTS_FILE).is_file():  # one task folder
        tasks = {run.name: run}
    else:
        folder = RunFolder(run)
        seeds = folder.seed_folders() if folder.is_multi_seed() else [run]
        tasks = {task.relative_to(run).as_posix(): task
                 for seed in seeds for task in RunFolder(seed).task_folders().values()}
    out = []
    for name, task in sorted(tasks.items()):
        if (task / FACTS_FILE).is_file():  # a task still training has no train.json yet
            facts = json.loads((task / FACTS_FILE).read_text())
            if facts.get("validations") and not facts.get("mirror_of"):
                out.append((name, facts))
    return out


def _iteration(value) -> str:
    return "never" if value is None else str(value)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run folders or task folders of `pointing train`")
    parser.add_argument("--points", type=float, default=0.55, help="mean r_pt that counts as pointing")
    parser.add_argument("--retracts", type=float, default=0.9, help="retracted fraction that counts as retracting")
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    rows = []
    for run in map(Path, args.runs):
        if not run.is_dir():
            print(f"error: {run} is not a folder", file=sys.stderr)
            return 2
        records = task_records(run)
        if not records:
            print(f"error: {run} has no train.json with validation records (train with validate_every > 0)",
                  file=sys.stderr)
            return 2
        for name, facts in records:
            row = {"run": str(run), "task": name, **milestones(facts["validations"], args.points, args.retracts),
                   "kept_iteration": facts.get("kept_iteration"), "kept_score": facts.get("kept", {}).get("score")}
            rows.append(row)
            score = "" if row["kept_score"] is None else f", kept {row['kept_iteration']} at score {row['kept_score']:.3f}"
            print(f"{run}/{name}: points at {_iteration(row['pointing'])}, retracts too at "
                  f"{_iteration(row['complete'])} (lag {_iteration(row['lag'])}){score}")
    if args.out:
        from common import write_json

        write_json(args.out, {"points": args.points, "retracts": args.retracts, "tasks": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
