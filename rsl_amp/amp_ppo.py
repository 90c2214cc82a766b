"""AMP (Peng et al. 2021) as an extension of rsl-rl-lib's PPO, chosen by ``class_name``.

``cfg["algorithm"] = {"class_name": "rsl_amp:AMPPPO", ..., "amp_cfg": {...}}`` and the stock
``OnPolicyRunner`` drives it. The environment provides (see ``pointing_task.env``):
``amp_dim``, optionally ``amp_steps`` K (default 2), ``extras["amp_obs"]`` = [φ(s_t), φ(s_t+1)] (K > 2:
the window φ(s_t−K+2) … φ(s_t+1)) taken before any reset,
``extras["amp_phase"]`` (phase of s_t) and ``sample_expert_amp(n) -> (pairs, phases)``.

Per step: r = w_G · r_env + w_I · r_I, r_I = −log(max(1 − D, 1e−4)) × scale with D = sigmoid(logit)
(BCE), or max(0, 1 − ¼ (logit − 1)²) × scale (LSGAN); r_I of a rollout is computed in one batched
pass before the returns, and so are the critic's values (``batched_values``: nothing they depend on
changes during a rollout). Both Adams are fused (``fused_adam``). Per update, after PPO's epochs:
``disc_steps`` discriminator steps on ``batch_size`` policy rows (half this rollout, half the replay
buffer) and ``batch_size`` expert rows: loss (BCE or LSGAN) + gradient penalty on expert inputs +
logit regularisation + weight decay, with its own Adam; the inputs are normalised by a running
mean/std updated from both sets. Checkpoints add the discriminator, its optimiser and normaliser.
"""

from __future__ import annotations

import contextlib

import torch
import torch.nn.functional as F
from rsl_rl.algorithms import PPO
from rsl_rl.modules.normalization import EmpiricalNormalization

from rsl_amp.config import AMPConfig
from rsl_amp.discriminator import MLPDiscriminator, PFNNDiscriminator
from rsl_amp.replay import ReplayBuffer


