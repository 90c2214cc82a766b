"""Typed experiment schemas: the pieces every experiment kind builds its strict pydantic model from,
and the one-line error that names the first bad value by its dotted path."""

from __future__ import annotations

import dataclasses

from experiments.errors import ExperimentError

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
"""A run name is a plain folder name (no path separators, no ``..``): runs stay under ``--out``."""


def strict_model(name: str, fields: dict):
    """A pydantic model of ``fields`` ({key: (type, default)}) that forbids unknown keys and coerces
    nothing (an int is still a float; a string is never a number or a bool)."""
    import pydantic

    return pydantic.create_model(name, __config__=pydantic.ConfigDict(extra="forbid", strict=True), **fields)


def dataclass_fields(cls, skip: tuple = ()) -> dict:
    """{field: (annotation | None, None)} of a config dataclass, every field optional (overrides)."""
    import typing

    hints = typing.get_type_hints(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        kind = hints[f.name]
        if kind is tuple:  # a YAML sequence (hidden_dims)
            kind = list[int]
        out[f.name] = (kind | None, None)
    return out


def type_error_line(error, where: str) -> str:
    """One line for a pydantic ValidationError: the first problem's dotted path, what was wrong, the value."""
    first = error.errors()[0]
    path = ".".join(str(p) for p in first["loc"])
    got = first.get("input")
    msg = first["msg"][:1].lower() + first["msg"][1:]
    if first["type"] == "string_pattern_mismatch" and path == "name":
        msg = "must be a plain folder name (letters, digits, '_', '.', '-'; no path)"
    if first["type"] == "extra_forbidden":
        msg = "unknown key"
    hint = ""
    if isinstance(got, str) and first["type"] in ("float_type", "int_type"):
        try:
            float(got)
            hint = (" (YAML reads an exponent without a dot as text: write 2.0e-5)" if "e" in got.lower()
                    else " (a quoted number is text in YAML)")
        except ValueError:
            pass
    return f"{where}: {path}: {msg}, got {got!r}{hint}"


def validate(model, exp: dict, where: str) -> None:
    """Every value of a merged experiment has its declared type (one line naming the first that has not)."""
    import pydantic

    try:
        model.model_validate(exp)
    except pydantic.ValidationError as e:
        raise ExperimentError(type_error_line(e, where)) from None
