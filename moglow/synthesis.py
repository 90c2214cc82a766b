"""Gestures from a trained MoGlow: the control for each target, then autoregressive sampling.

For every target, the control is idle → the pointing indicator on for the training clips' median
span → idle, with the target in the character frame (``moglow.data.synthesis_controls``); the poses of
all targets are sampled in one batch (autoregressive over frames, batched over targets) from the
training clips' mean first pose, and become full-body qpos (``moglow.data.poses_to_qpos``).
"""

from __future__ import annotations

import numpy as np
import torch

from moglow.data import MoGlowMeta, poses_to_qpos, synthesis_controls, to_character_frame
from moglow.model import MoGlow


def synthesize(model: MoGlow, meta: MoGlowMeta, targets: np.ndarray, temperature: float = 1.0,
               seed: int = 0) -> tuple[np.ndarray, float]:
    """((B, N, 37) full-body qpos of a gesture at each of the (B, 3) world targets, their fps)."""
    targets = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    ctrl, _, _ = synthesis_controls(meta, to_character_frame(meta.template_qpos, targets))
    init = meta.pose_scaler.apply(meta.init_pose)
    history = np.broadcast_to(init, (len(targets), model.cfg.history, len(init))).astype(np.float32)
    gen = torch.Generator().manual_seed(seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # batched over targets already; one thread stays fast on a busy machine
    try:
        with torch.no_grad():
            poses = model.sample(torch.from_numpy(ctrl), torch.from_numpy(history.copy()), temperature=temperature,
                                 generator=gen).numpy()
    finally:
        torch.set_num_threads(threads)
    return poses_to_qpos(meta, poses), float(meta.spec.fps)