class AMPPPO(PPO):
    """PPO plus an adversarial motion prior (see the module docstring)."""

    def __init__(self, actor, critic, storage, amp_cfg: dict | None = None, **ppo_kwargs):
        super().__init__(actor, critic, storage, **ppo_kwargs)
        cfg = self.amp_cfg = AMPConfig.from_dict(amp_cfg)
        if cfg.amp_dim < 1:
            raise ValueError("amp_cfg.amp_dim is not set: build AMPPPO through construct_algorithm with an AMP env")
        dim = cfg.amp_steps * cfg.amp_dim
        self.discriminator = make_discriminator(cfg).to(self.device)
        self.amp_normalizer = EmpiricalNormalization(dim).to(self.device)
        fused = {"fused": True} if cfg.fused_adam else {}
        self.disc_optimizer = torch.optim.Adam(self.discriminator.parameters(), lr=cfg.learning_rate, **fused)
        if cfg.fused_adam and type(self.optimizer) is torch.optim.Adam:  # PPO's, as rsl-rl built it
            self.optimizer = torch.optim.Adam(self.optimizer.param_groups[0]["params"], lr=self.learning_rate, fused=True)
        self._batched_values = cfg.batched_values and not (self.actor.is_recurrent or self.critic.is_recurrent)
        steps, envs = storage.num_transitions_per_env, storage.num_envs
        # allocated here, outside inference mode (the rollout runs inside it)
        self._rollout_pairs = torch.zeros(steps, envs, dim, device=self.device)
        self._rollout_phase = torch.zeros(steps, envs, device=self.device)
        self._rollout_time_outs = torch.zeros(steps, envs, device=self.device)
        self._zero_values = torch.zeros(envs, 1, device=self.device)
        """A transition's values under ``batched_values``: rsl-rl's time-out bootstrap then adds nothing;
        :meth:`compute_returns` adds it with the real values."""
        self.replay = ReplayBuffer(cfg.replay_size, dim, self.device)
        self.expert = None
        """Callable n → (pairs, phases) of expert transitions (the env's ``sample_expert_amp``)."""
        self.update_threads: int | None = None
        """Torch threads for :meth:`update` (then back to 1 for the rollout), or None: leave them."""
        self.update_hooks: list = []
        """Callables ``hook(losses)`` run after every update with its loss dict (validation, progress):
        the documented seam for a trainer, instead of wrapping ``update``."""
        self._style_sum = torch.zeros((), device=self.device)
        self._task_sum = torch.zeros((), device=self.device)
        self._count = 0
        self._last_log: dict | None = None

    @staticmethod
    def construct_algorithm(obs, env, cfg: dict, device: str) -> "AMPPPO":
        """rsl-rl's constructor, with ``amp_dim`` and ``amp_steps`` (2 if the env has none) from the
        env and the env's expert sampler."""
        cfg["algorithm"].setdefault("amp_cfg", {})
        cfg["algorithm"]["amp_cfg"] = {**cfg["algorithm"]["amp_cfg"], "amp_dim": int(env.amp_dim),
                                       "amp_steps": int(getattr(env, "amp_steps", 2))}
        alg = PPO.construct_algorithm(obs, env, cfg, device)
        alg.expert = env.sample_expert_amp
        return alg

    # ------------------------------------------------------------------ reward

    def style_reward(self, pairs: torch.Tensor, phases: torch.Tensor) -> torch.Tensor:
        """r_I of (N, 2F) pairs, (N,)."""
        logits = self.discriminator(self.amp_normalizer(pairs), phases)
        if self.amp_cfg.loss == "lsgan":
            r = torch.clamp(1.0 - 0.25 * (logits - 1.0) ** 2, min=0.0)
        else:
            r = -torch.log(torch.clamp(1.0 - torch.sigmoid(logits), min=1e-4))
        return r * self.amp_cfg.reward_scale

    def act(self, obs):
        """PPO's ``act``; with ``batched_values`` without the critic (its values come in one pass in
        :meth:`compute_returns`)."""
        if not self._batched_values:
            return super().act(obs)
        t = self.transition
        t.hidden_states = (None, None)  # feed-forward models only
        t.actions = self.actor(obs, stochastic_output=True).detach()
        t.values = self._zero_values
        t.actions_log_prob = self.actor.get_output_log_prob(t.actions).detach()
        t.distribution_params = tuple(p.detach() for p in self.actor.output_distribution_params)
        t.observations = obs
        return t.actions

    def process_env_step(self, obs, rewards, dones, extras) -> None:
        """Store the step with w_G · r_env; the style part is added for the whole rollout at once in
        :meth:`compute_returns` (the discriminator and its normaliser do not change during a rollout,
        so one batched pass gives the same r_I as one pass per step, in a fraction of the time)."""
        step = self.storage.step  # before super() advances it
        self._rollout_pairs[step].copy_(extras["amp_obs"].to(self.device))
        self._rollout_phase[step].copy_(extras["amp_phase"].to(self.device))
        if self._batched_values:
            time_outs = extras.get("time_outs")
            self._rollout_time_outs[step].copy_(time_outs.to(self.device) if time_outs is not None else 0.0)
        self._task_sum += rewards.mean()
        self._count += 1
        log = extras.setdefault("log", {})
        log["/amp/task_reward"] = rewards.mean()
        self._last_log = log  # the logger keeps this dict: the rollout's style reward goes in it below
        super().process_env_step(obs, self.amp_cfg.task_reward_weight * rewards, dones, extras)

    def compute_returns(self, obs) -> None:
        """With ``batched_values``, the critic's values of every stored step (one pass) and rsl-rl's
        time-out bootstrap r += γ·V(s_t) with them; add w_I · r_I of every stored step (one
        discriminator pass over the rollout); then PPO's returns."""
        steps, st = self.storage.step, self.storage
        pairs = self._rollout_pairs[:steps].reshape(-1, self._rollout_pairs.shape[-1])
        with self._threads():  # one large pass: the update's threads pay off here too
            if self._batched_values:
                values = self.critic(st.observations[:steps].flatten(0, 1)).detach().reshape(steps, -1, 1)
                st.values[:steps].copy_(values)
                st.rewards[:steps] += self.gamma * values * self._rollout_time_outs[:steps].unsqueeze(-1)
            style = self.style_reward(pairs, self._rollout_phase[:steps].reshape(-1)).reshape(steps, -1)
        self.storage.rewards[:steps] += self.amp_cfg.style_reward_weight * style.unsqueeze(-1)
        self._style_sum += style.mean() * steps
        if self._last_log is not None:
            self._last_log["/amp/style_reward"] = style.mean()
            self._last_log = None
        super().compute_returns(obs)

    # ------------------------------------------------------------------ update

    def _disc_loss(self, policy_pairs, policy_phase, expert_pairs, expert_phase) -> tuple[torch.Tensor, dict]:
        return discriminator_loss(self.discriminator, self.amp_cfg, self.amp_normalizer(policy_pairs), policy_phase,
                                  self.amp_normalizer(expert_pairs), expert_phase)

    def update(self) -> dict[str, float]:
        """PPO's update, then the discriminator's (:meth:`_update`), on ``update_threads`` threads; then
        every ``update_hooks`` hook with the loss dict."""
        with self._threads():
            losses = self._update()
        for hook in self.update_hooks:
            hook(losses)
        return losses

    @contextlib.contextmanager
    def _threads(self):
        """Torch on ``update_threads`` threads inside, back to 1 after (None: leave them)."""
        if self.update_threads is None:
            yield
            return
        torch.set_num_threads(self.update_threads)
        try:
            yield
        finally:
            torch.set_num_threads(1)

    def _update(self) -> dict[str, float]:
        losses = super().update()  # PPO's epochs (this also clears the storage)
        cfg = self.amp_cfg
        rollout = self._rollout_pairs.reshape(-1, self._rollout_pairs.shape[-1])
        rollout_phase = self._rollout_phase.reshape(-1)
        n = cfg.batch_size
        sums: dict[str, float] = {}
        for _ in range(cfg.disc_steps):
            take = torch.randint(0, rollout.shape[0], (n if self.replay.size == 0 else n // 2,), device=self.device)
            policy, policy_phase = rollout[take], rollout_phase[take]
            if self.replay.size:
                old, old_phase = self.replay.sample(n - n // 2)
                policy, policy_phase = torch.cat([policy, old]), torch.cat([policy_phase, old_phase])
            expert, expert_phase = self.expert(n)
            expert, expert_phase = expert.to(self.device), expert_phase.to(self.device)
            self.amp_normalizer.update(torch.cat([policy, expert]))
            total, stats = self._disc_loss(policy, policy_phase, expert, expert_phase)
            self.disc_optimizer.zero_grad()
            total.backward()
            self.disc_optimizer.step()
            for k, v in stats.items():
                sums[k] = sums.get(k, 0.0) + v / cfg.disc_steps
        self.replay.insert(rollout, rollout_phase)
        if self._count:
            sums["amp_style_reward"] = float(self._style_sum) / self._count
            sums["amp_task_reward"] = float(self._task_sum) / self._count
        self._style_sum.zero_()
        self._task_sum.zero_()
        self._count = 0
        return {**losses, **sums}

    # -------------------------------------------------------------- bookkeeping

    def train_mode(self) -> None:
        super().train_mode()
        self.discriminator.train()
        self.amp_normalizer.train()

    def eval_mode(self) -> None:
        super().eval_mode()
        self.discriminator.eval()
        self.amp_normalizer.eval()

    def save(self) -> dict:
        d = super().save()
        d["discriminator_state_dict"] = self.discriminator.state_dict()
        d["discriminator_optimizer_state_dict"] = self.disc_optimizer.state_dict()
        d["amp_normalizer_state_dict"] = self.amp_normalizer.state_dict()
        return d

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        iteration = super().load(loaded_dict, load_cfg, strict)
        if load_cfg is None or load_cfg.get("discriminator", True):
            self.discriminator.load_state_dict(loaded_dict["discriminator_state_dict"], strict=strict)
            self.amp_normalizer.load_state_dict(loaded_dict["amp_normalizer_state_dict"], strict=strict)
            if load_cfg is None or load_cfg.get("optimizer"):  # as PPO's own optimiser (a warm start: fresh)
                self.disc_optimizer.load_state_dict(loaded_dict["discriminator_optimizer_state_dict"])
        return iteration


def make_discriminator(cfg: AMPConfig) -> torch.nn.Module:
    """The discriminator ``cfg`` describes, over (N, amp_steps · amp_dim) windows (2: pairs)."""
    dim = cfg.amp_steps * cfg.amp_dim
    if cfg.discriminator == "pfnn":
        return PFNNDiscriminator(dim, cfg.hidden_dims, cfg.activation, cfg.pfnn_control_points, cfg.pfnn_cyclic)
    return MLPDiscriminator(dim, cfg.hidden_dims, cfg.activation)


def discriminator_loss(discriminator, cfg: AMPConfig, policy_x: torch.Tensor, policy_phase: torch.Tensor,
                       expert_x: torch.Tensor, expert_phase: torch.Tensor) -> tuple[torch.Tensor, dict]:
    """The discriminator's training loss on normalised (N, 2F) policy and expert pairs and its stats.

    BCE (or LSGAN) + ``grad_penalty`` · mean‖∂D/∂x‖² on the expert inputs + ``logit_reg`` · Σw²_head +
    ``weight_decay`` · Σw², with ``input_noise`` added to both sets first. Stats: the loss, the
    penalty, the accuracy on each set (policy: logit < 0, expert: logit > 0) and the mean logits.
    """
    if cfg.input_noise > 0:
        policy_x = policy_x + cfg.input_noise * torch.randn_like(policy_x)
        expert_x = expert_x + cfg.input_noise * torch.randn_like(expert_x)
    expert_x = expert_x.detach().requires_grad_(True)
    d_policy = discriminator(policy_x, policy_phase)
    d_expert = discriminator(expert_x, expert_phase)
    if cfg.loss == "lsgan":
        loss = 0.5 * (((d_expert - 1.0) ** 2).mean() + ((d_policy + 1.0) ** 2).mean())
    else:
        loss = 0.5 * (F.binary_cross_entropy_with_logits(d_expert, torch.ones_like(d_expert))
                      + F.binary_cross_entropy_with_logits(d_policy, torch.zeros_like(d_policy)))
    penalty = gradient_penalty(d_expert, expert_x)
    logit_reg = discriminator.head_weights().pow(2).sum()
    decay = sum(p.pow(2).sum() for name, p in discriminator.named_parameters() if "weight" in name)
    total = loss + cfg.grad_penalty * penalty + cfg.logit_reg * logit_reg + cfg.weight_decay * decay
    stats = {"amp_disc": loss.item(), "amp_grad_penalty": penalty.item(),
             "amp_acc_policy": (d_policy < 0).float().mean().item(),
             "amp_acc_expert": (d_expert > 0).float().mean().item(),
             "amp_logit_expert": d_expert.mean().item(), "amp_logit_policy": d_policy.mean().item()}
    return total, stats


def gradient_penalty(logits: torch.Tensor, inputs: torch.Tensor) -> torch.Tensor:
    """mean_i ‖∂ logit_i / ∂ x_i‖² (inputs must require grad; the graph is kept for backward)."""
    grad, = torch.autograd.grad(logits.sum(), inputs, create_graph=True)
    return grad.pow(2).sum(dim=-1).mean()
