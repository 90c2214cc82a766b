"""Compiled (numba) per-step loops of the environment: one call each instead of ~100 small numpy ops.

With 64 contact-free upper-body envs MuJoCo needs ~1 ms per control step on two cores; a numpy
implementation of the bookkeeping below took 0.5–0.7 ms more. These loops do the same work row by
row in ~20 µs. The math they use is the project's single definitions: :func:`motions.reward.vector_angle`
and :func:`motions.reward.reward_from_angle` for r_pt, :func:`motions.features.amp_row` for φ(s).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from motions.features import amp_row
from motions.reward import R_PT_MAX, r_pt_of_angle, vector_angle

RAISE_SHARE = 0.5
"""``rest_after_raise``: a hold that took the wrist this share of the clip's distance from rest (or more)
earns all of the rest reward after it, one that stayed at rest none."""


@numba.njit(cache=True)
def apply_actions(actions, clip, offset, scale, lo, hi, ctrl, previous, before, rate) -> None:
    """ctrl[i, j] = clamp(offset[j] + clamp(actions[i, j], ±clip) · scale[j], lo[j], hi[j]); the
    action-rate measure rate[i] = ‖a − a_prev‖² + ‖a − 2 a_prev + a_before‖² of the clipped actions,
    and the history shifted (``before`` ← ``previous`` ← a)."""
    for i in range(actions.shape[0]):
        total = 0.0
        for j in range(actions.shape[1]):
            a = min(max(actions[i, j], -clip), clip)
            ctrl[i, j] = min(max(offset[j] + a * scale[j], lo[j]), hi[j])
            first = a - previous[i, j]
            second = first - (previous[i, j] - before[i, j])
            total += first * first + second * second
            before[i, j] = previous[i, j]
            previous[i, j] = a
        rate[i] = total


GATE_CODES = {"none": 0, "hold": 1, "ramp": 2, "latch": 3, "hold_latch": 4, "cap_latch": 5}
"""``PointingEnvCfg.goal_gate`` → the integer the kernels take."""


@numba.njit(cache=True)
def goal_weight(gate, t, raise_start, hold_start, hold_end) -> float:
    """The weight of r_G at clip time ``t`` (seconds): 1 always (gate 0, "none"); 1 in the hold, else 0
    (1, "hold"); 0 before the raise, rising linearly over the raise to 1 at the hold, 1 in the hold, 0
    after it (2, "ramp"; also 3, "latch", whose r_G after the hold is the hold's best r_pt instead:
    :func:`evaluate_step`); 4, "hold_latch": as "hold", latched after it as "latch"; 5, "cap_latch": as
    "latch", but over the raise the weight caps r_G instead of scaling it (:func:`evaluate_step`)."""
    if gate == 0:
        return 1.0
    if hold_start <= t <= hold_end:
        return 1.0
    if (gate == 2 or gate == 3 or gate == 5) and raise_start <= t < hold_start:
        return (t - raise_start) / (hold_start - raise_start)
    return 0.0


@numba.njit(cache=True)
def rest_weight(t, hold_end, end) -> float:
    """The weight of the rest reward at clip time ``t``: 0 until the hold ends, rising linearly over
    the clip's retraction to 1 when its hand is back at rest, 1 after."""
    if t <= hold_end:
        return 0.0
    if t >= end:
        return 1.0
    return (t - hold_end) / (end - hold_end)


@numba.njit(cache=True)
def paced_time(pace, pace_fps, c, t) -> float:
    """Clip time ``t`` warped for the gate's and the rest reward's ramps (``pace_by_clip``): over the
    raise and over the retraction, the time at which a straight ramp would reach the clip's own
    share of the way (``pace``: (clips, frames) warped time at each clip frame, −1 past the clip's
    last frame; no columns: off, ``t`` itself). The phase knots map to themselves."""
    if pace.shape[1] == 0:
        return t
    f = t * pace_fps[c]
    if f <= 0.0:
        return t
    i0 = int(f)
    if i0 + 1 >= pace.shape[1] or pace[c, i0 + 1] < 0.0:
        return t
    a = f - i0
    return pace[c, i0] + a * (pace[c, i0 + 1] - pace[c, i0])


@numba.njit(cache=True)
def squared_distance(p, q) -> float:
    """‖p − q‖² of two 3-vectors."""
    d2 = 0.0
    for a in range(3):
        d2 += (p[a] - q[a]) ** 2
    return d2


