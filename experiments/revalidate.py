"""Choose a finished AMP run's kept iterations again, under another validation, from the checkpoints
the training saved (``pointing revalidate RUN --set validation_region_fraction=1``).

Validation only chooses: it rolls out the deterministic policy in an env of its own and never feeds
the learner (experiments/validation.py), so the policy, critic and discriminator at every
``model_<it>.pt`` are what a training under the new validation would have had too. What differs is
which of them is kept. Here every saved checkpoint and the current ``policy.pt`` of a task folder
perform one gesture per target of the new validation, and the best gesture score becomes the
folder's ``policy.pt``. (In training the validation runs at iterations ``k·validate_every − 1``; the
checkpoints are saved every ``save_interval`` iterations, one update later.)

``train.json`` records it: ``kept`` and ``kept_iteration`` become the new choice (with the
discriminator statistics of the nearest in-training validation at or before it), and
``revalidation`` holds the validation's settings, the previous kept iteration and every candidate's
scores. ``config.yaml``'s experiment gets the new settings, so that the run says which validation
chose its policies. A mirror twin (``mirror_clusters``) is rewritten from its source. Each file is
written atomically; a run interrupted between two files is made whole by running the command again
(it is deterministic).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import torch
import yaml

from experiments.errors import ExperimentError
from pointing_task.run_folder import POLICY_FILE

KEYS = ("validation_targets", "validation_region_fraction")
"""The experiment keys a revalidation may change: which targets validate, and how many."""


def revalidation_overrides(pairs: list[str]) -> dict:
    """``key=value`` pairs (values parsed as YAML) → {key: value}, each checked against :data:`KEYS`
    and the experiment schema's types."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or key not in KEYS:
            raise ExperimentError(f"--set {pair!r}: revalidate changes only {', '.join(KEYS)} (key=value)")
        out[key] = yaml.safe_load(value)
    if not out:
        raise ExperimentError(f"revalidate: nothing to change; --set one of {', '.join(KEYS)}")
    from typing import Annotated

    import pydantic

    from experiments.amp_config import experiment_model

    fields = experiment_model().model_fields
    for key, value in out.items():  # against the experiment schema's type of the key
        kind, rules = fields[key].annotation, fields[key].metadata
        try:
            pydantic.TypeAdapter(Annotated[kind, *rules] if rules else kind).validate_python(value)
        except pydantic.ValidationError as e:
            raise ExperimentError(f"--set {key}={value!r}: {e.errors()[0]['msg']}") from None
    return out


def task_folders(run: str | Path) -> list[Path]:
    """The trained (non-twin) task folders of a run: a task folder, an experiment's run folder, or a
    multi-seed run's every seed."""
    from pointing_task.run_folder import RunFolder

    run = Path(run)
    if (run / "config.yaml").is_file() and (run / "train.json").is_file():
        folders = [run]
    else:
        folder = RunFolder(run)
        seeds = folder.seed_folders() if folder.is_multi_seed() else [run]
        folders = [t for seed in seeds for t in RunFolder(seed).task_folders().values()]
    if not folders:
        raise ExperimentError(f"{run}: no trained policy here (a task folder, a run folder or a multi-seed run)")
    for f in folders:
        if not (f / "train.json").is_file() or not (f / POLICY_FILE).is_file():
            raise ExperimentError(f"{f}: not finished (no train.json or policy.pt); revalidate a finished run")
    return [f for f in folders if "mirror_of" not in yaml.safe_load((f / "config.yaml").read_text())]


def _candidates(folder: Path, kept_iteration: int) -> list[tuple[int, Path]]:
    """(iteration, file) of the current policy.pt, then of every saved checkpoint."""
    from pointing_task.evaluation.policy import checkpoint_iteration, model_checkpoints

    ckpts = model_checkpoints(folder)
    if not ckpts:
        raise ExperimentError(f"{folder}: no model_<it>.pt checkpoints to choose from (a shipped folder keeps "
                              "only policy.pt; revalidate the training's run folder)")
    return [(kept_iteration, folder / POLICY_FILE)] + [(checkpoint_iteration(c), c) for c in ckpts]


def revalidate_task(folder: Path, overrides: dict, progress: Callable[[str], None] | None = None) -> dict:
    """Revalidate one task folder (module docstring); returns its ``revalidation`` record."""
    from experiments.train import _write_actor, write_twins
    from experiments.validation import PolicyValidator
    from motions.clip import atomic_write_bytes
    from pointing_task.evaluation.policy import load_actor, rollout_motions

    config = yaml.safe_load((folder / "config.yaml").read_text())
    facts = json.loads((folder / "train.json").read_text())
    exp = {**config["experiment"], **overrides}
    settings = {k: exp.get(k) for k in KEYS}
    torch.set_num_threads(1)
    validator = PolicyValidator(config["task"], exp, exp["validation_targets"])
    previous = int(torch.load(folder / POLICY_FILE, weights_only=False, map_location="cpu")["iter"])
    rows = []
    for iteration, path in _candidates(folder, previous):
        policy = load_actor(folder, validator.env, path)
        scores = validator.score(rollout_motions(policy, validator.env, validator.targets))
        rows.append({"iteration": iteration, "file": path.name, **scores})
        if progress is not None:
            progress(f"{folder.name} {path.name}: score {scores['score']:.4f}, r_pt {scores['mean_r_pt']:.4f}")
    best = max(rows, key=lambda r: r["score"])  # the first of equals: the previous kept policy
    state = torch.load(folder / best["file"], weights_only=False, map_location="cpu")["actor_state_dict"]
    before = [v for v in facts.get("validations", []) if v["iteration"] <= best["iteration"]]
    disc = {k: v for k, v in (before[-1] if before else {}).items() if k.startswith("amp_")}
    record = {**settings, "previous_kept_iteration": previous,
              "kept_iteration": best["iteration"], "candidates": rows}
    kept = {k: v for k, v in best.items() if k != "file"}
    facts = {**facts, "kept_iteration": best["iteration"], "kept": {**kept, **disc}, "revalidation": record}
    config = {**config, "experiment": {**config["experiment"], **settings}}
    _write_actor(folder / POLICY_FILE, state, best["iteration"])
    atomic_write_bytes(folder / "config.yaml", yaml.safe_dump(config, sort_keys=False).encode())
    atomic_write_bytes(folder / "train.json", (json.dumps(facts, indent=1) + "\n").encode())
    write_twins(config["experiment"], config["task"], folder)
    return record


def revalidate_run(run: str | Path, overrides: dict, progress: Callable[[str], None] | None = None) -> dict:
    """Revalidate every trained task folder of ``run``: {folder: its revalidation record}."""
    return {str(f): revalidate_task(f, overrides, progress) for f in task_folders(run)}
