"""The AMP part of an rsl-rl algorithm config (``cfg["algorithm"]["amp_cfg"]``), typed and strict."""

from __future__ import annotations

import dataclasses

from torch import nn

ACTIVATIONS = {"relu": nn.ReLU, "elu": nn.ELU, "tanh": nn.Tanh, "silu": nn.SiLU}


@dataclasses.dataclass
class AMPConfig:
    """Discriminator, its training and the reward mix."""

    amp_dim: int = 0
    """F, the per-frame feature size (set from the env by ``AMPPPO.construct_algorithm``)."""
    amp_steps: int = 2
    """K, the frames of each discriminator sample (set from the env's ``amp_steps`` by
    ``AMPPPO.construct_algorithm``; 2: the pair (s_t, s_t+1)). The discriminator's input is K·F."""
    discriminator: str = "mlp"
    """``"mlp"`` (AMP) or ``"pfnn"`` (phase-functioned, AMP-pfnn)."""
    hidden_dims: tuple = (256, 128)
    """Hidden layer sizes of the discriminator."""
    activation: str = "relu"
    """Hidden activation: relu, elu, tanh, silu."""
    loss: str = "bce"
    """``"bce"`` (IsaacGymEnvs AMP) or ``"lsgan"`` (Peng et al. 2021)."""
    learning_rate: float = 1e-4
    """Adam learning rate of the discriminator (its own optimiser)."""
    grad_penalty: float = 5.0
    """Weight of the gradient penalty mean ‖∂D/∂x‖² on expert samples (normalised inputs)."""
    logit_reg: float = 0.05
    """Weight of Σ w² of the logit layer."""
    weight_decay: float = 1e-4
    """Weight of Σ w² of every discriminator weight (an explicit loss term)."""
    input_noise: float = 0.0
    """> 0: the std of Gaussian noise added to both sets' normalised inputs in the discriminator's
    training steps (instance noise: overlapping supports keep the discriminator from separating them
    perfectly; benchmarks/discriminator_diagnosis.py). The style reward sees clean inputs."""
    replay_size: int = 200_000
    """Capacity of the replay buffer of policy transitions (FIFO)."""
    batch_size: int = 1024
    """Policy and expert samples per discriminator step (policy: half rollout, half replay)."""
    disc_steps: int = 2
    """Discriminator steps per PPO update."""
    reward_scale: float = 2.0
    """Style reward scale: r_I = −log(max(1 − D, 1e−4)) × scale (BCE)."""
    task_reward_weight: float = 0.5
    """w_G: weight of the env's reward (r_G)."""
    style_reward_weight: float = 0.5
    """w_I: weight of the style reward."""
    pfnn_control_points: int = 4
    """Control weight sets of the phase-functioned discriminator."""
    pfnn_cyclic: bool = False
    """Cyclic phase blending (locomotion PFNN); pointing uses clamped (see rsl_amp.discriminator)."""
    batched_values: bool = True
    """Compute the critic's values V(s_t) of a rollout in one pass before the returns, on the update's
    threads, instead of one pass per step in ``act`` (the critic and its normaliser do not change during
    a rollout, so the values are the same; feed-forward critics only). False: rsl-rl's per-step values."""
    fused_adam: bool = True
    """Adam (PPO's, when its optimizer is Adam, and the discriminator's) as the fused implementation:
    one kernel over all parameters per step; the same update rule. False: torch's per-tensor Adam."""

    @classmethod
    def from_dict(cls, d: dict | None) -> "AMPConfig":
        """Build from a dict; an unknown key or a bad choice is an error naming it."""
        d = dict(d or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown amp_cfg key(s) {unknown}; known: {sorted(names)}")
        if "hidden_dims" in d:
            d["hidden_dims"] = tuple(d["hidden_dims"])
        cfg = cls(**d)
        for field, choices in (("discriminator", ("mlp", "pfnn")), ("loss", ("bce", "lsgan")),
                               ("activation", tuple(ACTIVATIONS))):
            if getattr(cfg, field) not in choices:
                raise ValueError(f"amp_cfg.{field} must be one of {choices}, got {getattr(cfg, field)!r}")
        if not 0.0 <= cfg.input_noise <= 10.0:
            raise ValueError(f"amp_cfg.input_noise must be in [0, 10], got {cfg.input_noise}")
        if cfg.amp_steps < 2:
            raise ValueError(f"amp_cfg.amp_steps must be ≥ 2, got {cfg.amp_steps}")
        for field in ("replay_size", "batch_size", "disc_steps"):
            if getattr(cfg, field) < 1:
                raise ValueError(f"amp_cfg.{field} must be ≥ 1, got {getattr(cfg, field)}")
        return cfg
