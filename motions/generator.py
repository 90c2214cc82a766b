"""Synthetic pointing "mocap": a seeded procedural generator (clearly labelled ``source="synthetic"``).

The paper's 52 OptiTrack clips are private. This generator stands in for them, calibrated to what the
paper and the human-pointing literature report (``../shared/reference/data_models.md`` §5):

* targets on a half-cylinder in front of the character (azimuth, height and radius ranges chosen so
  that the Scott bandwidth of the 104 mirrored targets matches the paper's [0.80, 0.36, 0.35] m);
* the hand by the target's side, the switch azimuth drawn per clip and shifted into the non-dominant
  (left) side for a right-handed actor (Stins et al. 2001), with the paper's 25 left / 27 right;
* the pointing pose by IK with the eye–fingertip rule (:mod:`motions.pointing_ik`), per-clip aim
  noise and reach, and a per-actor forearm weight that leaves the forearm a few degrees off;
* neutral → raise → hold → retract → neutral, each joint group on a minimum-jerk profile
  (Flash & Hogan 1985) with gaze leading the arm and proximal-to-distal onsets (Helsen et al. 2000),
  a small drift during the hold and a slow idle sway of the trunk and the resting arm;
* 60 fps, full-body qpos with the pelvis at the standing pose (the root does not move).

Every random number comes from one ``numpy.random.Generator`` seeded by ``seed``, drawn in a fixed
order, so a seed fixes the dataset byte for byte.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np

from motions.clip import Clip
from motions.humanoid import PELVIS_HEIGHT, build_model, hinge_names
from motions.kinematics import full_body_kinematics, full_body_qpos_names, point_speed
from motions.pointing_ik import PointingIK
from motions.reward import angle_between, pointing_reward

GENERATOR_VERSION = "synthetic-pointing-1"


@dataclasses.dataclass(frozen=True)
class SynthConfig:
    """Parameters of the synthetic dataset (all stored in the manifest and in each clip)."""

    num_left: int = 25
    """Original (unmirrored) training clips pointed with the left hand (paper: 25)."""
    num_right: int = 27
    """Original training clips pointed with the right hand (paper: 27)."""
    num_test: int = 10
    """Extra original clips held out for evaluation (mirrored as well); not used for calibration."""
    fps: float = 60.0
    """Frame rate, frames per second."""
    azimuth_deg: tuple[float, float] = (-80.0, 80.0)
    """Target azimuth range about the pelvis axis, degrees from +x (forward), positive to the left."""
    radius_m: tuple[float, float] = (1.6, 2.8)
    """Target distance from the vertical axis through the pelvis, metres."""
    height_m: tuple[float, float] = (0.2, 2.7)
    """Target height above the floor, metres."""
    dominant_hand: str = "right"
    """The actor's dominant hand (the paper's actor: right)."""
    switch_mean_deg: float = 10.0
    """Mean azimuth at which the hand switches, shifted into the non-dominant side, degrees."""
    switch_sd_deg: float = 10.0
    """Per-clip spread of the switch azimuth, degrees."""
    reach_m: tuple[float, float] = (0.66, 0.70)
    """Shoulder → fingertip distance at the pointing pose (arm: 0.73 m), metres."""
    forearm_weight: float = 0.2
    """Per-actor weight of aiming the forearm at the target against the eye–fingertip rule."""
    forearm_weight_jitter: float = 0.3
    """Log-normal spread of that weight per clip."""
    aim_noise_deg: float = 2.0
    """Per-clip angular aiming error (2-D Gaussian sd around the eye–target direction), degrees."""
    neutral_pre_s: tuple[float, float] = (0.3, 0.7)
    """Idle time before the raise, seconds."""
    raise_peak_speed_mps: tuple[float, float] = (1.2, 2.0)
    """Planned peak wrist speed of the raise, m/s; the raise lasts 1.875·D/v for a wrist travel D
    (the minimum-jerk peak), so far targets are reached in proportionally longer time."""
    raise_s: tuple[float, float] = (0.5, 1.4)
    """Bounds of the raise (preparation + stroke) duration, seconds."""
    hold_s: tuple[float, float] = (0.5, 1.5)
    """Post-stroke hold, seconds."""
    retract_peak_speed_mps: tuple[float, float] = (1.0, 1.6)
    """Planned peak wrist speed of the retraction, m/s (slower than the raise)."""
    retract_s: tuple[float, float] = (0.6, 1.6)
    """Bounds of the retraction duration, seconds."""
    neutral_post_s: tuple[float, float] = (0.3, 0.7)
    """Idle time after the retraction, seconds."""
    dominant_speedup: float = 1.08
    """Peak-speed factor of the dominant hand's raise (faster)."""
    dominant_hold_factor: float = 1.1
    """Hold-duration factor of the dominant hand (longer total duration)."""
    gaze_lead_s: tuple[float, float] = (0.1, 0.2)
    """Head turn onset before the arm, seconds."""
    distal_lag_s: tuple[float, float] = (0.03, 0.06)
    """Onset lag shoulder → elbow and elbow → wrist, seconds."""
    sway_deg: tuple[float, float] = (0.3, 0.8)
    """Idle sway amplitude of trunk and resting arm, degrees."""
    sway_period_s: tuple[float, float] = (3.0, 6.0)
    """Idle sway period, seconds."""
    hold_drift_deg: tuple[float, float] = (0.2, 0.6)
    """Amplitude of the slow drift of the pointing arm during the hold, degrees."""
    trunk_yaw_gain: float = 0.3
    """Trunk yaw as a fraction of the target azimuth beyond ±30° (Kaminski et al. 1995)."""


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ clipped to [0, 1] (Flash & Hogan 1985)."""
    t = np.clip(tau, 0.0, 1.0)
    return t**3 * (10.0 + t * (-15.0 + 6.0 * t))


def neutral_posture(names: tuple[str, ...]) -> np.ndarray:
    """Relaxed stance: arms hanging slightly abducted, elbows slightly flexed, (len(names),) rad."""
    q = np.zeros(len(names))
    for side, sign in (("right", -1.0), ("left", 1.0)):
        q[names.index(f"{side}_shoulder_x")] = sign * math.radians(6.0)
        q[names.index(f"{side}_elbow")] = math.radians(12.0)
    return q


def target_from_cylinder(azimuth_deg: float, radius: float, height: float) -> np.ndarray:
    """World xyz of a half-cylinder point (azimuth from +x toward +y)."""
    a = math.radians(azimuth_deg)
    return np.array([radius * math.cos(a), radius * math.sin(a), height])


def _perturb_direction(direction: np.ndarray, sd_deg: float, rng: np.random.Generator) -> np.ndarray:
    """Rotate a unit direction by a 2-D Gaussian angular error (sd per axis, degrees)."""
    d = direction / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    dx, dy = np.radians(rng.normal(0.0, sd_deg, size=2))
    out = d + math.tan(dx) * e1 + math.tan(dy) * e2
    return out / np.linalg.norm(out)


class PointingGenerator:
    """Generate synthetic pointing clips (see the module docstring)."""

    def __init__(self, config: SynthConfig = SynthConfig(), ik_iterations: int = 400):
        self.config = config
        self.ik_iterations = ik_iterations  # the dataset uses 400; the rule-based IK pointer needs ~40
        self.ik = PointingIK()
        self.names = hinge_names(build_model("upper_body"))
        self.neutral = neutral_posture(self.names)
        full_names = full_body_qpos_names()
        self._full_cols = np.array([full_names.index(n) for n in self.names])
        self._full_rest = np.zeros(len(full_names))
        self._full_rest[2] = PELVIS_HEIGHT
        self._full_rest[3] = 1.0
        fk = full_body_kinematics()
        self._rest_eye = fk.keypoints(self._full(self.neutral))[0, fk.keypoint_names.index("eyes")]

    # -- sampling ---------------------------------------------------------------------------------
    def sample_target(self, rng: np.random.Generator) -> tuple[np.ndarray, str, dict]:
        """Draw a target on the half-cylinder and the hand that points at it."""
        c = self.config
        az = rng.uniform(*c.azimuth_deg)
        radius = rng.uniform(*c.radius_m)
        height = rng.uniform(*c.height_m)
        switch = rng.normal(c.switch_mean_deg, c.switch_sd_deg)
        # Azimuth grows to the left (+y); a right-handed actor uses the right hand up to a switch
        # azimuth that lies inside the left half-space.
        if c.dominant_hand == "right":
            hand = "right" if az < switch else "left"
        else:
            hand = "left" if az > -switch else "right"
        facts = {"azimuth_deg": az, "radius_m": radius, "height_m": height, "switch_deg": switch}
        return target_from_cylinder(az, radius, height), hand, facts

    def sample_targets(self, rng: np.random.Generator) -> list[tuple[np.ndarray, str, dict]]:
        """Targets for the training originals with exact hand counts, then the test originals."""
        c = self.config
        quota = {"left": c.num_left, "right": c.num_right}
        train = []
        while len(train) < c.num_left + c.num_right:
            target, hand, facts = self.sample_target(rng)
            if quota[hand] > 0:  # the rule picked a hand whose quota is full: draw again
                quota[hand] -= 1
                train.append((target, hand, facts))
        return train + [self.sample_target(rng) for _ in range(c.num_test)]

    # -- one gesture ------------------------------------------------------------------------------
    def _posture_for(self, target: np.ndarray) -> np.ndarray:
        """Reference posture for the IK: neutral plus trunk yaw for lateral targets."""
        q = self.neutral.copy()
        az = math.degrees(math.atan2(target[1], target[0]))
        excess = math.copysign(max(abs(az) - 30.0, 0.0), az)
        q[self.names.index("abdomen_z")] = math.radians(self.config.trunk_yaw_gain * excess)
        return q

    def _full(self, upper_q: np.ndarray) -> np.ndarray:
        q = self._full_rest.copy()
        q[self._full_cols] = upper_q
        return q

    def _wrist_travel(self, pose_q: np.ndarray, hand: str) -> float:
        """Length of the wrist path of a joint-space interpolation neutral → pose, metres.

        The joint-space path is curved, so this (not the straight distance) sets the peak speed.
        """
        fk = full_body_kinematics()
        s = np.linspace(0.0, 1.0, 17)[:, None]
        kp = fk.keypoints(np.stack([self._full(q) for q in self.neutral + s * (pose_q - self.neutral)]))
        wrist = kp[:, fk.keypoint_names.index(f"{hand}_wrist")]
        return float(np.linalg.norm(np.diff(wrist, axis=0), axis=1).sum())

    def make_clip(self, target: np.ndarray, hand: str, facts: dict, rng: np.random.Generator) -> Clip:
        """Generate one clip pointing at ``target`` with ``hand``, drawing its details from ``rng``."""
        c = self.config
        reach = rng.uniform(*c.reach_m)
        forearm_weight = c.forearm_weight * math.exp(rng.normal(0.0, c.forearm_weight_jitter))
        eye = self._rest_eye
        aim_dir = _perturb_direction(target - eye, c.aim_noise_deg, rng)
        aim_point = eye + aim_dir * np.linalg.norm(target - eye)
        pose = self.ik.solve(aim_point, hand, self._posture_for(target), reach=reach,
                             forearm_weight=forearm_weight, max_iterations=self.ik_iterations)
        travel = self._wrist_travel(pose.qpos, hand)
        timing = self._draw_timing(travel, hand == c.dominant_hand, rng)
        q = self._animate(pose.qpos, hand, timing)
        params = {"target_facts": facts, "reach_m": reach, "forearm_weight": forearm_weight,
                  "aim_point": aim_point.tolist(), "wrist_travel_m": travel,
                  "ik": {"fingertip_error_m": pose.fingertip_error, "iterations": pose.iterations}}
        return self._to_clip(q, target, hand, timing, params)

    def _draw_timing(self, travel: float, dominant: bool, rng: np.random.Generator) -> SimpleNamespace:
        """The gesture's durations, lags, idle sway and hold drift (drawn in this order), and the
        onset times they give (seconds)."""
        c = self.config
        t_pre = rng.uniform(*c.neutral_pre_s)
        v_raise = rng.uniform(*c.raise_peak_speed_mps) * (c.dominant_speedup if dominant else 1.0)
        t_raise = float(np.clip(1.875 * travel / v_raise, *c.raise_s))
        t_hold = rng.uniform(*c.hold_s) * (c.dominant_hold_factor if dominant else 1.0)
        t_retract = float(np.clip(1.875 * travel / rng.uniform(*c.retract_peak_speed_mps), *c.retract_s))
        t_post = rng.uniform(*c.neutral_post_s)
        gaze_lead = rng.uniform(*c.gaze_lead_s)
        lag_elbow, lag_wrist = rng.uniform(*c.distal_lag_s, size=2)
        k = SimpleNamespace(
            t_pre=t_pre, t_raise=t_raise, t_hold=t_hold, t_retract=t_retract, t_post=t_post, gaze_lead=gaze_lead,
            lag_elbow=lag_elbow, lag_wrist=lag_wrist, gaze_return_delay=rng.uniform(0.0, 0.2),
            sway_amp=np.radians(rng.uniform(*c.sway_deg, size=3)), sway_period=rng.uniform(*c.sway_period_s, size=3),
            sway_phase=rng.uniform(0.0, 2.0 * math.pi, size=3),
            drift_amp=np.radians(rng.uniform(*c.hold_drift_deg, size=2)), drift_period=rng.uniform(1.0, 2.5, size=2),
            drift_phase=rng.uniform(0.0, 2.0 * math.pi, size=2))
        k.gaze_start = t_pre
        k.arm_start = t_pre + gaze_lead
        k.hold_start = k.arm_start + lag_elbow + lag_wrist + t_raise
        k.retract_start = k.hold_start + t_hold
        k.end = k.retract_start + lag_elbow + lag_wrist + t_retract
        k.num_frames = int(round((k.end + t_post) * c.fps)) + 1
        return k

    def _animate(self, pointing_qpos: np.ndarray, hand: str, k: SimpleNamespace) -> np.ndarray:
        """(frames, hinges) joint angles: rest → pointing pose → rest by minimum jerk per joint group
        (gaze leads, then trunk and shoulder, then elbow, then wrist), with hold drift and idle sway."""
        t = np.arange(k.num_frames) / self.config.fps
        n = self.names
        groups = {
            "gaze": ([n.index(f"neck_{a}") for a in "xyz"], k.gaze_start, 0.6 * k.t_raise,
                     k.retract_start + k.gaze_return_delay, 0.8 * k.t_retract),
            "trunk": ([n.index(f"abdomen_{a}") for a in "xyz"], k.arm_start, k.t_raise, k.retract_start, k.t_retract),
            "shoulder": ([n.index(f"{hand}_shoulder_{a}") for a in "xyz"], k.arm_start, k.t_raise,
                         k.retract_start, k.t_retract),
            "elbow": ([n.index(f"{hand}_elbow")], k.arm_start + k.lag_elbow, k.t_raise,
                      k.retract_start + k.lag_elbow, k.t_retract),
            "wrist": ([n.index(f"{hand}_wrist_{a}") for a in "xy"], k.arm_start + k.lag_elbow + k.lag_wrist,
                      k.t_raise, k.retract_start + k.lag_elbow + k.lag_wrist, k.t_retract),
        }
        q = np.tile(self.neutral, (k.num_frames, 1))
        delta = pointing_qpos - self.neutral
        for cols, raise_at, raise_T, retract_at, retract_T in groups.values():
            s = minimum_jerk((t - raise_at) / raise_T) - minimum_jerk((t - retract_at) / retract_T)
            q[:, cols] += s[:, None] * delta[cols]

        # Slow drift of the pointing arm, faded in and out with the hold.
        hold_window = minimum_jerk((t - k.hold_start) / 0.3) - minimum_jerk((t - k.retract_start) / 0.3)
        for i, axis in enumerate("yx"):
            col = n.index(f"{hand}_shoulder_{axis}")
            q[:, col] += hold_window * k.drift_amp[i] * np.sin(2 * math.pi * t / k.drift_period[i] + k.drift_phase[i])
        # Idle sway: trunk roll and pitch, and the resting arm's flexion, throughout.
        other = "left" if hand == "right" else "right"
        for i, name in enumerate(("abdomen_x", "abdomen_y", f"{other}_shoulder_y")):
            q[:, n.index(name)] += k.sway_amp[i] * np.sin(2 * math.pi * t / k.sway_period[i] + k.sway_phase[i])
        lo, hi = self.ik.model.jnt_range.T
        return np.clip(q, lo, hi)

    def _to_clip(self, q: np.ndarray, target: np.ndarray, hand: str, k: SimpleNamespace, drawn: dict) -> Clip:
        """The clip of joint angles ``q``: full-body qpos at the stored precision, keypoints by forward
        kinematics, phase bounds, and the parameters that made it (``drawn`` and the timing)."""
        c = self.config
        fps, num_frames = c.fps, k.num_frames
        qpos = np.tile(self._full_rest, (num_frames, 1))
        qpos[:, self._full_cols] = q
        qpos = qpos.astype(np.float32).astype(np.float64)  # the stored precision
        fk = full_body_kinematics()
        keypoints = fk.keypoints(qpos)

        frame = lambda seconds: int(min(round(seconds * fps), num_frames - 1))  # noqa: E731
        phase_bounds = np.array([frame(k.arm_start), frame(k.hold_start), frame(k.retract_start), frame(k.end)])
        names_kp = fk.keypoint_names
        elbow = keypoints[:, names_kp.index(f"{hand}_elbow")]
        wrist = keypoints[:, names_kp.index(f"{hand}_wrist")]
        tip = keypoints[:, names_kp.index(f"{hand}_index_tip")]
        eyes = keypoints[:, names_kp.index("eyes")]
        r_pt = pointing_reward(elbow, wrist, target)
        wrist_speed = point_speed(wrist, fps)
        mid_hold = (phase_bounds[1] + phase_bounds[2]) // 2
        params = {
            "generator": GENERATOR_VERSION,
            "config": jsonable(dataclasses.asdict(c)),
            "target_facts": drawn["target_facts"],
            "reach_m": drawn["reach_m"],
            "forearm_weight": drawn["forearm_weight"],
            "aim_point": drawn["aim_point"],
            "wrist_travel_m": drawn["wrist_travel_m"],
            "durations_s": {"neutral_pre": k.t_pre, "raise": k.t_raise, "hold": k.t_hold, "retract": k.t_retract,
                            "neutral_post": k.t_post},
            "lags_s": {"gaze_lead": k.gaze_lead, "elbow": k.lag_elbow, "wrist": k.lag_wrist},
            "ik": drawn["ik"],
            "alignment_angle_deg": float(np.degrees(angle_between(target - wrist[mid_hold],
                                                                  wrist[mid_hold] - elbow[mid_hold]))),
            "eye_line_angle_deg": float(np.degrees(angle_between(tip[mid_hold] - eyes[mid_hold],
                                                                 target - eyes[mid_hold]))),
            "peak_r_pt": float(r_pt.max()),
            "peak_wrist_speed_mps": float(wrist_speed.max()),
        }
        return Clip(
            fps=fps, qpos=qpos, qpos_names=full_body_qpos_names(), keypoints=keypoints,
            keypoint_names=names_kp, target=target, hand=hand, phase_bounds=phase_bounds,
            mirrored=False, source="synthetic", params=jsonable(params),
        )


def jsonable(x):
    """Plain JSON types (tuples → lists, numpy scalars → Python)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x
