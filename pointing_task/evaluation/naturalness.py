"""Objective naturalness (the paper had only human ratings): distances to held-out ground truth.

* **Fréchet kinematic distance** (FID-style, on motion statistics): every motion is resampled to
  30 fps and cut into 0.5 s windows (stride 0.1 s). A window's feature vector is the mean and the sd,
  over the window, of the per-frame features: the upper-body keypoints relative to the pelvis (head,
  eyes, neck, chest, spine, shoulders, elbows, wrists, index tips; 13 × 3) and their world velocities
  (13 × 3).
  The distance between a system's windows and the GT clips' windows is
  ‖μ₁ − μ₂‖² + Tr(Σ₁ + Σ₂ − 2 (Σ₁Σ₂)^½) (scipy ``sqrtm``; units m² and m²/s² mixed, as FID mixes
  its features); 1e-8·I is added to both covariances so that a feature constant in one set does not
  make the matrix square root singular. Left/right are not mirrored (both hands occur in both sets).
* **Hand-speed profile**: the pointing wrist's speed over the gesture, time-normalised (start → end
  of the motion, 100 samples); the mean profile of a system against the GT's mean profile: Pearson r
  and RMSE (m/s), plus the mean peak speed.
* **Motion quality** (:func:`motion_quality`, per gesture, every motion resampled to 30 fps so that
  systems at 30 fps and clips at 60 fps are measured alike): the pointing wrist's acceleration RMS
  (second differences, m/s²), its peak speed (forward differences, m/s), the free (non-pointing)
  wrist's largest distance from where it started (m), and the share of the pointing wrist's velocity
  power above 5 Hz (Hann-windowed periodogram), and the raise's onset: the time until the pointing
  wrist is first :data:`ONSET_DISTANCE_M` from where it started (s; the motion's duration if it never
  gets there). Chatter at the 30 Hz control rate is a 15 Hz zig-zag: it inflates the acceleration and
  the high-frequency share; a jerky start, the peak speed; a waving free arm, the excursion; an arm
  that sets off at once instead of waiting through the lead-in as every clip does, the onset (the
  clips wait 0.6–1.2 s). Last, the rest gap: how far from where it started the pointing wrist ends (m).
  Every clip ends within 6 mm of its start; a gesture counts as retracted under 10 cm
  (``accuracy.RETRACTED_M``), and an arm that stops 8 cm short passes that test while it visibly
  does not come back: the gap shows it. And the peak acceleration: the pointing wrist's largest
  second difference (m/s²). A wrist that sets off from rest at 1.2 m/s within one control step (a
  kick: 36 m/s² in that step, where the clips' largest is ~12 at 30 fps) spreads into the median
  acceleration RMS as a few per cent, and its peak speed is below the stroke's: this measure shows
  it (ours, session 23: every shipped AMP policy does it at its first step). And the hold speed: the
  pointing wrist's median speed (forward differences) over the frames within :data:`HOLD_BAND_M` of
  its farthest reach from where it started, i.e. through the hold (m/s). The clips hold at ~0.02 m/s;
  an arm that drifts back through the hold with the forearm still on the target keeps its accuracy,
  its acceleration and its peak speed, and shows here (ours, session 24: the shipped AMP policies
  hold at 0.11–0.16 m/s, seed means).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, signal

from pointing_task.evaluation.accuracy import rest_gap, wrist_speed

FEATURE_KEYPOINTS = ("head", "eyes", "neck", "chest", "right_shoulder", "left_shoulder", "right_elbow",
                     "left_elbow", "right_wrist", "left_wrist", "right_index_tip", "left_index_tip",
                     "spine", "pelvis")
FPS = 30.0
WINDOW_S, STRIDE_S = 0.5, 0.1
PROFILE_SAMPLES = 100
HIGH_FREQUENCY_HZ = 5.0
"""Velocity power above this counts as high-frequency (a pointing stroke lasts ≥ 0.3 s: its power is
below ~3 Hz)."""
ONSET_DISTANCE_M = 0.05
"""m: the pointing wrist this far from where it started marks the raise's onset (the clips' idle sway
is under 1 cm)."""
HOLD_BAND_M = 0.05
"""m: the frames whose pointing wrist is within this of its farthest reach from where it started are
the hold (:func:`hold_speed`)."""
QUALITY_MEASURES = ("wrist_accel_rms_mps2", "peak_wrist_speed_mps", "free_arm_excursion_m", "high_frequency_power",
                    "raise_onset_s", "rest_gap_m", "peak_wrist_accel_mps2", "hold_speed_mps")
"""The per-gesture columns of :func:`motion_quality`."""


def _resample(x: np.ndarray, fps: float, new_fps: float = FPS) -> np.ndarray:
    t = np.arange(len(x)) / fps
    t_new = np.arange(0.0, t[-1] + 1e-9, 1.0 / new_fps)
    flat = x.reshape(len(x), -1)
    return np.stack([np.interp(t_new, t, flat[:, j]) for j in range(flat.shape[1])], axis=1).reshape(
        (len(t_new),) + x.shape[1:])


def window_features(motion) -> np.ndarray:
    """(num_windows, 2 · 2 · 3K) window statistics of one motion (see the module docstring)."""
    idx = [motion.keypoint_names.index(n) for n in FEATURE_KEYPOINTS]
    kp = _resample(motion.keypoints[:, idx], motion.fps)
    pelvis = FEATURE_KEYPOINTS.index("pelvis")
    rel = np.delete(kp - kp[:, pelvis][:, None], pelvis, axis=1)  # the pelvis itself would be a constant 0
    vel = np.delete(np.gradient(kp, 1.0 / FPS, axis=0), pelvis, axis=1)
    frame = np.concatenate([rel.reshape(len(kp), -1), vel.reshape(len(kp), -1)], axis=1)
    w, s = int(round(WINDOW_S * FPS)), int(round(STRIDE_S * FPS))
    starts = range(0, max(len(frame) - w, 0) + 1, s)
    return np.array([np.concatenate([frame[a:a + w].mean(0), frame[a:a + w].std(0)]) for a in starts])


def _gaussian(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean, covariance + 1e-8·I) of feature rows: a feature constant in one set (a welded root)
    would make Σ singular."""
    return rows.mean(0), np.cov(rows, rowvar=False) + 1e-8 * np.eye(rows.shape[1])


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between Gaussians fitted to two sets of feature rows."""
    (mu1, s1), (mu2, s2) = _gaussian(a), _gaussian(b)
    covmean = linalg.sqrtm(s1 @ s2)
    covmean = covmean.real
    return float(np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * covmean))


def frechet_ci95(motions, gt_motions) -> list[float]:
    """95 % interval of :func:`frechet_distance` over the system's gestures (the GT windows fixed): the
    jackknife (leave one gesture out; :func:`pointing_task.evaluation.statistics.jackknife_interval`),
    centred on the distance, the low end at 0 at least.

    Not the bootstrap: a resample of n gestures with replacement holds ~0.63·n distinct ones, and a
    Fréchet distance from fewer gestures is larger (the covariance term grows as the sample shrinks).
    Ours, session 32, GT-NN on the 20 test targets: distance 0.030, its 200-resample percentile
    bootstrap's median 0.087 and interval [0.040, 0.286], which did not hold the distance itself
    (IK: 0.017 and [0.025, 0.260]). Leave-one-out estimates differ from the full one by one gesture
    in n, and give [0, 0.069] for GT-NN.
    """
    from pointing_task.evaluation.statistics import jackknife_interval

    feats = [window_features(m) for m in motions]
    gt = np.concatenate([window_features(m) for m in gt_motions])
    estimate = frechet_distance(np.concatenate(feats), gt)
    if len(feats) < 3:
        return [estimate, estimate]
    leave_one_out = [frechet_distance(np.concatenate(feats[:i] + feats[i + 1:]), gt) for i in range(len(feats))]
    return jackknife_interval(estimate, leave_one_out, low=0.0)


def speed_profile(motion) -> np.ndarray:
    """(PROFILE_SAMPLES,) pointing-wrist speed over the time-normalised motion, m/s."""
    speed = wrist_speed(motion.keypoint(f"{motion.hand}_wrist"), motion.fps)
    return np.interp(np.linspace(0, 1, PROFILE_SAMPLES), np.linspace(0, 1, len(speed)), speed)


def naturalness(motions, gt_motions) -> dict:
    """Fréchet distance and speed-profile similarity of ``motions`` to ``gt_motions``."""
    fd = frechet_distance(np.concatenate([window_features(m) for m in motions]),
                          np.concatenate([window_features(m) for m in gt_motions]))
    prof = np.mean([speed_profile(m) for m in motions], axis=0)
    gt = np.mean([speed_profile(m) for m in gt_motions], axis=0)
    return {"frechet_distance": fd, "speed_profile_r": float(np.corrcoef(prof, gt)[0, 1]),
            "speed_profile_rmse_mps": float(np.sqrt(np.mean((prof - gt) ** 2))),
            "peak_wrist_speed_mps": float(np.mean([speed_profile(m).max() for m in motions])),
            "gt_peak_wrist_speed_mps": float(np.mean([speed_profile(m).max() for m in gt_motions])),
            "mean_profile": prof.tolist(), "gt_mean_profile": gt.tolist()}


def gesture_quality(motion) -> dict:
    """The eight motion-quality measures of one gesture (module docstring), at 30 fps.

    Returns:
        {measure: float} with the keys of :data:`QUALITY_MEASURES`.
    """
    free = "left" if motion.hand == "right" else "right"
    wrists = _resample(np.stack([motion.keypoint(f"{motion.hand}_wrist"), motion.keypoint(f"{free}_wrist")], 1),
                       motion.fps)
    wrist, free_wrist = wrists[:, 0], wrists[:, 1]
    velocity = np.diff(wrist, axis=0) * FPS  # (T − 1, 3) forward differences
    accel = np.diff(velocity, axis=0) * FPS
    accel_rms = float(np.sqrt(np.mean(np.sum(accel ** 2, axis=1)))) if len(accel) else 0.0
    peak = float(np.linalg.norm(velocity, axis=1).max()) if len(velocity) else 0.0
    kick = float(np.linalg.norm(accel, axis=1).max()) if len(accel) else 0.0
    excursion = float(np.linalg.norm(free_wrist - free_wrist[0], axis=1).max())
    high = 0.0
    if len(velocity) >= 8:
        freq, power = signal.periodogram(velocity, fs=FPS, window="hann", detrend="constant", axis=0)
        power = power.sum(axis=1)
        total = power.sum()
        # a velocity constant to rounding error has no spectrum to share out (1e-10 (m/s)²/Hz)
        high = float(power[freq > HIGH_FREQUENCY_HZ].sum() / total) if total > 1e-10 else 0.0
    return dict(zip(QUALITY_MEASURES, (accel_rms, peak, excursion, high, raise_onset(wrist), rest_gap(wrist), kick,
                                       hold_speed(wrist))))


def hold_speed(wrist: np.ndarray, fps: float = FPS) -> float:
    """The median forward-difference speed (m/s) of a (T, 3) wrist trajectory over the frames (with a
    next frame) within :data:`HOLD_BAND_M` of its farthest distance from its first frame."""
    if len(wrist) < 2:
        return 0.0
    d = np.linalg.norm(wrist - wrist[0], axis=1)[:-1]
    speed = wrist_speed(wrist, fps)[:-1]
    return float(np.median(speed[d >= d.max() - HOLD_BAND_M]))


def raise_onset(wrist: np.ndarray, fps: float = FPS) -> float:
    """Seconds until a (T, 3) wrist trajectory is first :data:`ONSET_DISTANCE_M` from its first frame
    (linearly interpolated between frames); its duration if it never is."""
    d = np.linalg.norm(wrist - wrist[0], axis=1)
    beyond = np.flatnonzero(d >= ONSET_DISTANCE_M)
    if len(beyond) == 0:
        return float((len(wrist) - 1) / fps)
    k = int(beyond[0])  # k ≥ 1: d[0] = 0
    frac = (ONSET_DISTANCE_M - d[k - 1]) / (d[k] - d[k - 1])
    return float((k - 1 + frac) / fps)


def motion_quality(rows) -> dict:
    """Summaries of per-gesture measures (a list of :func:`gesture_quality` dicts): for each measure its
    mean, median, 95th percentile and maximum over the gestures."""
    out = {}
    for key in QUALITY_MEASURES:
        v = np.array([r[key] for r in rows], dtype=np.float64)
        out[key] = {"mean": float(v.mean()), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                    "max": float(v.max())}
    return out
