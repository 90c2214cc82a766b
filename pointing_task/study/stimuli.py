"""Stimuli of the perceptual study: every system's gesture for every test target, ready for the browser.

The test targets and their distractors are the evaluation module's referential sampler
(:func:`pointing_task.evaluation.referential.sample_trials`: the training targets' half-cylinder,
two distractors 20–40 cm from each target), so the study and the simulated game share one design.
Each motion is resampled to ``fps`` and stored as keypoints in integer millimetres (world frame:
x forward of the character, y to its left, z up; the page converts to three.js's y-up frame).

Folder layout (written to a temporary folder, then renamed into place)::

    OUT/manifest.json            format, systems, targets, distractors, keypoints, bones, provenance
    OUT/<system>/<index>.json    {"fps", "hand", "frames", "keypoints_mm": [[x, y, z] × K] × T}
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from motions.clip import replace_folder, staging_folder
from motions.dataset import DEFAULT_DATASET, load_dataset
from motions.humanoid import keypoint_names
from motions.kinematics import full_body_kinematics
from pointing_task.evaluation.accuracy import cylinder_ranges
from pointing_task.evaluation.referential import CONDITIONS, observer_eye, sample_trials
from pointing_task.evaluation.paper import PAPER_SYSTEMS  # noqa: F401  (re-exported: the paper's VR study systems)
from pointing_task.evaluation.systems import Motion, load_system

STIMULI_FORMAT = "pointing-amp-stimuli"
STIMULI_VERSION = 1
MANIFEST = "manifest.json"
EXPORT_FPS = 30.0
BONES = (("pelvis", "spine"), ("spine", "chest"), ("chest", "neck"), ("neck", "head"),
         ("chest", "right_shoulder"), ("right_shoulder", "right_elbow"), ("right_elbow", "right_wrist"),
         ("right_wrist", "right_index_tip"), ("chest", "left_shoulder"), ("left_shoulder", "left_elbow"),
         ("left_elbow", "left_wrist"), ("left_wrist", "left_index_tip"), ("pelvis", "right_hip"),
         ("right_hip", "right_knee"), ("right_knee", "right_ankle"), ("right_ankle", "right_toe"),
         ("pelvis", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_ankle"), ("left_ankle", "left_toe"))
"""Limbs the page draws as capsules between keypoints (the clip format's keypoint names)."""


class StimuliError(ValueError):
    """A stimuli folder that is missing, malformed or does not hold what was asked for."""


def resample(keypoints: np.ndarray, fps: float, new_fps: float) -> np.ndarray:
    """(T, K, 3) at ``fps`` → (T', K, 3) at ``new_fps`` by linear interpolation (same duration)."""
    duration = (len(keypoints) - 1) / fps
    frames = int(round(duration * new_fps)) + 1
    t_old = np.arange(len(keypoints)) / fps
    t_new = np.minimum(np.arange(frames) / new_fps, t_old[-1])
    flat = keypoints.reshape(len(keypoints), -1)
    out = np.stack([np.interp(t_new, t_old, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape(frames, *keypoints.shape[1:])


def motion_record(motion: Motion, names: Sequence[str], fps: float = EXPORT_FPS) -> dict:
    """The JSON record of one gesture: keypoints in the order ``names`` (systems order them
    differently), integer millimetres, at ``fps``."""
    keypoints, have = np.asarray(motion.keypoints, dtype=np.float64), list(motion.keypoint_names)
    if any(n not in have for n in names) and motion.qpos is not None:
        # upper-body policies report the arm and trunk only: the legs come from the full-body qpos
        fk = full_body_kinematics()
        keypoints, have = fk.keypoints(np.asarray(motion.qpos)), list(fk.keypoint_names)
    missing = [n for n in names if n not in have]
    if missing:
        raise StimuliError(f"the motion has no keypoints {missing} (and no qpos to compute them)")
    kp = resample(keypoints[:, [have.index(n) for n in names]], motion.fps, fps)
    return {"fps": fps, "hand": motion.hand, "frames": int(len(kp)),
            "keypoints_mm": np.rint(kp * 1000.0).astype(int).tolist()}


def record_motion(record: dict, keypoint_names: Sequence[str]) -> Motion:
    """Inverse of :func:`motion_record` (millimetre precision)."""
    kp = np.asarray(record["keypoints_mm"], dtype=np.float64) / 1000.0
    return Motion(kp, tuple(keypoint_names), float(record["fps"]), record["hand"])


def view_eye(condition: str, hand: str) -> list[float]:
    """The participant's eye position (world metres) in a condition: the evaluation's observers."""
    return observer_eye(condition, hand).tolist()


def export_stimuli(systems: Sequence[str], out: str | os.PathLike, num_targets: int = 100, seed: int = 0,
                   dataset: str | os.PathLike = DEFAULT_DATASET, fps: float = EXPORT_FPS,
                   progress: Callable[[str], None] | None = None) -> dict:
    """Generate and write the stimuli folder; return its manifest.

    Args:
        systems: evaluation-module system names (``pointing eval`` names).
        out: the folder to write (must not exist).
        num_targets: test targets (the paper: 100).
        seed: seed of the target and distractor sampling.
    """
    out = Path(out)
    if out.exists():
        raise FileExistsError(f"{out} exists; choose a new folder or remove it")
    if num_targets < 1:
        raise StimuliError(f"num_targets must be ≥ 1, got {num_targets}")
    if len(set(systems)) != len(systems) or not systems:
        raise StimuliError(f"systems must be distinct and non-empty, got {list(systems)}")
    built = [load_system(name) for name in systems]  # fails early on an unknown name
    ds = load_dataset(dataset)
    targets, distractors = sample_trials(num_targets, cylinder_ranges(ds.targets("train")),
                                         np.random.default_rng(seed))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(out)
    try:
        about, accuracy, names = {}, {}, keypoint_names("full_body")  # one order for every system
        for system in built:
            motions = system.generate(targets)
            (tmp / system.name).mkdir()
            for i, m in enumerate(motions):
                (tmp / system.name / f"{i:03d}.json").write_text(json.dumps(motion_record(m, names, fps),
                                                                            separators=(",", ":")))
            accuracy[system.name] = [round(m.accuracy(t).r_pt, 4) for m, t in zip(motions, targets)]
            about[system.name] = {"kind": system.kind, **system.describe()}
            if progress:
                progress(f"{system.name}: {len(motions)} stimuli")
        manifest = {
            "format": STIMULI_FORMAT, "format_version": STIMULI_VERSION,
            "systems": list(systems), "num_targets": num_targets, "seed": seed, "fps": fps,
            "targets": np.round(targets, 4).tolist(), "distractors": np.round(distractors, 4).tolist(),
            "keypoint_names": list(names), "bones": [list(b) for b in BONES if set(b) <= set(names)],
            "conditions": list(CONDITIONS),
            "r_pt": accuracy, "about": about,
            "dataset": {"root": str(ds.root), "source": ds.manifest.get("source"), "note": ds.manifest.get("note")},
        }
        (tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
        replace_folder(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return manifest


def load_manifest(folder: str | os.PathLike, systems: Sequence[str] | None = None) -> dict:
    """Read and check a stimuli folder's manifest; with ``systems``, check it holds them all."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        raise StimuliError(f"{folder} holds no {MANIFEST}; run `pointing study export-stimuli --out {folder}` first")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise StimuliError(f"{path} is not valid JSON: {e}") from e
    if manifest.get("format") != STIMULI_FORMAT or manifest.get("format_version") != STIMULI_VERSION:
        raise StimuliError(f"{path} is not a {STIMULI_FORMAT} v{STIMULI_VERSION} manifest")
    missing = [s for s in (systems or []) if s not in manifest["systems"]]
    if missing:
        raise StimuliError(f"{folder} has no stimuli for {missing}; it has {manifest['systems']} "
                           "(export them with `pointing study export-stimuli --systems ...`)")
    return manifest


def load_record(folder: str | os.PathLike, system: str, index: int) -> dict:
    """One stimulus record written by :func:`export_stimuli`."""
    return json.loads((Path(folder) / system / f"{index:03d}.json").read_text())
