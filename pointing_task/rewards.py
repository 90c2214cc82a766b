"""Rewards of the pointing task. r_pt has one definition, in :mod:`motions.reward`; it is re-exported
here because the task layer is where users look for it.

:func:`goal_reward` is the plain-Python reference of the env's per-step task reward r_G — the goal gate,
the aim bonus, the latch, the rest reward and the action-rate penalty — for one environment and one
step. The env computes the same thing for every environment at once in the numba kernel
``pointing_task.kernels.evaluate_step`` (and subtracts the action-rate term in ``PointingVecEnv.advance``);
``tests/test_env.py`` checks the two equal on rollouts. Read this one to know what a policy is paid.
"""

from __future__ import annotations

import dataclasses
import math

from motions.reward import R_PT_MAX, pointing_angle, pointing_reward, reward_from_angle, reward_to_angle_deg
from pointing_task.kernels import RAISE_SHARE

__all__ = ["RAISE_SHARE", "R_PT_MAX", "ClipTiming", "goal_reward", "hold_raise", "pointing_angle", "pointing_reward",
           "retract_own", "reward_from_angle", "reward_to_angle_deg"]


@dataclasses.dataclass(frozen=True)
class ClipTiming:
    """The reference clip's phase times, seconds from its first frame."""

    raise_start: float
    hold_start: float
    hold_end: float
    rest: float
    """When the clip's hand is back at rest (its ``phase_bounds[3]``)."""


def goal_weight(gate: str, t: float, clip: ClipTiming) -> float:
    """The weight of r_pt at clip time ``t``: 1 always (``"none"``); 1 in the hold, else 0 (``"hold"``);
    0 before the raise, rising linearly over the raise, 1 in the hold, 0 after (``"ramp"``, ``"latch"``,
    ``"cap_latch"``; ``"hold_latch"`` as ``"hold"``)."""
    if gate == "none":
        return 1.0
    if clip.hold_start <= t <= clip.hold_end:
        return 1.0
    if gate in ("ramp", "latch", "cap_latch") and clip.raise_start <= t < clip.hold_start:
        return (t - clip.raise_start) / (clip.hold_start - clip.raise_start)
    return 0.0


