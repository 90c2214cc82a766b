"""The evaluation's sizes, in one place (the paper's): ``evaluate()`` and the CLI both read them."""

GRID_PER_AXIS = 10
"""Points per axis of the spherical grid (10 → 1000 targets)."""
REFERENTIAL_TARGETS = 100
"""Trials of the referential game per condition."""
OBSERVERS = 20
"""Simulated observers per condition."""
