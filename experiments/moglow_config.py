"""The MoGlow experiment's keys (``experiments/moglow.yaml``; documented in ``experiments/moglow_train.py``):
defaults, and the typed strict check that names a bad key or value by its dotted path."""

from __future__ import annotations

import copy
import functools

from experiments.errors import ExperimentError
from experiments.schema import NAME_PATTERN, dataclass_fields, strict_model, validate

KEY_DOCS = {
    "name": "run folder name", "model": "selects the MoGlow kind", "steps": "Adam steps",
    "batch_size": "windows per step", "seed": "model initialisation and batch sampling",
    "learning_rate": "Noam peak: linear warm-up, then ∝ step^-0.5", "warmup_steps": "steps of the warm-up",
    "min_learning_rate": "floor of the Noam decay", "validate_every": "steps between validations (the best is kept)",
    "validation_targets": "gestures per validation (experiments/validation.py)",
    "patience": "stop after this many validations without a new best (0: never)", "threads": "torch threads",
    "temperature": "sampling temperature of the evaluation system",
    "moglow": "moglow.model.MoGlowConfig fields", "windows": "moglow.data.WindowSpec fields",
    "dataset": "dataset folder (None: the shipped one)",
}
"""What each top-level key means (docs/config.md)."""

MOGLOW_DEFAULTS = {
    "name": "moglow", "model": "moglow", "steps": 2000, "batch_size": 32, "seed": 0, "learning_rate": 1e-3,
    "warmup_steps": 500, "min_learning_rate": 1e-4, "validate_every": 200, "validation_targets": 64,
    "patience": 0, "threads": 2, "temperature": 1.0, "moglow": {}, "windows": {}, "dataset": None,
}


@functools.lru_cache(maxsize=1)
def experiment_model():
    """The typed schema of a MoGlow experiment (after defaults are merged)."""
    from typing import Literal

    import pydantic

    from moglow.data import WindowSpec
    from moglow.model import MoGlowConfig

    positive_int, positive = (pydantic.PositiveInt, ...), (pydantic.PositiveFloat, ...)
    return strict_model("experiment", {
        "name": (pydantic.constr(pattern=NAME_PATTERN), ...), "model": (Literal["moglow"], ...),
        "steps": positive_int, "batch_size": positive_int, "seed": (pydantic.NonNegativeInt, ...),
        "learning_rate": positive, "warmup_steps": positive_int, "min_learning_rate": positive,
        "validate_every": positive_int, "validation_targets": positive_int,
        "patience": (pydantic.NonNegativeInt, ...), "threads": positive_int, "temperature": positive,
        "moglow": (strict_model("moglow", dataclass_fields(MoGlowConfig)), ...),
        "windows": (strict_model("windows", dataclass_fields(WindowSpec)), ...),
        "dataset": (str | None, None)})


def load_moglow_experiment(raw: dict, where: str) -> dict:
    """The MoGlow experiment dict: defaults merged, every key, type and value checked."""
    from moglow.data import WindowSpec
    from moglow.model import MoGlowConfig

    unknown = sorted(set(raw) - set(MOGLOW_DEFAULTS))
    if unknown:
        hint = (" (every learner now keeps the step with the best validation score: experiments/validation.py)"
                if unknown[0] == "select_by" else "")
        raise ExperimentError(f"{where}: unknown key {unknown[0]!r}; allowed: {sorted(MOGLOW_DEFAULTS)}{hint}")
    exp = {**copy.deepcopy(MOGLOW_DEFAULTS), **copy.deepcopy(raw)}
    validate(experiment_model(), exp, where)
    for key, cls in (("moglow", MoGlowConfig), ("windows", WindowSpec)):
        try:
            cls(**exp[key])  # the dataclasses' own range checks
        except (TypeError, ValueError) as e:
            raise ExperimentError(f"{where}: {key}: {e}") from None
    return exp
