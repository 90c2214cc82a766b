"""What every system under evaluation produces (:class:`Motion`) and the interface it implements
(:class:`System`). A leaf of the evaluation package: the systems, the metrics and the report import it."""

from __future__ import annotations

import dataclasses

import numpy as np

from motions.clip import Clip


@dataclasses.dataclass
class Motion:
    """One generated gesture."""

    keypoints: np.ndarray
    """(T, K, 3) world positions, metres."""
    keypoint_names: tuple[str, ...]
    """(K,) names (the clip format's keypoint names)."""
    fps: float
    """Frames per second."""
    hand: str
    """The pointing hand, ``"left"`` or ``"right"``."""
    qpos: np.ndarray | None = None
    """(T, 37) full-body qpos when the system has it (rendering), else None."""

    def keypoint(self, name: str) -> np.ndarray:
        """(T, 3) trajectory of one keypoint."""
        return self.keypoints[:, self.keypoint_names.index(name)]

    def pointing_arm(self) -> tuple[np.ndarray, np.ndarray]:
        """(T, 3) elbow and wrist of the pointing hand."""
        return self.keypoint(f"{self.hand}_elbow"), self.keypoint(f"{self.hand}_wrist")

    def accuracy(self, target: np.ndarray):
        """The paper's accuracy of this gesture at ``target`` (:func:`pointing_accuracy`)."""
        from pointing_task.evaluation.accuracy import pointing_accuracy

        return pointing_accuracy(*self.pointing_arm(), target, self.fps)

    @classmethod
    def from_clip(cls, clip: Clip) -> "Motion":
        return cls(clip.keypoints.astype(np.float64), tuple(clip.keypoint_names), float(clip.fps), clip.hand,
                   clip.qpos.astype(np.float64))


class System:
    """Base class: ``generate(targets)`` maps (N, 3) world targets to N motions."""

    name = "system"
    kind = "kinematic"

    def describe(self) -> dict:
        """JSON facts about where the system comes from (metrics.json, the report)."""
        return {}

    def generate(self, targets: np.ndarray) -> list[Motion]:
        raise NotImplementedError
