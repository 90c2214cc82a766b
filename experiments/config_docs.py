"""``docs/config.md``, generated from the code's own defaults (the one place they live).

    python -m experiments.config_docs > docs/config.md

``tests/test_config_docs.py`` fails when the file and the code disagree. Each table lists a config
class's fields with their type, default, the value the shipped AMP recipe (``experiments/recipes/amp.yaml``)
sets (MoGlow: ``experiments/moglow.yaml``), and the first sentence of the field's docstring.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import typing
from pathlib import Path

import yaml

RECIPE = Path(__file__).resolve().parent / "recipes" / "amp.yaml"
MOGLOW_YAML = Path(__file__).resolve().parent / "moglow.yaml"


def field_docs(cls) -> dict[str, str]:
    """{field: its docstring} of a dataclass whose fields are documented by a string after them."""
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body
    docs = {}
    for node, after in zip(body, body[1:] + [None]):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(after, ast.Expr) \
                and isinstance(after.value, ast.Constant) and isinstance(after.value.value, str):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _first_sentence(text: str) -> str:
    cut = text.find(". ")
    return (text if cut < 0 else text[:cut + 1]).replace("|", "\\|")


REPO = Path(__file__).resolve().parent.parent


def _type_name(kind) -> str:
    return (getattr(kind, "__name__", None) or str(kind).replace("typing.", "")).replace("|", "\\|")


def _value(v) -> str:
    if v is dataclasses.MISSING:
        return "—"
    if isinstance(v, (str, Path)) and Path(v).is_absolute() and Path(v).is_relative_to(REPO):
        v = str(Path(v).relative_to(REPO))  # the same page on every machine
    return f"`{v!r}`".replace("|", "\\|")


def dataclass_table(cls, recipe: dict, skip: tuple = ()) -> str:
    hints = typing.get_type_hints(cls)
    docs = field_docs(cls)
    rows = ["| field | type | default | recipe | meaning |", "|---|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        default = f.default if f.default is not dataclasses.MISSING else (
            f.default_factory() if f.default_factory is not dataclasses.MISSING else dataclasses.MISSING)
        shipped = _value(recipe[f.name]) if f.name in recipe else ""
        rows.append(f"| `{f.name}` | {_type_name(hints[f.name])} | {_value(default)} | {shipped} | "
                    f"{_first_sentence(docs.get(f.name, ''))} |")
    return "\n".join(rows)


def experiment_table(recipe: dict) -> str:
    from experiments.amp_config import DEFAULTS

    rows = ["| key | default | recipe |", "|---|---|---|"]
    for key, value in DEFAULTS.items():
        if isinstance(value, dict):
            for sub, v in value.items():
                if sub == "amp_cfg":
                    continue
                shipped = recipe.get(key, {}).get(sub, "") if isinstance(recipe.get(key), dict) else ""
                rows.append(f"| `{key}.{sub}` | {_value(v)} | {_value(shipped) if shipped != '' else ''} |")
            for sub, v in (recipe.get(key) or {}).items():
                if sub not in value and sub != "amp_cfg" and key != "env":
                    rows.append(f"| `{key}.{sub}` | (rsl-rl's) | {_value(v)} |")
        else:
            shipped = recipe.get(key, "")
            rows.append(f"| `{key}` | {_value(value)} | {_value(shipped) if shipped != '' else ''} |")
    return "\n".join(rows)


def moglow_table(shipped: dict) -> str:
    from experiments.moglow_config import KEY_DOCS, MOGLOW_DEFAULTS

    rows = ["| key | default | moglow.yaml | meaning |", "|---|---|---|---|"]
    for key, value in MOGLOW_DEFAULTS.items():
        mine = "" if key not in shipped or isinstance(shipped[key], dict) else _value(shipped[key])
        rows.append(f"| `{key}` | {_value(value)} | {mine} | {KEY_DOCS[key]} |")
    return "\n".join(rows)


def config_reference() -> str:
    """The text of docs/config.md."""
    from pointing_task.config import PointingEnvCfg
    from rsl_amp import AMPConfig

    from moglow.data import WindowSpec
    from moglow.model import MoGlowConfig

    recipe = yaml.safe_load(RECIPE.read_text())
    moglow = yaml.safe_load(MOGLOW_YAML.read_text())
    return "\n".join([
        "# Configuration reference (generated: `python -m experiments.config_docs > docs/config.md`)",
        "",
        "Every default lives in the code; this page is generated from it, and `tests/test_config_docs.py`",
        "fails when they disagree. *recipe* is what `experiments/recipes/amp.yaml` (the shipped AMP",
        "recipe, which every AMP experiment extends) sets; an experiment may override it.",
        "",
        "## Experiment (`experiments/amp_config.py`, top level of an AMP YAML)",
        "",
        experiment_table(recipe),
        "",
        "PPO keys not listed take rsl-rl's own defaults (`rsl_rl.algorithms.PPO`).",
        "",
        "## Environment (`env:`, `pointing_task.config.PointingEnvCfg`)",
        "",
        dataclass_table(PointingEnvCfg, recipe.get("env", {})),
        "",
        "## AMP (`algorithm.amp_cfg:`, `rsl_amp.AMPConfig`)",
        "",
        dataclass_table(AMPConfig, recipe.get("algorithm", {}).get("amp_cfg", {}), skip=("amp_dim", "amp_steps")),
        "",
        "## MoGlow experiment (`experiments/moglow_config.py`, `model: moglow`)",
        "",
        "The *recipe* column here is what `experiments/moglow.yaml` sets.",
        "",
        moglow_table(moglow),
        "",
        "### `moglow:` (`moglow.model.MoGlowConfig`)",
        "",
        dataclass_table(MoGlowConfig, moglow.get("moglow", {})),
        "",
        "### `windows:` (`moglow.data.WindowSpec`)",
        "",
        dataclass_table(WindowSpec, moglow.get("windows", {})),
        "",
    ])


if __name__ == "__main__":
    print(config_reference(), end="")
