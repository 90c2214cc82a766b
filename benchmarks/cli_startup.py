"""How fast the CLI answers: the median wall-clock of ``pointing --help``, of a usage error
(``pointing point a b c``) and of a bare ``python -c pass`` (the interpreter's own start, for the
ratio), over ``--runs`` runs each, interleaved so that machine noise hits all alike.

    python benchmarks/cli_startup.py [--runs 9] [--out benchmarks/results/cli_startup.json]

Imports are lazy: ``--help`` and every usage error load argparse and the experiment list, not
numpy, torch, mujoco or matplotlib (docs/learner.md; issue 15 asks for a median under 1 s).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from common import write_json

COMMANDS = {"python -c pass": [sys.executable, "-c", "pass"],
            "pointing --help": [sys.executable, "-m", "experiments.cli", "--help"],
            "pointing point a b c": [sys.executable, "-m", "experiments.cli", "point", "a", "b", "c"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=9)
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    root = Path(__file__).resolve().parent.parent
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.runs):
        for name, cmd in COMMANDS.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, cwd=root, capture_output=True)
            times[name].append(time.perf_counter() - t0)
    base = statistics.median(times["python -c pass"])
    result = {name: {"median_s": statistics.median(v), "max_s": max(v), "ratio_to_bare_python": statistics.median(v) / base}
              for name, v in times.items()}
    result["runs"] = args.runs
    print(json.dumps(result, indent=1))
    if args.out:
        write_json(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
