"""MoGlow (Henter, Alexanderson & Beskow 2020): a conditional normalizing flow over pose sequences.

The paper's supervised baseline. Written from the MoGlow paper and the structure of its reference
code (``../shared/reference/pfnn_moglow_rslrl.md`` §2); no code is copied.

* **Flow.** K identical steps, each ActNorm → invertible 1×1 transform (LU form) → affine coupling,
  single scale, acting on one pose frame x_t ∈ R^D at a time. The coupling network of every step is a
  2-layer LSTM over time, fed [z1_t, cond_t] and followed by a zero-initialised linear layer that
  gives the shift (even outputs) and the raw scale (odd outputs) of z2; scale = sigmoid(raw + 2) + 1e-6.
  At initialisation every coupling is therefore a fixed rescale.
* **Condition.** cond_t = [x_{t−τ} … x_{t−1} | c_{t−τ} … c_{t+L}] (time-major): τ past poses and the
  control from τ frames back to L frames ahead (the look-ahead lets the stroke start before the
  indicator does). Each past pose is zeroed with probability ``data_dropout`` during training
  (per frame, per sample; zero = the mean pose after standardisation), which forces the model to use
  the control instead of only continuing the history.
* **Likelihood.** Training poses get a little Gaussian noise (``pose_noise``; see its field). Prior N(0, I) per frame; the loss is the exact negative log-likelihood in bits per
  frame, −(log p(z) + log|det ∂z/∂x|) / (M ln 2). ActNorm is initialised from the first batch.
* **Sampling.** Autoregressive: for each frame, z ~ N(0, temperature² I) is run back through the flow
  with the LSTM states carried from frame to frame (a training window also starts from a zero state).

Tensors are (batch, time, channels) throughout.
"""

from __future__ import annotations

import dataclasses
import math

import torch
from torch import nn


@dataclasses.dataclass
class MoGlowConfig:
    """Sizes of the model (the CPU-sized default; the reference code uses K 16, hidden 512)."""

    pose_dim: int = 18
    """D: pose features per frame (our humanoid's 18 upper-body hinge angles, standardised)."""
    control_dim: int = 4
    """F_c: control features per frame (target x, y, z in the character frame; pointing indicator)."""
    history: int = 10
    """τ: past poses in the condition (0.5 s at 20 fps)."""
    lookahead: int = 10
    """L: future control frames in the condition (0.5 s)."""
    flow_steps: int = 8
    """K: Glow steps."""
    hidden: int = 128
    """LSTM width of each coupling network."""
    lstm_layers: int = 2
    """LSTM depth (the reference code fixes 2)."""
    data_dropout: float = 0.6
    """Probability of zeroing each history frame while training."""
    pose_noise: float = 0.02
    """Std of Gaussian noise added to the (standardised) training poses. Our synthetic idle is nearly
    frozen (a quarter of the frames repeat the previous one to < 1e−4), and a flow can put unbounded
    density on exact repeats; the noise (~0.1–0.8° per joint) keeps the likelihood finite, as
    dequantisation does for images. 0 disables it."""

    def __post_init__(self):
        for name in ("pose_dim", "control_dim", "history", "flow_steps", "hidden", "lstm_layers"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"MoGlowConfig.{name} must be a positive integer, got {getattr(self, name)!r}")
        if self.pose_dim < 2:
            raise ValueError("MoGlowConfig.pose_dim must be ≥ 2 (the coupling splits it in two)")
        if not isinstance(self.lookahead, int) or self.lookahead < 0:
            raise ValueError(f"MoGlowConfig.lookahead must be an integer ≥ 0, got {self.lookahead!r}")
        if not 0.0 <= self.data_dropout < 1.0:
            raise ValueError(f"MoGlowConfig.data_dropout must be in [0, 1), got {self.data_dropout!r}")
        if not self.pose_noise >= 0.0:
            raise ValueError(f"MoGlowConfig.pose_noise must be ≥ 0, got {self.pose_noise!r}")

    @property
    def cond_dim(self) -> int:
        """D·τ + F_c·(τ + 1 + L)."""
        return self.pose_dim * self.history + self.control_dim * (self.history + 1 + self.lookahead)


