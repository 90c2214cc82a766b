"""Objective evaluation of pointing systems (paper §Objective evaluation, and more).

``load_system(name, **options).generate(targets)`` → motions; ``pointing_accuracy`` (the paper's
metric); the 1000-point spherical grid; KDE density vs accuracy (Spearman); a simulated referential
game; objective naturalness; ``evaluate`` writes it all; ``report`` turns it into a PDF.
"""

from pointing_task.evaluation.accuracy import Accuracy, pointing_accuracy, spherical_grid
from pointing_task.evaluation.systems import Motion, System, list_systems, load_system, register_system

__all__ = ["Accuracy", "Motion", "System", "list_systems", "load_system", "pointing_accuracy", "register_system",
           "spherical_grid"]