@numba.njit(cache=True)
def evaluate_step(site_xpos, qpos, qvel, warning, bad_warnings, targets, clip, clip_right, elbow_sites, wrist_sites,
                  time, dt, steps, limit, raise_start, hold_start, hold_end, gate, rest_end, rest_wrist, rest_sigma,
                  rest_after_point, rest_before_raise, rest_progress, retract_from, lead_in_sigma, hold_best, start_r_pt,
                  rest_after_raise, hold_raise, settle_sigma, aim_sigma, aim_in_hold, max_speed, free_root,
                  fall_height, pace, pace_fps, rest_own, retract_own, goal, angle_deg, active, blown, fallen, terminated, truncated) -> np.ndarray:
    """Advance the clocks and judge one control step for every env (writes the ``goal`` … arrays).

    Returns:
        [mean r_G, blow-ups, falls, mean angle over gated envs (NaN if none)].
    """
    n = qpos.shape[0]
    goal_sum, angle_sum, n_active, n_blown, n_fallen = 0.0, 0.0, 0, 0, 0
    for i in range(n):
        time[i] += dt
        steps[i] += 1
        c = clip[i]
        speed_ok = True
        for j in range(qvel.shape[1]):
            if not abs(qvel[i, j]) < max_speed:  # NaN fails too
                speed_ok = False
                break
        warned = False  # MuJoCo's own NaN/instability check fired (it has reset that simulation)
        for w_id in bad_warnings:
            warned = warned or warning[i, w_id, 1] > 0
        blown[i] = warned or not speed_ok
        h = 1 if clip_right[c] else 0
        e, w = elbow_sites[h], wrist_sites[h]
        ang = vector_angle(targets[i, 0] - site_xpos[i, w, 0], targets[i, 1] - site_xpos[i, w, 1],
                           targets[i, 2] - site_xpos[i, w, 2], site_xpos[i, w, 0] - site_xpos[i, e, 0],
                           site_xpos[i, w, 1] - site_xpos[i, e, 1], site_xpos[i, w, 2] - site_xpos[i, e, 2])
        angle_deg[i] = math.degrees(ang)
        tp = paced_time(pace, pace_fps, c, time[i])  # the ramps' clock (time[i] itself unless paced)
        weight = goal_weight(gate, tp, raise_start[c], hold_start[c], hold_end[c])
        active[i] = weight > 0.0
        r_pt = r_pt_of_angle(ang)
        if gate == 5:  # capped: an arm ahead of the ramp earns no more than one keeping up with it
            goal[i] = min(r_pt, weight * R_PT_MAX) if (active[i] and not blown[i]) else 0.0
        else:
            goal[i] = weight * r_pt if (active[i] and not blown[i]) else 0.0
        if aim_sigma > 0.0 and active[i] and not blown[i] and (
                not aim_in_hold or hold_start[c] <= time[i] <= hold_end[c]):  # a sharp bonus for aiming within a few degrees
            goal[i] += weight * R_PT_MAX * math.exp(-(ang / aim_sigma) ** 2)
        if (gate == 3 or gate == 4 or gate == 5) and time[i] > hold_end[c] and not blown[i]:  # latched: the pose no longer matters
            goal[i] = hold_best[i]
        if hold_start[c] <= time[i] <= hold_end[c] and not blown[i]:
            hold_best[i] = max(hold_best[i], r_pt)
            if rest_after_raise:  # how far from rest the hold took the wrist
                hold_raise[i] = max(hold_raise[i], math.sqrt(squared_distance(site_xpos[i, w], rest_wrist[c])))
        if rest_own and time[i] > hold_end[c] and math.isnan(retract_own[i]) and not blown[i]:
            # the way back starts where this hold ended, not where the clip's did
            retract_own[i] = max(0.05, math.sqrt(squared_distance(site_xpos[i, w], rest_wrist[c])))
        d0 = retract_own[i] if rest_own and not math.isnan(retract_own[i]) else retract_from[c]
        if rest_sigma > 0.0 and not blown[i]:  # back to rest after the hold: R_PT_MAX·exp(−(d/σ)²)
            ramp = rest_weight(tp, hold_end[c], rest_end[c])
            gain = 1.0
            if rest_after_point:  # only as much as the hold pointed better than the start pose did:
                # never raising (hold_best = the rest pose's r_pt, ~0.17) earns none of it
                gain = (hold_best[i] - start_r_pt[i]) / max(R_PT_MAX - start_r_pt[i], 1e-6)
                gain = min(max(gain, 0.0), 1.0)
            elif rest_after_raise:  # only as much as the hold raised the wrist, all of it from half the clip's way
                gain = min(hold_raise[i] / (RAISE_SHARE * retract_from[c]), 1.0)
            early = rest_before_raise and time[i] < raise_start[c]  # still at rest until the clip raises
            if early or ramp * gain > 0.0:
                d2 = squared_distance(site_xpos[i, w], rest_wrist[c])
                if early:
                    goal[i] += R_PT_MAX * math.exp(-d2 / (rest_sigma * rest_sigma))
                elif rest_progress and settle_sigma > 0.0 and time[i] >= rest_end[c]:  # the clip is back: settle
                    goal[i] += gain * R_PT_MAX * math.exp(-d2 / (settle_sigma * settle_sigma))
                elif rest_progress:  # the share of the way back, capped by the ramp: keeping up is all it pays
                    back = max(0.0, 1.0 - math.sqrt(d2) / d0)
                    goal[i] += gain * R_PT_MAX * min(back, ramp)
                else:
                    goal[i] += ramp * gain * R_PT_MAX * math.exp(-d2 / (rest_sigma * rest_sigma))
        if lead_in_sigma > 0.0 and not blown[i] and time[i] < raise_start[c]:  # wait at rest for the raise
            d2 = squared_distance(site_xpos[i, w], rest_wrist[c])
            goal[i] -= R_PT_MAX * (1.0 - math.exp(-d2 / (lead_in_sigma * lead_in_sigma)))
        fallen[i] = free_root and (not blown[i]) and qpos[i, 2] < fall_height
        terminated[i] = blown[i] or fallen[i]
        truncated[i] = (steps[i] >= limit[i]) and not terminated[i]
        goal_sum += goal[i]
        if active[i]:
            angle_sum += angle_deg[i]
            n_active += 1
        n_blown += blown[i]
        n_fallen += fallen[i]
    stats = np.empty(4)
    stats[0] = goal_sum / n
    stats[1] = n_blown
    stats[2] = n_fallen
    stats[3] = angle_sum / n_active if n_active else np.nan
    return stats


