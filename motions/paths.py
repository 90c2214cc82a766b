"""Where the shipped data lives (a leaf: the CLI reads it to print its defaults without loading numpy)."""

from pathlib import Path

DEFAULT_DATASET = Path(__file__).resolve().parent / "synthetic"
"""The shipped synthetic dataset (``motions/synthetic``)."""
