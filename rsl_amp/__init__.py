"""AMP on rsl-rl: ``AMPPPO`` (select with ``class_name: "rsl_amp:AMPPPO"``), the MLP and phase-functioned
discriminators and the replay buffer. Imports neither ``motions`` nor ``pointing_task``: expert
samples come from the env's ``sample_expert_amp``."""

from rsl_amp.amp_ppo import AMPPPO, discriminator_loss, gradient_penalty, make_discriminator
from rsl_amp.config import AMPConfig
from rsl_amp.discriminator import MLPDiscriminator, PFNNDiscriminator, catmull_rom_coefficients
from rsl_amp.replay import ReplayBuffer

__all__ = ["AMPConfig", "AMPPPO", "MLPDiscriminator", "PFNNDiscriminator", "ReplayBuffer", "catmull_rom_coefficients",
           "discriminator_loss", "gradient_penalty", "make_discriminator"]
