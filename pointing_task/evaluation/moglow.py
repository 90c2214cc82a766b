"""The MoGlow baseline as a system of the evaluation module.

For every target, MoGlow is given the control idle → pointing indicator on for the training clips'
median span → idle, with the target in the character frame, and samples the poses of all targets
in one batch (autoregressive over frames, batched over targets). Poses are joint angles, so the
keypoints come from forward kinematics of the humanoid exactly, at 20 fps. MoGlow has no hand input:
the pointing hand is the one whose wrist travels furthest from its start.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from pointing_task.evaluation.systems import SHIPPED_POLICIES, Motion, System


def default_moglow_run() -> Path:
    """``runs/moglow`` if trained here, else the shipped model."""
    from pointing_task.run_folder import RunFolder

    local = Path("runs") / "moglow"
    return local if RunFolder(local).is_finished() else SHIPPED_POLICIES / "moglow"


class MoGlowSystem(System):
    """Samples a MoGlow model: :meth:`load` reads a trained ``moglow.pt`` (temperature defaults to the
    one it was trained with); the constructor takes a model in memory (training validates with it)."""

    kind = "kinematic"

    def __init__(self, model, meta: dict, temperature: float = 1.0, seed: int = 0, run: Path | None = None):
        self.model, self.meta, self.temperature, self.seed, self.run = model, meta, float(temperature), seed, run
        if not self.temperature > 0:
            raise ValueError(f"temperature must be positive, got {self.temperature}")

    @classmethod
    def load(cls, run: str | Path | None = None, temperature: float | None = None, seed: int = 0) -> "MoGlowSystem":
        from experiments.moglow_train import MODEL_FILE, load_model_file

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
        from motions.kinematics import farthest_travelling_hand, full_body_kinematics
        from motions.moglow_data import (Standardizer, poses_to_qpos, synthesis_controls,
                                         to_character_frame)

        targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
        meta = self.meta
        local = to_character_frame(np.asarray(meta["template_qpos"]), targets)
        ctrl, _, _ = synthesis_controls(meta, local)
        init = Standardizer.from_dict(meta["pose_scaler"]).apply(np.asarray(meta["init_pose"]))
        history = np.broadcast_to(init, (len(targets), self.model.cfg.history, len(init))).astype(np.float32)
        gen = torch.Generator().manual_seed(self.seed)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # batched over targets already; one thread stays fast on a busy machine
        try:
            poses = self.model.sample(torch.from_numpy(ctrl), torch.from_numpy(history.copy()),
                                      temperature=self.temperature, generator=gen).numpy()
        finally:
            torch.set_num_threads(threads)
        qpos = poses_to_qpos(meta, poses)
        fk = full_body_kinematics()
        fps = float(meta["spec"]["fps"])
        out = []
        for q in qpos:
            kp = fk.keypoints(q)
            wrists = {h: kp[:, fk.keypoint_names.index(f"{h}_wrist")] for h in ("right", "left")}
            out.append(Motion(kp, tuple(fk.keypoint_names), fps, farthest_travelling_hand(wrists), q))
        return out
