"""The MoGlow experiment's keys (``experiments/moglow.yaml``; documented in ``experiments/moglow_train.py``):
defaults, and the strict check that names a bad key or value."""

from __future__ import annotations

import copy
import dataclasses

from experiments.errors import ExperimentError

MOGLOW_DEFAULTS = {
    "name": "moglow", "model": "moglow", "steps": 2000, "batch_size": 32, "seed": 0, "learning_rate": 1e-3,
    "warmup_steps": 500, "min_learning_rate": 1e-4, "validate_every": 200, "patience": 0, "threads": 2,
    "temperature": 1.0, "select_by": "val_r_pt",
    "moglow": {}, "windows": {}, "dataset": None,
}
SELECT_BY = ("val_r_pt", "val_nll")


def load_moglow_experiment(raw: dict, where: str) -> dict:
    """The MoGlow experiment dict: defaults merged, every key and value checked."""
    from moglow.model import MoGlowConfig
    from moglow.data import WindowSpec

    unknown = sorted(set(raw) - set(MOGLOW_DEFAULTS))
    if unknown:
        raise ExperimentError(f"{where}: unknown key {unknown[0]!r}; allowed: {sorted(MOGLOW_DEFAULTS)}")
    exp = {**copy.deepcopy(MOGLOW_DEFAULTS), **copy.deepcopy(raw)}
    for key, cls in (("moglow", MoGlowConfig), ("windows", WindowSpec)):
        if not isinstance(exp[key], dict):
            raise ExperimentError(f"{where}: {key} must be a mapping")
        fields = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(exp[key]) - fields)
        if bad:
            raise ExperimentError(f"{where}: unknown key {key}.{bad[0]!r}; allowed: {sorted(fields)}")
        try:
            cls(**exp[key])
        except (TypeError, ValueError) as e:
            raise ExperimentError(f"{where}: {e}") from None
    for key in ("steps", "batch_size", "validate_every", "threads"):
        if not isinstance(exp[key], int) or isinstance(exp[key], bool) or exp[key] < 1:
            raise ExperimentError(f"{where}: {key} must be a positive integer, got {exp[key]!r}")
    if not isinstance(exp["patience"], int) or isinstance(exp["patience"], bool) or exp["patience"] < 0:
        raise ExperimentError(f"{where}: patience must be an integer ≥ 0, got {exp['patience']!r}")
    if not isinstance(exp["warmup_steps"], int) or isinstance(exp["warmup_steps"], bool) or exp["warmup_steps"] < 1:
        raise ExperimentError(f"{where}: warmup_steps must be a positive integer, got {exp['warmup_steps']!r}")
    for key in ("learning_rate", "min_learning_rate", "temperature"):
        if not isinstance(exp[key], (int, float)) or isinstance(exp[key], bool) or not exp[key] > 0:
            raise ExperimentError(f"{where}: {key} must be a positive number, got {exp[key]!r}")
    if exp["select_by"] not in SELECT_BY:
        raise ExperimentError(f"{where}: select_by must be one of {SELECT_BY}, got {exp['select_by']!r}")
    if not isinstance(exp["name"], str) or not exp["name"]:
        raise ExperimentError(f"{where}: 'name' (a string) is required")
    import re

    from experiments.amp_config import NAME_PATTERN

    if not re.match(NAME_PATTERN, exp["name"]):
        raise ExperimentError(f"{where}: name: must be a plain folder name (letters, digits, '_', '.', '-'; no path), "
                              f"got {exp['name']!r}")
    return exp
