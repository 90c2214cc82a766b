"""Objective evaluation of pointing systems (paper §Objective evaluation, and more).

``load_system(name, **options).generate(targets)`` → motions; ``pointing_accuracy`` (the paper's
metric); the 1000-point spherical grid; KDE density vs accuracy (Spearman); a simulated referential
game; objective naturalness; ``evaluate`` writes it all; ``report`` turns it into a PDF.
"""

import importlib

_EXPORTS = {"Accuracy": "accuracy", "pointing_accuracy": "accuracy", "spherical_grid": "accuracy",
            "Motion": "systems", "System": "systems", "list_systems": "systems", "load_system": "systems",
            "register_system": "systems"}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """The package's names, imported on first use (``import pointing_task.evaluation.defaults`` stays light)."""
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
