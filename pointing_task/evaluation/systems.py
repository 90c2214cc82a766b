"""Systems under evaluation: anything that turns world targets into motions.

A *motion* is keypoints over time at a known fps (the clip format's keypoints), optionally with the
full-body qpos that produced them (for rendering). Systems are registered by name;
:func:`load_system` builds one. Kinematic systems here: ``gt_nn`` (the paper's GT nearest-neighbour
baseline: the training clip with the nearest target, played back) and ``ik`` (a rule-based pointer:
an IK pose that aims the forearm exactly at the target, minimum-jerk raise / hold / retract).
``moglow`` is registered for its sampling options. Every trained run is a system by its folder name
(:func:`load_system`, :func:`system_from_run`): ``runs/<name>`` when finished there, else
``experiments/policies/<name>`` (AMP policies roll out in the environment in batch).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Callable

import numpy as np

from motions.dataset import DEFAULT_DATASET, load_dataset
from pointing_task.evaluation.motion import Motion, System
from pointing_task.run_folder import SHIPPED_POLICIES, RunFolder


class GTNearestNeighbour(System):
    """The training clip whose target is nearest to the test target, played back (paper's GT-nn).

    Args:
        dataset: dataset folder (its training clips, mirrors included).
    """

    name = "gt_nn"

    def __init__(self, dataset: str | os.PathLike = DEFAULT_DATASET):
        self.clips = load_dataset(dataset).split("train")
        self.targets = np.array([c.target for c in self.clips])

    def nearest(self, targets: np.ndarray) -> np.ndarray:
        """(N, 3) → (N,) index of the training clip with the nearest target."""
        t = np.atleast_2d(targets)
        return np.argmin(np.linalg.norm(t[:, None] - self.targets[None], axis=-1), axis=1)

    def generate(self, targets: np.ndarray) -> list[Motion]:
        return [Motion.from_clip(self.clips[i]) for i in self.nearest(targets)]


def rule_based_config():
    """The IK pointer's gesture: the generator with every random choice fixed and the forearm rule."""
    from motions.generator import SynthConfig

    return SynthConfig(
        forearm_weight=5.0, forearm_weight_jitter=0.0, aim_noise_deg=0.0, reach_m=(0.68, 0.68),
        neutral_pre_s=(0.4, 0.4), raise_peak_speed_mps=(1.6, 1.6), hold_s=(1.0, 1.0),
        retract_peak_speed_mps=(1.3, 1.3), neutral_post_s=(0.5, 0.5), dominant_speedup=1.0,
        dominant_hold_factor=1.0, gaze_lead_s=(0.15, 0.15), distal_lag_s=(0.04, 0.04), sway_deg=(0.0, 0.0),
        hold_drift_deg=(0.0, 0.0))


class IKPointer(System):
    """Rule-based pointing: right hand for targets on the right (y < 0), left otherwise; the IK pose
    aims the forearm at the target; minimum-jerk raise, 1 s hold, retract (rule-based related work)."""

    name = "ik"

    def __init__(self):
        from motions.generator import PointingGenerator

        # 40 IK steps: the forearm is aimed to 0.05° by then (measured; the dataset uses 400)
        self.generator = PointingGenerator(rule_based_config(), ik_iterations=40)

    def generate(self, targets: np.ndarray) -> list[Motion]:
        out = []
        for target in np.atleast_2d(targets):  # kinematic: an IK solve per target (~10 ms each)
            hand = "right" if target[1] < 0 else "left"
            facts = {"azimuth_deg": math.degrees(math.atan2(target[1], target[0]))}
            clip = self.generator.make_clip(np.asarray(target, dtype=np.float64), hand, facts,
                                            np.random.default_rng(0))
            out.append(Motion.from_clip(clip))
        return out


_SYSTEMS: dict[str, Callable[..., System]] = {}


def register_system(name: str, factory: Callable[..., System]) -> None:
    """Make a system loadable by name; a duplicate name is an error."""
    if name in _SYSTEMS:
        raise ValueError(f"system {name!r} is already registered")
    _SYSTEMS[name] = factory


def list_systems() -> list[str]:
    """Names of the registered systems, then of every other finished run (``runs/<name>`` here or
    shipped in ``experiments/policies/``): a run is a system by its folder's name."""
    names = list(_SYSTEMS)
    for root in (Path("runs"), SHIPPED_POLICIES):
        if root.is_dir():
            names += [p.name for p in sorted(root.iterdir()) if p.name not in names and RunFolder(p).is_finished()]
    return names


def load_system(name: str, **options) -> System:
    """Build a system: a registered one (``load_system("gt_nn", dataset=...)``), or any trained run by
    its name (``runs/<name>`` if finished there, else the shipped one) or by ``run=FOLDER``."""
    if name in _SYSTEMS:
        system = _SYSTEMS[name](**options)
    else:
        run = options.pop("run", None) or default_policy_run(name)
        if not RunFolder(run).is_finished():
            raise ValueError(f"unknown system {name!r}; registered: {', '.join(_SYSTEMS)}; no finished run "
                             f"runs/{name} or {SHIPPED_POLICIES / name}")
        system = system_from_run(name, run, **options)
    system.name = name
    return system


def system_from_run(name: str, run: str | os.PathLike, **options) -> System:
    """The evaluation system of a finished run folder, by its kind: AMP policies or a MoGlow model."""
    if RunFolder(run).is_moglow:
        from pointing_task.evaluation.moglow import MoGlowSystem

        system = MoGlowSystem.load(run, **options)
    else:
        from pointing_task.evaluation.policy import PolicySystem

        system = PolicySystem(run, **options)
    system.name = name
    return system


register_system("gt_nn", GTNearestNeighbour)
register_system("ik", IKPointer)


def default_policy_run(name: str) -> Path:
    """Where system ``name`` loads from: ``runs/<name>`` if a finished run is there
    (``pointing_task.run_folder``; a run still training is not), else the shipped policies."""
    local = Path("runs") / name
    return local if RunFolder(local).is_finished() else SHIPPED_POLICIES / name


def _moglow_system(run: str | None = None, temperature: float | None = None, seed: int = 0) -> System:
    from pointing_task.evaluation.moglow import MoGlowSystem

    return MoGlowSystem.load(run, temperature=temperature, seed=seed)


register_system("moglow", _moglow_system)


__all__ = ("Motion", "System", "SHIPPED_POLICIES", "GTNearestNeighbour", "IKPointer", "load_system",
           "system_from_run", "register_system", "list_systems")
