"""The MoGlow baseline as a system of the evaluation module: a thin adapter from
:func:`moglow.synthesis.synthesize` (joint angles at 20 fps) to :class:`Motion` (keypoints by forward
kinematics of the humanoid, exactly). MoGlow has no hand input: the pointing hand is the one whose
wrist travels furthest from its start.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pointing_task.evaluation.motion import Motion, System
from pointing_task.run_folder import SHIPPED_POLICIES


def default_moglow_run() -> Path:
    """``runs/moglow`` if trained here, else the shipped model."""
    from pointing_task.run_folder import RunFolder

    local = Path("runs") / "moglow"
    return local if RunFolder(local).is_finished() else SHIPPED_POLICIES / "moglow"


class MoGlowSystem(System):
    """Samples a MoGlow model: :meth:`load` reads a trained ``moglow.pt`` (temperature defaults to the
    one it was trained with); the constructor takes a model in memory (training validates with it)."""

    kind = "kinematic"

    def __init__(self, model, meta, temperature: float = 1.0, seed: int = 0, run: Path | None = None):
        self.model, self.meta, self.temperature, self.seed, self.run = model, meta, float(temperature), seed, run
        if not self.temperature > 0:
            raise ValueError(f"temperature must be positive, got {self.temperature}")

    @classmethod
    def load(cls, run: str | Path | None = None, temperature: float | None = None, seed: int = 0) -> "MoGlowSystem":
        from moglow.checkpoint import MODEL_FILE, load_model_file

        run = Path(run) if run is not None else default_moglow_run()
        path = run / MODEL_FILE if run.is_dir() else run
        if not path.exists():
            raise FileNotFoundError(f"{path}: no trained MoGlow; run `pointing train experiments/moglow.yaml`")
        model, meta, trained_temperature = load_model_file(path)
        return cls(model, meta, temperature if temperature is not None else trained_temperature, seed, run)

    def describe(self) -> dict:
        import json

        if self.run is None:
            return {"run": None, "temperature": self.temperature, "policies": {}}
        facts = self.run / "train.json" if self.run.is_dir() else None
        train = json.loads(facts.read_text()) if facts is not None and facts.exists() else {}
        return {"run": str(self.run), "temperature": self.temperature, "policies": {"moglow": train} if train else {}}

    def generate(self, targets: np.ndarray) -> list[Motion]:
        from moglow.synthesis import synthesize
        from motions.kinematics import farthest_travelling_hand, full_body_kinematics

        qpos, fps = synthesize(self.model, self.meta, targets, self.temperature, self.seed)
        fk = full_body_kinematics()
        out = []
        for q in qpos:
            kp = fk.keypoints(q)
            wrists = {h: kp[:, fk.keypoint_names.index(f"{h}_wrist")] for h in ("right", "left")}
            out.append(Motion(kp, tuple(fk.keypoint_names), fps, farthest_travelling_hand(wrists), q))
        return out