def goal_reward(angle_rad: float, t: float, clip: ClipTiming, *, gate: str = "none", hold_best: float = 0.0,
                start_r_pt: float = 0.0, wrist_to_rest_m: float = 0.0, rest_sigma_m: float = 0.0,
                rest_after_point: bool = False, rest_before_raise: bool = False, rest_progress: bool = False,
                retract_from_m: float = 1.0, lead_in_sigma_m: float = 0.0,
                rest_after_raise: bool = False, hold_raise_m: float = 0.0, rest_settle_sigma_m: float = 0.0,
                aim_sigma_deg: float = 0.0, aim_in_hold: bool = False,
                action_rate: float = 0.0, action_rate_weight: float = 0.0,
                ramp_t: float | None = None) -> tuple[float, float]:
    """r_G of one step, and the hold's best r_pt after it (``pointing_task.config.PointingEnvCfg``).

    Args:
        angle_rad: ∠(wrist→target, elbow→wrist) of the clip's hand after the step.
        t: the clip time after the step, seconds.
        clip: the reference clip's phase times.
        gate, rest_sigma_m, rest_after_point, rest_before_raise, rest_progress, lead_in_sigma_m,
            rest_after_raise, rest_settle_sigma_m, aim_sigma_deg, aim_in_hold, action_rate_weight: the env config's
            fields of those names.
        retract_from_m: ``rest_progress``'s d₀, the clip wrist's distance from its rest at the hold's end.
        hold_best: the best r_pt of this episode's hold before the step.
        hold_raise_m: ``rest_after_raise``'s: the farthest the wrist has been from its rest in this
            episode's hold, metres, after the step (:func:`hold_raise`).
        start_r_pt: r_pt of the episode's start pose.
        wrist_to_rest_m: the clip hand's wrist distance to where the clip's wrist rests (its first frame).
        action_rate: ‖a_t − a_t−1‖² + ‖a_t − 2a_t−1 + a_t−2‖² of the clipped actions.
        ramp_t: the clock of the raise's and the rest reward's ramps, if not ``t``: with ``pace_by_clip``
            the paced time (``pointing_task.kernels.paced_time``), which keeps every phase time.
    """
    r_pt = reward_from_angle(angle_rad)
    tr = t if ramp_t is None else ramp_t
    weight = goal_weight(gate, tr, clip)
    # cap_latch: over the raise the weight caps r_pt (weight · R_PT_MAX), so being ahead earns nothing
    goal = min(r_pt, weight * R_PT_MAX) if gate == "cap_latch" else weight * r_pt
    in_hold = clip.hold_start <= t <= clip.hold_end
    if aim_sigma_deg > 0 and weight > 0 and (in_hold or not aim_in_hold):  # a sharp bonus for aiming within a few degrees
        goal += weight * R_PT_MAX * math.exp(-(angle_rad / math.radians(aim_sigma_deg)) ** 2)
    if gate in ("latch", "hold_latch", "cap_latch") and t > clip.hold_end:  # after the hold: the hold's best, whatever the pose
        goal = hold_best
    if clip.hold_start <= t <= clip.hold_end:
        hold_best = max(hold_best, r_pt)
    if rest_sigma_m > 0:
        if t <= clip.hold_end:
            ramp = 0.0
        else:  # from 0 at the hold's end to 1 when the clip's hand is back at rest
            ramp = 1.0 if tr >= clip.rest else (tr - clip.hold_end) / (clip.rest - clip.hold_end)
        gain = 1.0
        if rest_after_point:  # as much as the hold pointed better than the start pose did
            gain = min(max((hold_best - start_r_pt) / max(R_PT_MAX - start_r_pt, 1e-6), 0.0), 1.0)
        elif rest_after_raise:  # as much as the hold raised the wrist: all of it from RAISE_SHARE of the clip's way
            gain = min(hold_raise_m / (RAISE_SHARE * retract_from_m), 1.0)
        if rest_before_raise and t < clip.raise_start:
            goal += R_PT_MAX * math.exp(-(wrist_to_rest_m / rest_sigma_m) ** 2)
        elif rest_progress and rest_settle_sigma_m > 0 and t >= clip.rest:  # the clip is back: settle at rest
            goal += gain * R_PT_MAX * math.exp(-(wrist_to_rest_m / rest_settle_sigma_m) ** 2)
        elif rest_progress:  # the share of the way back, capped by the ramp
            goal += gain * R_PT_MAX * min(max(0.0, 1.0 - wrist_to_rest_m / retract_from_m), ramp)
        else:
            goal += ramp * gain * R_PT_MAX * math.exp(-(wrist_to_rest_m / rest_sigma_m) ** 2)
    if lead_in_sigma_m > 0 and t < clip.raise_start:  # waiting at rest for the clip's raise costs nothing
        goal -= R_PT_MAX * (1.0 - math.exp(-(wrist_to_rest_m / lead_in_sigma_m) ** 2))
    return goal - action_rate_weight * action_rate, hold_best


def retract_own(retract_own_m: float, t: float, clip: ClipTiming, wrist_to_rest_m: float) -> float:
    """``rest_progress_own``'s d₀ after a step at clip time ``t``: NaN until the clip's hold has ended,
    then the wrist's distance from its rest at the first step past it (≥ 5 cm), kept for the episode
    (``retract_own_m`` before the step). Pass it as ``goal_reward``'s ``retract_from_m`` once set."""
    if math.isnan(retract_own_m) and t > clip.hold_end:
        return max(0.05, wrist_to_rest_m)
    return retract_own_m


def hold_raise(hold_raise_m: float, t: float, clip: ClipTiming, wrist_to_rest_m: float) -> float:
    """``rest_after_raise``'s state after a step at clip time ``t``: the farthest the wrist has been
    from its rest in the hold (``hold_raise_m`` before the step)."""
    return max(hold_raise_m, wrist_to_rest_m) if clip.hold_start <= t <= clip.hold_end else hold_raise_m
