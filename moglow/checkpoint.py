"""The ``moglow.pt`` format: what evaluation loads of a trained MoGlow.

One ``torch.save`` dict: ``state_dict`` (the flow's weights), ``config`` (:class:`moglow.model.MoGlowConfig`
fields), ``meta`` (:class:`moglow.data.MoGlowMeta` as JSON types), ``temperature`` (the sampling
temperature it was trained to be evaluated at), ``step`` (the kept validation step) and
``test_nll_bits`` (the test windows' NLL at that step, a diagnostic; models from before session 8 say
``val_nll_bits``). Written atomically. (``checkpoint.pt`` beside it is the trainer's resume state.)
"""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path

import torch

from moglow.data import MoGlowMeta
from moglow.model import MoGlow, MoGlowConfig

MODEL_FILE = "moglow.pt"
CHECKPOINT = "checkpoint.pt"


def save_model_file(path: str | os.PathLike, model: MoGlow, meta: MoGlowMeta, temperature: float, step: int,
                    test_nll_bits: float) -> None:
    """Write a ``moglow.pt`` atomically."""
    from motions.clip import atomic_write_bytes

    buf = io.BytesIO()
    torch.save({"state_dict": model.state_dict(), "config": dataclasses.asdict(model.cfg), "meta": meta.to_dict(),
                "temperature": float(temperature), "step": int(step), "test_nll_bits": float(test_nll_bits)}, buf)
    atomic_write_bytes(Path(path), buf.getvalue())


def load_model_file(path: str | os.PathLike) -> tuple[MoGlow, MoGlowMeta, float]:
    """(model in eval mode, its metadata, its sampling temperature) of a ``moglow.pt``."""
    d = torch.load(path, weights_only=False, map_location="cpu")
    model = MoGlow(MoGlowConfig(**d["config"]))
    model.load_state_dict(d["state_dict"])
    model.eval()
    return model, MoGlowMeta.from_dict(d["meta"]), float(d["temperature"])
