"""Typed configuration of the pointing environment, and the target workspace."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from motions.dataset import DEFAULT_DATASET
from motions.humanoid import EMBODIMENTS, TIMESTEP

GOAL_GATES = ("cap_latch", "hold", "hold_latch", "latch", "none", "ramp")
"""When r_G is paid: only while the reference clip holds its point; ramped in over the clip's raise,
paid in the hold and, after it, latched at the hold's best r_pt whatever the pose ("latch"); at every
step; or ramped in over the raise, paid in the hold, and not after it (``pointing_task.kernels``)."""
ACTION_OFFSETS = ("rest", "zero")
"""What a = 0 means: the PD targets of the task's mean rest pose ("rest": a = 0 holds the character
still at rest), or joint angle 0 for every hinge ("zero": the arms straight down, the shipped
policies before session 6)."""

WORKSPACE = {"radius_m": (0.3, 5.0), "height_m": (0.0, 3.5), "azimuth_deg": (-135.0, 135.0)}
"""Targets the environment accepts, around the standing character (world frame, pelvis above the
origin, facing +x): horizontal distance from the vertical axis through the pelvis, height above the
floor, azimuth from the facing direction (+ to the left). The training targets (az ±80°, r 1.6–2.8 m,
h 0.2–2.7 m) lie well inside it."""


class TargetError(ValueError):
    """A pointing target that is not finite or lies outside :data:`WORKSPACE`."""


def validate_targets(targets: np.ndarray) -> np.ndarray:
    """Check (N, 3) world targets against :data:`WORKSPACE`; return them as float64.

    Raises:
        TargetError: naming the first offending target and the violated range.
    """
    t = np.asarray(targets, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 3:
        raise TargetError(f"targets must have shape (N, 3) in world metres, got {t.shape}")
    bad = ~np.all(np.isfinite(t), axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise TargetError(f"target {i} is not finite: {t[i].tolist()}")
    far = np.abs(t).max(axis=1) > 1e3  # metres: no workspace is this big; keep the numbers below readable
    if far.any():
        i = int(np.flatnonzero(far)[0])
        raise TargetError(f"target {i} {[float(f'{v:.4g}') for v in t[i]]} is outside the workspace: a coordinate "
                          f"beyond 1 km (radius must be in {list(WORKSPACE['radius_m'])} m); see "
                          "pointing_task.config.WORKSPACE")
    checks = (
        ("radius_m", np.hypot(t[:, 0], t[:, 1])),
        ("height_m", t[:, 2]),
        ("azimuth_deg", np.degrees(np.arctan2(t[:, 1], t[:, 0]))),
    )
    for name, value in checks:
        lo, hi = WORKSPACE[name]
        out = (value < lo) | (value > hi)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise TargetError(f"target {i} {np.round(t[i], 3).tolist()} is outside the workspace: "
                              f"{name.rsplit('_', 1)[0]} {value[i]:.3f} not in [{lo}, {hi}] "
                              f"({name.rsplit('_', 1)[1]}); see pointing_task.config.WORKSPACE")
    return t


@dataclasses.dataclass
class PointingEnvCfg:
    """Everything that defines a pointing environment (one registered task = one of these)."""

    embodiment: str = "upper_body"
    """``"upper_body"`` (pelvis welded, 18 hinges, no contacts) or ``"full_body"`` (free root, floor)."""
    dataset: str = str(DEFAULT_DATASET)
    """Dataset folder whose training clips (and ``clusters.json``) the task uses."""
    num_clusters: int | str = "natural"
    """Which partition ``cluster`` refers to: ``"natural"`` (MeanShift count) or 1, 3, 8."""
    cluster: int | None = None
    """Cluster of that partition whose clips the task draws, or None for every training clip."""
    control_hz: float = 30.0
    """Policy rate; physics runs at 120 Hz, so 30 Hz is 4 substeps per env step."""
    target_box_m: float = 0.20
    """Edge of the cube, centred on the clip's target, that training targets are drawn from (paper)."""
    target_region_fraction: float = 0.0
    """Share of training episodes whose target is drawn instead uniformly from the task's dispatch
    region: the training targets' half-cylinder (height, arc and radius ranges, the paper's test-target
    sampler), restricted for a cluster task to the points whose nearest training target is in the
    cluster, which is where evaluation sends the cluster's policy. The episode's clip is then the
    task clip nearest the target, of the hand the data uses on that side (as in evaluation). Ours
    (session 15): with clip target + box alone a cluster policy sees 7–17 targets ±10 cm, and the
    K8-1 policy pointed its forearm at one azimuth for targets 50° apart. Tried, not adopted: at 0.5,
    K8-1 reached 0.501 on its grid points in 8 min against 0.530 without (docs/learner.md). 0: off."""
    phase_input: bool = True
    """Give the policy the phase p = t / T_clip ("AMP base"); False is "AMP base no runtime"."""
    segment_phase: bool = False
    """The phase (the policy's input and the discriminator's) is aligned to the clip's segments:
    piecewise linear in time through its raise, hold start, hold end and return to rest, which map
    to the clips' median t / T_clip (``MotionLibrary.phase``). Ours: with t / T_clip the clips' hold
    ends anywhere in 0.53–0.65, and the policies began their retraction inside the hold."""
    hold_still_phase: bool = False
    """The phase's clock stops through the clip's hold: p = (t − h(t)) / (T_clip − H), h(t) the part
    of the hold (H long) behind t. It still goes 0 → 1 over the clip, is constant while the clip
    holds, and moves again as the hold ends. Ours (session 35): a policy's action is a smooth
    function of its phase, and a phase that advances through the hold lets the arm move as the
    hold goes on: with the phase input frozen at its hold-start value, the shipped amp_base and
    amp_pfnn_1 policies hold at 0.027 and 0.007 m/s instead of sinking 16–21 cm
    (``benchmarks/hold_phase_probe.py``). The policy's, the critic's and the discriminator's phase
    (``MotionLibrary.phase``). Not with ``segment_phase``."""
    hand_input: bool = True
    """Give the policy the reference clip's pointing hand (+1 right, −1 left): near the midline either
    hand is plausible, and r_G is paid for the clip's hand only."""
    mirror_left: bool = False
    """Show the policy every left-hand episode mirrored, as the right-hand one it mirrors, and mirror
    its actions back (:mod:`pointing_task.symmetry`): one network learns one arm's pointing and does
    the other side by symmetry. The discriminator, the rewards and the recorded motion are the real
    ones. Ours; needs a dataset with its mirrors (the shipped one, or ``import-bvh``)."""
    aim_input: bool = True
    """Give the policy the clip hand's unit elbow→wrist and wrist→target directions (root frame), the
    two vectors whose angle r_pt scores. The paper gives the target position only; with it the policy
    must learn the forearm's geometry before it can aim (``benchmarks/time_to_accuracy.py`` with
    ``--set env.aim_input=false``, docs/learner.md)."""
    disc_target_input: bool = False
    """Give the discriminator the target too: each frame's φ(s) gets the episode's world target
    appended (policy pairs), and each expert pair its clip's target plus the same uniform offset in
    the target box as a training target, so that the style reward asks "does this move like the clips
    for this target", not "like the clips of the task": a target-conditioned discriminator. Ours
    (session 15): a cluster's clips crowd at a few azimuths (K8-1: 8 of 17 within 3°), and its policy
    turned the forearm only 0.4° per degree of target azimuth across its cluster where amp_base,
    whose clips spread evenly, turns 0.9°. Tried, not adopted: K8-1 0.527 on its grid points in 8 min
    (0.530 without), K8-3 0.583 (0.594), the forearm as unturned (docs/learner.md). Off by default."""
    amp_steps: int = 2
    """Frames one control step apart in each sample the discriminator sees: [φ(s_t−K+2), …, φ(s_t),
    φ(s_t+1)]. 2 is the pair of AMP (Peng et al. 2021) and IsaacGymEnvs; ASE, CALM, PHC and MimicKit
    use 10. A pair shows one step's velocity, so a hold that sinks 3 mm a frame or a stroke with the
    wrong speed profile looks like the clips in every pair; a window of K frames shows the drift
    and the profile (ours, session 35). At a reset the earlier frames come from the clip before the
    start time (clamped at its first frame), and the expert windows are drawn the same way, so
    neither set has a tell the other lacks."""
    goal_gate: str = "none"
    """``"none"``: r_G at every step (the paper); ``"hold"``: only while the reference clip holds its
    point; ``"ramp"``: ramped in over the raise, paid in the hold, 0 after; ``"latch"``: as ramp, and
    after the hold the hold's best r_pt whatever the pose (keeping the arm up earns nothing more, and
    never raising earns the rest pose's poor r_pt for the whole episode); ``"hold_latch"``: paid only
    in the hold, then latched as "latch" (no ramp: being up before the clip is earns nothing, session
    11); ``"cap_latch"``: as "latch", but over the raise r_G = min(r_pt, w·R_PT_MAX), the ramp's
    weight w a cap instead of a factor: an arm that keeps up with the ramp earns all of it and one
    ahead of it nothing more, so neither setting off early nor rushing the raise pays (session 12). "none" learned more accurate holds with no loss of the gesture's structure in
    ``benchmarks/goal_gate_experiment.py`` (docs/environment.md)."""
    rest_sigma_m: float = 0.0
    """> 0: after the clip's hold, also reward the pointing wrist's return to where the clip's wrist
    rests (its first frame): R_PT_MAX·exp(−(d/σ)²), weighted from 0 at the hold's end to 1 when the
    clip's hand is back at rest (``kernels.rest_weight``). Ours, not the paper's: with r_G paid only
    up to the hold, retraction is left to the discriminator alone, which teaches it slowly
    (docs/learner.md). 0 (default): off."""
    rest_after_point: bool = False
    """Scale the rest reward by how much better than its start pose this episode's hold pointed:
    (best r_pt of the hold − r_pt at the start) / (R_PT_MAX − r_pt at the start), clipped to [0, 1].
    Retraction is paid only after a point, so staying at rest is no shortcut (with it unscaled some
    clusters never learned to raise; scaled by best r_pt / R_PT_MAX alone, as until session 6, an arm
    that never rose still earned ~27 % of it: docs/learner.md)."""
    rest_after_raise: bool = False
    """Instead of ``rest_after_point``'s gain, scale the rest reward by how far this episode's hold took
    the pointing wrist from its rest: min(1, farthest distance in the hold / (``kernels.RAISE_SHARE`` · d₀)),
    d₀ the clip wrist's distance from its rest when the clip's hold ends (``rest_progress``'s). Never
    raising earns none of it; an arm raised at least half the clip's way earns all of it, however well
    it pointed. Ours (session 14): with ``rest_after_point``'s gain, a target that the arm at rest already
    points at fairly well (low, to the side) pays half the rest reward or less, and the one-policy
    variants left 14 % of the grid's wrists 10–13 cm short of rest (docs/learner.md)."""
    pace_by_clip: bool = False
    """The goal gate's raise ramp and the rest reward's ramp follow the reference clip's own progress
    (its wrist's share of the way up over the raise, of the way back over the retraction) instead of
    a straight line in time. Ours (session 25): the clips' strokes are bell-shaped (the raise slow to
    start, then 1.5 m/s), and a straight ramp pays an arm that sets off at once and moves at the
    ramp's constant speed: the AMP raises began early and peaked at 1.0–1.2 m/s, the retractions at
    0.6–0.9 against the clips' 1.16."""
    rest_progress: bool = False
    """With ``rest_sigma_m`` > 0: after the hold, pay the share of the way back instead of the
    Gaussian, capped by the ramp: R_PT_MAX·gain·min(1 − d/d₀, w), d₀ the clip wrist's distance from
    its rest when the clip's hold ends, w the rest weight (0 at the hold's end to 1 when the clip is
    back at rest), gain ``rest_after_point``'s. An arm that keeps up with the clip's way back earns
    all of it, one ahead of it nothing more, one behind it loses in proportion. Ours (session 12):
    with the Gaussian (σ 0.25 m) the pull from a raised arm ~0.8 m away is flat, and the policies
    held the arm up through most of the retraction and then dropped it at 2–3 m/s, where the clips
    come back over 1.4 s at 1.3–1.5 m/s."""
    rest_progress_own: bool = False
    """With ``rest_progress``: d₀ is the policy's own pointing wrist's distance from its rest at the
    episode's first step after the clip's hold (≥ 5 cm), not the clip's. Ours (session 35): from the
    clip's d₀, a wrist that sinks through the hold, keeping its forearm on the target (which r_pt
    does not charge), starts the way back already part of the way and is paid for it at once; the
    shipped policies do, and hold 0.15 m/s where the clips hold 0.02. With the phase input frozen
    at its hold-start value the same amp_base policy holds at 0.03 m/s (docs/learner.md). From its
    own d₀ the way back starts at 0 wherever the hold ended."""
    rest_settle_sigma_m: float = 0.0
    """> 0, with ``rest_progress``: once the clip's hand is back at rest, pay R_PT_MAX·gain·exp(−(d/σ)²)
    instead of the share of the way back, so that the last centimetres count. Ours (session 14): with
    the share alone, a wrist 12 cm from rest (of a way back of ~0.8 m) still earned 85 % of it, and the
    one-policy variants left 14 % of the grid's wrists 10–13 cm short of rest, where every clip ends
    within 6 mm of its start. 0 (default): off."""
    rest_before_raise: bool = False
    """With ``rest_sigma_m`` > 0, also pay the rest reward (unscaled) before the clip's raise starts, so
    that the arm waits at rest through the clip's lead-in as the clip's does. Ours: with r_G ramped in
    over the raise, an arm already up when the ramp starts earns more, and the policies raised at
    t = 0 while every clip stands still for its first ~15 % (the speed profile, docs/learner.md)."""
    trim_lead_in: bool = False
    """Start every clip ``lead_in_keep_s`` before its raise: episodes, clip time, the phase, the goal
    gate's clock, reference starts and expert pairs all begin there, and the clip's stand before it
    is not part of the task. Evaluation shows the stand the nearest clip dropped as its first pose held
    still, before the policy runs (:func:`pointing_task.evaluation.policy.rollout_motions`). Ours
    (session 12): the lead-in is a stand still of 0.4–0.9 s that no reward can ask for without a
    trap (``lead_in_sigma_m``); every policy set off at once within it, so its raise came 0.5–0.8 s
    early and its phase was out of step with the clips' for the whole gesture."""
    lead_in_keep_s: float = 0.1
    """With ``trim_lead_in``: seconds of the lead-in kept before each clip's raise starts."""
    lead_in_sigma_m: float = 0.0
    """> 0: before the clip's raise starts, subtract R_PT_MAX·(1 − exp(−(d/σ)²)) from r_G, d the
    pointing wrist's distance to where the clip's wrist rests (its first frame): an arm that waits at
    rest through the lead-in, as every clip's does, pays nothing; one 5 cm off (σ 0.05) pays 63 % of
    R_PT_MAX a step. Ours (session 11): with r_G ramped in over the raise, setting off at once earns
    more, and every policy moved its wrist 5 cm within 0.1 s of the start, where the clips wait
    0.6–1.1 s. A penalty, zero at rest, unlike ``rest_before_raise``'s reward: σ is its own, tight
    (the rest reward's 0.25 m is 4 % off at 5 cm). 0 (default): off."""
    aim_sigma_deg: float = 0.0
    """> 0: wherever r_G pays r_pt, also pay R_PT_MAX·exp(−(θ/σ)²) of the pointing angle θ (ours). r_pt
    is nearly linear in θ (1° costs 0.0055 of its 0.632), too faint beside the style reward to make a
    policy aim within the 2–3° that a mean r_pt of 0.62 needs; this term is steep there. 0: off."""
    aim_in_hold: bool = False
    """With ``aim_sigma_deg`` > 0, pay the aim bonus only while the clip holds, not over its raise.
    Ours (session 26): over the raise the bonus is the ramp's weight times exp(−(θ/σ)²), uncapped,
    so an arm already on the target early in the clip's raise earns up to R_PT_MAX a step more than
    one that keeps up with the ramp, which ``cap_latch`` was meant to stop: a reason to set off early
    and throw the raise."""
    episode_margin_s: float = 0.5
    """Episode length = the clip's duration plus this margin, seconds."""
    random_start_fraction: float = 0.25
    """Fraction of resets initialised at a uniformly random time of the clip (the rest at t = 0)."""
    fall_height_m: float = 0.6
    """full_body: the episode ends (terminated) when the pelvis drops below this height."""
    max_joint_speed: float = 100.0
    """|qvel| above this (rad/s or m/s) counts as a simulation blow-up: the env is reset and counted."""
    action_clip: float = 1.0
    """Actions are clipped to ±this; PD target = offset + action × scale, clamped to the joint's range."""
    action_offset: str = "zero"
    """The PD target of a = 0 (:data:`ACTION_OFFSETS`): "rest" (the dataset's mean first-frame pose,
    so a = 0 holds still), or "zero" (joint angle 0)."""
    action_scale: float = 1.0
    """PD target per unit action, as a multiple of the joint's reach: with offset "zero", max(|range|)
    (1.0 reaches every joint limit); with offset "rest", the largest deviation from the rest pose
    in the dataset's training clips (at least ``pointing_task.actions.MIN_ACTION_REACH``), so that joints the clips
    keep still, such as the trunk, get a small action range and little exploration noise."""
    action_rate_weight: float = 0.0
    """> 0: subtract this × (‖a_t − a_t−1‖² + ‖a_t − 2a_t−1 + a_t−2‖²) from r_G (clipped actions;
    the second difference is exactly the period-2 chatter at the control rate). The action history
    starts at the action that reproduces the start pose, so a reset pays nothing."""
    action_filter: float = 0.0
    """In [0, 1): the PD target is low-pass filtered, target_t = f·target_t−1 + (1 − f)·(offset + a·scale)
    (first order; 0.5 at 30 Hz is a ~3.3 Hz cut-off). The filter starts at the start pose at a reset.
    ``motion_imitation``'s action filter does this against jerky actions (ours, session 19: against the
    first step's kick of the one-policy variant). 0: off."""
    start_ramp_s: float = 0.0
    """> 0: over the first ``start_ramp_s`` seconds of an episode that starts at its clip's start (at
    rest; every evaluation gesture does), the PD target is start + w·(target − start), start the PD
    target that holds the start pose, target the policy's (after ``action_filter``), w = 3τ² − 2τ³ of
    τ = (time since the reset + one step) / start_ramp_s: the policy takes the arm over smoothly.
    Episodes that start mid-clip (``random_start_fraction``) are not ramped: their arm is moving.
    Ours (session 23): every shipped AMP policy sets the wrist off from rest at ~1.2 m/s in its first
    control step (~36 m/s²; the clips at most ~12 m/s² at 30 fps), with or without the action
    filter; a smooth servo start is a controller's property, not something to learn from the 0.3 %
    of samples that are first steps. 0: off."""
    overspeed_weight: float = 0.0
    """> 0: subtract this × max(0, v − v_clips)² (v in m/s) from r_G, where v is the pointing wrist's
    speed over the control step and v_clips the fastest the task's clips' pointing wrists move over
    one control step (``PointingEnv.wrist_speed_limit_mps``). Ours (session 19): the one-policy
    variant's seeds raise at up to 1.5× the clips' fastest in the first 0.3 s, beyond what the
    discriminator stops; no clip moves faster, so a clip-like gesture pays nothing. 0: off."""
    retract_overspeed_weight: float = 0.0
    """> 0: after the clip's hold (clip time after the step past its hold's end), subtract this ×
    max(0, v − v_back)² (v in m/s) from r_G, where v is the pointing wrist's speed over the control
    step and v_back the fastest the task's clips' pointing wrists move over one control step after
    their hold (``PointingEnv.retract_speed_limit_mps``; ~1.6 m/s on the shipped clips, against ~2.1 on
    the raise, which ``overspeed_weight``'s limit is). Ours (session 38): the one-policy variants drop
    the arm at a median peak of 2.06 m/s, faster than any clip goes back
    (``benchmarks/naturalness_diagnosis.py``). At 1.0 on amp_pfnn_1 the way back got later, not
    smoother, and the Fréchet distance grew (2.96× → 4.65× GT-NN's; docs/learner.md). 0: off."""
    overaccel_weight: float = 0.0
    """> 0: subtract this × max(0, α − α_clips)² (α in m/s²) from r_G, where α is the change of the
    pointing wrist's velocity over the control step, per second, and α_clips the largest any of the
    task's clips shows at the control rate (``PointingEnv.wrist_accel_limit_mps2``); the velocity
    before an episode's first step is its clip's there. Ours (session 19): the one-policy variant kicks
    its wrist from rest to ~1.9 m/s in the first control step (~57 m/s²; the clips at most ~12.5).
    0: off."""
    hold_still_weight: float = 0.0
    """> 0: while the clip holds (clip time after the step in [hold start, hold end]), subtract this ×
    (1 − exp(−(e / 0.1 m/s)²)) from r_G, e = max(0, v − v_hold), where v is the pointing wrist's
    speed over the control step and v_hold the fastest any of the task's clips moves its pointing
    wrist over one control step within its hold (``PointingEnv.hold_speed_limit_mps``). Bounded by
    the weight: a raise that runs into the clip's hold must not cost more than pointing pays (a
    squared excess, weight 10, stopped amp_pfnn_8's policies raising: r_pt 0.19–0.28). Ours
    (session 24): the shipped policies drift back 0.1–0.2 m/s through the hold (the clips 0.02)
    with the forearm still on the target: r_pt keeps paying, and the retraction's share of the way
    back is then ahead of its cap. 0: off."""
    hold_sag_weight: float = 0.0
    """> 0: while the clip holds, subtract this × (1 − exp(−(s / 0.05 m)²)) from r_G, s = max(0, D − d
    − s_clips), where d is the pointing wrist's distance from the clip's rest wrist, D the largest d
    of this episode's hold so far, and s_clips the farthest any of the task's clips falls back so
    (``PointingEnv.hold_sag_limit_m``). A position, not a speed: the exploration noise (σ = 0.1 on
    every PD target, each step) moves the wrist faster than the drift it should stop, which made
    ``hold_still_weight``'s signal noise, while a sag accumulates and the noise averages out. Ours
    (session 25): the shipped policies' wrists sink 12 cm through the clip's hold with the forearm
    re-aimed at the target, so r_pt barely pays for holding the reach. 0: off."""
    hold_fall_weight: float = 0.0
    """> 0: while the clip holds, subtract this × (f / 0.05 m)² from r_G, f = max(0, d₀ − d − f_clips),
    where d is the pointing wrist's distance from the clip's rest wrist, d₀ that distance at the
    episode's first step in the hold, and f_clips the farthest any of the task's clips comes back so
    (``PointingEnv.hold_fall_limit_m``). Ours (session 26), after ``hold_sag_weight``: measured from
    the hold's first position instead of the largest so far, and squared instead of bounded, so that
    the exploration noise adds a small cost (the running largest is biased up by the noise, and the
    bounded charge sat near its cap) and the gradient toward holding the reach stays. Never raising
    costs nothing here, and neither does raising on into the hold. 0: off."""
    free_arm_weight: float = 0.0
    """> 0: subtract this × max(0, d − d_clips)² (d in m) from r_G, where d is how far the free
    (non-pointing) wrist is from where the clip's free wrist starts, and d_clips the farthest any of the
    task's clips takes its free wrist from its start (``PointingEnv.free_arm_limit_m``). Ours (session
    20): the one-policy pfnn variant moves its free wrist 11 cm (median; GT-NN 3.6 cm); no clip moves
    it beyond d_clips, so a clip-like free arm pays nothing. 0: off."""
    nthread: int = 0
    """Physics threads of ``mujoco.batch`` (0: all CPUs)."""
    seed: int = 0
    """Seed of clip, start-time and target sampling."""
    device: str = "cpu"
    """Torch device of the returned tensors."""

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(1.0 / (TIMESTEP * self.control_hz)))

    @property
    def step_dt(self) -> float:
        """Seconds per control step."""
        return self.substeps * TIMESTEP

    def check(self) -> "PointingEnvCfg":
        """Raise ValueError naming the first invalid field; return self."""
        def bad(field: str, why: str):
            raise ValueError(f"PointingEnvCfg.{field}: {why} (got {getattr(self, field)!r})")

        if self.embodiment not in EMBODIMENTS:
            bad("embodiment", f"must be one of {EMBODIMENTS}")
        if not (self.num_clusters == "natural" or (isinstance(self.num_clusters, int) and self.num_clusters >= 1)):
            bad("num_clusters", "must be 'natural' or a positive integer")
        if self.cluster is not None and (not isinstance(self.cluster, int) or self.cluster < 0):
            bad("cluster", "must be None or a non-negative integer")
        ratio = 1.0 / (TIMESTEP * self.control_hz) if self.control_hz > 0 else 0.0
        if self.control_hz <= 0 or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            bad("control_hz", f"must divide the {1 / TIMESTEP:g} Hz physics rate")
        if not 0.0 <= self.target_box_m <= 1.0:
            bad("target_box_m", "must be in [0, 1] metres")
        if not 0.0 <= self.target_region_fraction <= 1.0:
            bad("target_region_fraction", "must be in [0, 1]")
        if self.hold_still_phase and self.segment_phase:
            bad("hold_still_phase", "is an alternative to segment_phase: set one of the two")
        if not isinstance(self.amp_steps, int) or not 2 <= self.amp_steps <= 64:
            bad("amp_steps", "must be an integer in [2, 64]")
        if self.goal_gate not in GOAL_GATES:
            bad("goal_gate", f"must be one of {GOAL_GATES}")
        if not (0.0 <= self.rest_sigma_m <= 1.0):
            bad("rest_sigma_m", "must be in [0, 1] metres")
        if not (0.0 <= self.rest_settle_sigma_m <= 1.0):
            bad("rest_settle_sigma_m", "must be in [0, 1] metres")
        if self.rest_after_raise and self.rest_after_point:
            bad("rest_after_raise", "is an alternative to rest_after_point's gain: set one of the two")
        if not (0.0 <= self.lead_in_keep_s <= 2.0):
            bad("lead_in_keep_s", "must be in [0, 2] seconds")
        if not (0.0 <= self.lead_in_sigma_m <= 1.0):
            bad("lead_in_sigma_m", "must be in [0, 1] metres")
        if not 0.0 <= self.aim_sigma_deg <= 90.0:
            bad("aim_sigma_deg", "must be in [0, 90] degrees")
        if self.episode_margin_s < 0:
            bad("episode_margin_s", "must be ≥ 0")
        if not 0.0 <= self.random_start_fraction <= 1.0:
            bad("random_start_fraction", "must be in [0, 1]")
        if self.max_joint_speed <= 0 or not math.isfinite(self.max_joint_speed):
            bad("max_joint_speed", "must be a positive number")
        if self.action_clip <= 0:
            bad("action_clip", "must be positive")
        if self.action_offset not in ACTION_OFFSETS:
            bad("action_offset", f"must be one of {ACTION_OFFSETS}")
        if not (0.0 < self.action_scale <= 4.0):
            bad("action_scale", "must be in (0, 4]")
        if not (0.0 <= self.action_rate_weight < math.inf):
            bad("action_rate_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.action_filter < 1.0):
            bad("action_filter", "must be in [0, 1)")
        if not (0.0 <= self.start_ramp_s <= 2.0):
            bad("start_ramp_s", "must be in [0, 2] seconds")
        if not (0.0 <= self.overspeed_weight < math.inf):
            bad("overspeed_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.retract_overspeed_weight < math.inf):
            bad("retract_overspeed_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.overaccel_weight < math.inf):
            bad("overaccel_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.hold_still_weight < math.inf):
            bad("hold_still_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.hold_sag_weight < math.inf):
            bad("hold_sag_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.hold_fall_weight < math.inf):
            bad("hold_fall_weight", "must be a finite number ≥ 0")
        if not (0.0 <= self.free_arm_weight < math.inf):
            bad("free_arm_weight", "must be a finite number ≥ 0")
        if self.nthread < 0:
            bad("nthread", "must be ≥ 0")
        return self
