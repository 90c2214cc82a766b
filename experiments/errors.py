"""The experiments layer's leaf module: its error types, its progress printer and the code's commit.
Everything else in ``experiments`` may import it; it imports nothing of the project."""

from __future__ import annotations

import functools
import subprocess
import sys
from pathlib import Path


class ExperimentError(ValueError):
    """A bad experiment file or override."""


class CommandError(Exception):
    """A user-facing failure: printed as one line, exit status 2."""


def progress_printer(label: str):
    """A ``(done, total)`` callback printing ``label: done/total`` to stderr about ten times."""
    def report(done: int, total: int) -> None:
        if done == total or done % max(1, total // 10) == 0:
            print(f"{label}: {done}/{total}", file=sys.stderr, flush=True)
    return report


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """HEAD when this process first asks (before its first training): the code it loaded, even if a
    commit is made while it trains."""
    try:
        where = Path(__file__).parent
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=where).stdout.strip()
        changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                                 text=True, check=True, cwd=where).stdout.strip()
        return head + ("-dirty" if changed else "")  # tracked files edited since HEAD: not HEAD's code
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