class ActNorm(nn.Module):
    """y = (x + b) · exp(s) per channel; b, s set from the first batch (zero mean, unit variance)."""

    def __init__(self, channels: int):
        super().__init__()
        self.bias = nn.Parameter(torch.zeros(channels))
        self.logs = nn.Parameter(torch.zeros(channels))
        self.register_buffer("initialized", torch.tensor(False))

    @torch.no_grad()
    def initialize(self, x: torch.Tensor) -> None:
        flat = x.reshape(-1, x.shape[-1])
        self.bias.copy_(-flat.mean(0))
        self.logs.copy_(-torch.log(flat.std(0) + 1e-6))
        self.initialized.fill_(True)

    def forward(self, x: torch.Tensor, reverse: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """(y, log-determinant per sample (B,))."""
        if not reverse and not bool(self.initialized):
            self.initialize(x)
        logdet = self.logs.sum() * x.shape[1] * torch.ones(x.shape[0], device=x.device, dtype=x.dtype)
        if reverse:
            return x * torch.exp(-self.logs) - self.bias, -logdet
        return (x + self.bias) * torch.exp(self.logs), logdet


class InvertibleLinearLU(nn.Module):
    """y_t = W x_t with W = P · L · (U + diag(sign · exp(log_s))), from a random orthogonal start."""

    def __init__(self, channels: int, generator: torch.Generator | None = None):
        super().__init__()
        w = torch.linalg.qr(torch.randn(channels, channels, generator=generator, dtype=torch.float64))[0]
        p, lower, upper = torch.linalg.lu(w)
        s = torch.diagonal(upper)
        self.register_buffer("p", p.float())
        self.register_buffer("sign_s", torch.sign(s).float())
        self.register_buffer("lower_mask", torch.tril(torch.ones(channels, channels), -1))
        self.register_buffer("eye", torch.eye(channels))
        self.lower = nn.Parameter(lower.float())
        self.upper = nn.Parameter(torch.triu(upper, 1).float())
        self.log_s = nn.Parameter(torch.log(torch.abs(s)).float())

    def weight(self) -> torch.Tensor:
        lower = self.lower * self.lower_mask + self.eye
        upper = self.upper * self.lower_mask.T + torch.diag(self.sign_s * torch.exp(self.log_s))
        return self.p @ lower @ upper

    def forward(self, x: torch.Tensor, reverse: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        logdet = self.log_s.sum() * x.shape[1] * torch.ones(x.shape[0], device=x.device, dtype=x.dtype)
        w = self.weight()
        if reverse:
            w_inv = torch.linalg.inv(w.double()).to(x.dtype)
            return x @ w_inv.T, -logdet
        return x @ w.T, logdet


class LSTMAffineCoupling(nn.Module):
    """z2 ← (z2 + shift) · scale, with (shift, raw scale) = Linear(LSTM([z1, cond]))."""

    def __init__(self, channels: int, cond_dim: int, hidden: int, layers: int):
        super().__init__()
        self.n1 = channels // 2
        self.n2 = channels - self.n1
        self.lstm = nn.LSTM(self.n1 + cond_dim, hidden, num_layers=layers, batch_first=True)
        self.out = nn.Linear(hidden, 2 * self.n2)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)

    def forward(self, x: torch.Tensor, cond: torch.Tensor, state=None, reverse: bool = False):
        """(y, log-determinant (B,), LSTM state). z1 passes through, so the inverse sees the same
        network input as the forward pass."""
        z1, z2 = x[..., :self.n1], x[..., self.n1:]
        h, state = self.lstm(torch.cat([z1, cond], dim=-1), state)
        h = self.out(h)
        shift, scale = h[..., 0::2], torch.sigmoid(h[..., 1::2] + 2.0) + 1e-6
        logdet = torch.log(scale).sum(dim=(1, 2))
        if reverse:
            return torch.cat([z1, z2 / scale - shift], dim=-1), -logdet, state
        return torch.cat([z1, (z2 + shift) * scale], dim=-1), logdet, state


class FlowStep(nn.Module):
    def __init__(self, cfg: MoGlowConfig, generator: torch.Generator | None):
        super().__init__()
        self.actnorm = ActNorm(cfg.pose_dim)
        self.invconv = InvertibleLinearLU(cfg.pose_dim, generator)
        self.coupling = LSTMAffineCoupling(cfg.pose_dim, cfg.cond_dim, cfg.hidden, cfg.lstm_layers)

    def forward(self, x, cond, state=None, reverse: bool = False):
        if reverse:
            x, ld3, state = self.coupling(x, cond, state, reverse=True)
            x, ld2 = self.invconv(x, reverse=True)
            x, ld1 = self.actnorm(x, reverse=True)
        else:
            x, ld1 = self.actnorm(x)
            x, ld2 = self.invconv(x)
            x, ld3, state = self.coupling(x, cond, state)
        return x, ld1 + ld2 + ld3, state


class MoGlow(nn.Module):
    """The flow over poses given history and control; see the module docstring."""

    def __init__(self, cfg: MoGlowConfig, seed: int = 0):
        super().__init__()
        self.cfg = cfg
        g = torch.Generator().manual_seed(seed)
        torch.manual_seed(seed)  # the LSTM and linear initialisations
        self.steps = nn.ModuleList(FlowStep(cfg, g) for _ in range(cfg.flow_steps))

    # ----------------------------------------------------------------- windows → (x, cond)

    def condition(self, poses: torch.Tensor, controls: torch.Tensor, dropout: float = 0.0,
                  generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Windows (B, N, D) and (B, N, F_c) → output frames x (B, M, D) and their conditions
        (B, M, cond_dim), M = N − τ − L; history frames zeroed with probability ``dropout``."""
        tau, look = self.cfg.history, self.cfg.lookahead
        b, n, d = poses.shape
        m = n - tau - look
        if m < 1:
            raise ValueError(f"windows of {n} frames are too short for history {tau} + look-ahead {look}")
        hist = poses.unfold(1, tau, 1)[:, :m].permute(0, 1, 3, 2)  # (B, M, τ, D), oldest first
        if dropout > 0:
            keep = torch.rand(b, m, tau, 1, generator=generator) >= dropout
            hist = hist * keep.to(hist.dtype)
        ctrl = controls.unfold(1, tau + 1 + look, 1)[:, :m].permute(0, 1, 3, 2)  # (B, M, τ+1+L, F)
        cond = torch.cat([hist.reshape(b, m, -1), ctrl.reshape(b, m, -1)], dim=-1)
        return poses[:, tau:tau + m], cond

    # ----------------------------------------------------------------------- the flow

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, M, D) → z (B, M, D) and log|det ∂z/∂x| per sample (B,), from zero LSTM states."""
        logdet = torch.zeros(x.shape[0], dtype=x.dtype, device=x.device)
        for step in self.steps:
            x, ld, _ = step(x, cond)
            logdet = logdet + ld
        return x, logdet

    def inverse(self, z: torch.Tensor, cond: torch.Tensor, states: list | None = None):
        """z (B, M, D) → x, and the coupling LSTM states after these frames (to continue from)."""
        states = list(states) if states is not None else [None] * len(self.steps)
        for k in reversed(range(len(self.steps))):
            z, _, states[k] = self.steps[k](z, cond, states[k], reverse=True)
        return z, states

    def log_prob(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """log p(x | cond) summed over frames and channels, per sample (B,), nats."""
        z, logdet = self(x, cond)
        log_pz = -0.5 * (z.pow(2) + math.log(2 * math.pi)).sum(dim=(1, 2))
        return log_pz + logdet

    def nll_bits_per_frame(self, poses: torch.Tensor, controls: torch.Tensor, dropout: float | None = None,
                           generator: torch.Generator | None = None) -> torch.Tensor:
        """The training loss on windows: mean over the batch of −log p / (M ln 2)."""
        p = self.cfg.data_dropout if dropout is None else dropout
        if self.training and self.cfg.pose_noise > 0:
            poses = poses + self.cfg.pose_noise * torch.randn(poses.shape, generator=generator)
        x, cond = self.condition(poses, controls, dropout=p if self.training else 0.0, generator=generator)
        return (-self.log_prob(x, cond) / (x.shape[1] * math.log(2.0))).mean()

    # ------------------------------------------------------------------------ sampling

    @torch.no_grad()
    def sample(self, controls: torch.Tensor, history: torch.Tensor, temperature: float = 1.0,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """Autoregressive synthesis.

        Args:
            controls: (B, N, F_c) control for every output frame (standardised); the last frame is
                repeated for the look-ahead past the end.
            history: (B, τ, D) the poses before the first output frame (standardised).
        Returns:
            (B, N, D) poses (standardised).
        """
        tau, look = self.cfg.history, self.cfg.lookahead
        b, n, _ = controls.shape
        if history.shape != (b, tau, self.cfg.pose_dim):
            raise ValueError(f"history must have shape {(b, tau, self.cfg.pose_dim)}, got {tuple(history.shape)}")
        # control frames c_{t−τ} … c_{t+L} for output t: the history's frames take the first control
        ctrl = torch.cat([controls[:, :1].expand(b, tau, -1), controls, controls[:, -1:].expand(b, look, -1)], dim=1)
        poses = list(history.unbind(1))
        states = None
        for t in range(n):
            hist = torch.stack(poses[-tau:], dim=1).reshape(b, 1, -1)
            cond = torch.cat([hist, ctrl[:, t:t + tau + 1 + look].reshape(b, 1, -1)], dim=-1)
            z = torch.randn(b, 1, self.cfg.pose_dim, generator=generator) * temperature
            x, states = self.inverse(z, cond, states)
            poses.append(x[:, 0])
        return torch.stack(poses[tau:], dim=1)
