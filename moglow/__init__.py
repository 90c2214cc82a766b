"""MoGlow (Henter et al. 2020), the paper's supervised baseline: model, data windows, checkpoint format
and synthesis. A sibling of ``rsl_amp``; it imports ``motions`` only. The trainer's loop lives in
``experiments/moglow_train.py``; the evaluation system (``pointing_task.evaluation.moglow``) adapts
:func:`moglow.synthesis.synthesize` to ``Motion``."""

from moglow.checkpoint import CHECKPOINT, MODEL_FILE, load_model_file, save_model_file
from moglow.data import MoGlowData, MoGlowMeta, WindowSpec, build_data, validation_windows
from moglow.model import MoGlow, MoGlowConfig
from moglow.synthesis import synthesize

__all__ = ["CHECKPOINT", "MODEL_FILE", "MoGlow", "MoGlowConfig", "MoGlowData", "MoGlowMeta", "WindowSpec",
           "build_data", "load_model_file", "save_model_file", "synthesize", "validation_windows"]