@numba.njit(cache=True)
def amp_from_sim(rows, qpos, qvel, xmat, site_xpos, hinge_q, hinge_v, key_sites, root_body, free_root,
                 rest_pos, out) -> None:
    """φ(s) of the simulated state of ``rows`` into ``out[rows]`` (see :func:`motions.features.amp_row`)."""
    d, k = hinge_q.shape[0], key_sites.shape[0]
    jpos, jvel = np.empty(d), np.empty(d)
    key = np.empty((k, 3))
    lin, ang = np.zeros(3), np.zeros(3)
    rot = np.eye(3)
    root = rest_pos.copy()
    for r in range(rows.shape[0]):
        i = rows[r]
        for j in range(d):
            jpos[j] = qpos[i, hinge_q[j]]
            jvel[j] = qvel[i, hinge_v[j]]
        for m in range(k):
            for a in range(3):
                key[m, a] = site_xpos[i, key_sites[m], a]
        if free_root:
            for a in range(3):
                root[a] = qpos[i, a]
                lin[a] = qvel[i, a]
                for b in range(3):
                    rot[a, b] = xmat[i, root_body, 3 * a + b]
            for a in range(3):  # free-joint angular velocity is in the body frame: ω_world = R ω_local
                ang[a] = rot[a, 0] * qvel[i, 3] + rot[a, 1] * qvel[i, 4] + rot[a, 2] * qvel[i, 5]
        amp_row(root, rot, lin, ang, jpos, jvel, key, out[i])


@numba.njit(cache=True)
def assemble_observations(sensordata, offset, num_sensor, clip, hand_sign, hand_input, phase_input, time,
                          phase_in, gate, raise_start, hold_start, hold_end, steps, limit, aim_input, site_xpos, xmat,
                          root_body, targets, clip_right, elbow_sites, wrist_sites, pace, pace_fps, out,
                          phase_out) -> None:
    """The critic buffer (N, num_policy + 3) = [policy | phase, goal weight, episode_progress]; the
    phase also into ``phase_out`` (N,). ``aim``: the clip hand's unit elbow→wrist and wrist→target
    directions in the root frame. ``phase_in`` (N,): each env's phase (``MotionLibrary.phase``)."""
    for i in range(out.shape[0]):
        for j in range(num_sensor):
            out[i, j] = sensordata[i, offset + j]
        col = num_sensor
        if aim_input:
            h = 1 if clip_right[clip[i]] else 0
            e, w = elbow_sites[h], wrist_sites[h]
            for k in range(2):
                a = site_xpos[i, w] - site_xpos[i, e] if k == 0 else targets[i] - site_xpos[i, w]
                norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) + 1e-9
                for r in range(3):  # root frame: R^T a, R row-major in xmat
                    out[i, col + r] = (xmat[i, root_body, r] * a[0] + xmat[i, root_body, 3 + r] * a[1]
                                       + xmat[i, root_body, 6 + r] * a[2]) / norm
                col += 3
        phase = phase_in[i]
        phase_out[i] = phase
        if hand_input:
            out[i, col] = hand_sign[clip[i]]
            col += 1
        if phase_input:
            out[i, col] = phase
            col += 1
        out[i, col] = phase
        c = clip[i]
        out[i, col + 1] = goal_weight(gate, paced_time(pace, pace_fps, c, time[i]), raise_start[c], hold_start[c],
                                      hold_end[c])
        out[i, col + 2] = steps[i] / limit[i]
