"""The paper's pointing accuracy of a motion, and the test-target sets (grid, half-cylinder).

**Accuracy** (paper §Objective evaluation): the maximum of r_pt over the frames at which the wrist
speed stays below 0.5 m/s throughout a 0.15 s window centred on the frame. Wrist speed is the forward
difference of the wrist position at the motion's own frame rate (:func:`wrist_speed`: a central
difference would read a frame-to-frame zig-zag as still). A motion with no qualifying frame
(it never holds still, e.g. it sweeps through the target) is a **failure**: r_pt = 0 (the value of
pointing straight away), angle 180°, frame −1, ``held=False``; it stays in every mean.

**Grid** (paper: "the x, y, z limits of the training set targets ... a spherical grid of 1000 test
points"): 10 azimuths × 10 elevations × 10 radii in spherical coordinates about the *grid centre*
(the pelvis axis at shoulder height, 1.40 m). Azimuth and elevation are evenly spaced over the
training targets' range about the centre; along each of the 100 directions, 10 radii are evenly
spaced over the part of the training radius range whose points lie inside the x, y, z bounding box
of the training targets. So every point is inside the box (no targets under the floor or beyond the
training extent) and the grid is spherical about the character.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from motions.reward import pointing_reward, reward_to_angle_deg

SPEED_LIMIT_MPS = 0.5
WINDOW_S = 0.15
RETRACTED_M = 0.10
"""A gesture is retracted when the pointing wrist ends within this distance of where it started (every clip is)."""
GRID_CENTRE = np.array([0.0, 0.0, 1.40])
"""Centre of the spherical grid: on the pelvis axis at shoulder height, metres."""


class Accuracy(NamedTuple):
    r_pt: float
    """Max r_pt over the still frames (paper scale, max (e − 1)/e ≈ 0.632); 0 when none is still."""
    angle_deg: float
    """The pointing angle at that frame, degrees (180 on failure)."""
    frame: int
    """The frame, or −1 when no frame qualifies."""
    held: bool
    """Whether any frame qualified."""


def wrist_speed(wrist: np.ndarray, fps: float) -> np.ndarray:
    """(T, 3) positions → (T,) speed, m/s: the one-sided (forward) difference |x_t+1 − x_t| · fps at the
    motion's own rate, the last frame repeating the one before.

    Not the central difference: (x_t+1 − x_t−1) / 2 cancels a period-2 zig-zag (chatter at the
    control rate), which would then read as still.
    """
    w = np.asarray(wrist, dtype=np.float64)
    if len(w) < 2:
        return np.zeros(len(w))
    step = np.linalg.norm(np.diff(w, axis=0), axis=-1) * fps
    return np.r_[step, step[-1]]


def still_frames(wrist: np.ndarray, fps: float, speed_limit: float = SPEED_LIMIT_MPS,
                 window_s: float = WINDOW_S) -> np.ndarray:
    """(T,) bool: the wrist speed stays below the limit over the window centred on each frame."""
    slow = wrist_speed(wrist, fps) < speed_limit
    half = int(round(window_s * fps / 2))
    if half == 0:
        return slow
    # a frame qualifies if no fast frame lies within ±half (a running minimum via a cumulative sum)
    fast = np.r_[0, np.cumsum(~slow)]
    t = np.arange(len(slow))
    lo, hi = np.clip(t - half, 0, len(slow)), np.clip(t + half + 1, 0, len(slow))
    return (fast[hi] - fast[lo]) == 0


def pointing_accuracy(elbow: np.ndarray, wrist: np.ndarray, target: np.ndarray, fps: float) -> Accuracy:
    """The paper's accuracy of one gesture.

    Args:
        elbow, wrist: (T, 3) trajectories of the pointing arm, world metres.
        target: (3,) world target.
        fps: frame rate.
    """
    reward = pointing_reward(elbow, wrist, np.asarray(target, dtype=np.float64)[None])
    still = still_frames(wrist, fps)
    if not still.any():
        return Accuracy(0.0, 180.0, -1, False)
    frame = int(np.flatnonzero(still)[np.argmax(reward[still])])
    r = float(reward[frame])
    return Accuracy(r, float(reward_to_angle_deg(r)), frame, True)


def rest_gap(wrist: np.ndarray) -> float:
    """(T, 3) pointing-wrist trajectory → how far from its start it ends, metres."""
    return float(np.linalg.norm(wrist[-1] - wrist[0]))


def retracted(wrist: np.ndarray) -> bool:
    """(T, 3) pointing-wrist trajectory → whether it ends within RETRACTED_M of its start."""
    return rest_gap(wrist) < RETRACTED_M


def polar(points: np.ndarray, centre: np.ndarray = GRID_CENTRE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, 3) → radius (m), azimuth (rad, + left of +x), elevation (rad) about ``centre``."""
    d = np.asarray(points, dtype=np.float64) - centre
    radius = np.linalg.norm(d, axis=1)
    return radius, np.arctan2(d[:, 1], d[:, 0]), np.arcsin(np.clip(d[:, 2] / radius, -1.0, 1.0))


def spherical_grid(train_targets: np.ndarray, per_axis: int = 10, centre: np.ndarray = GRID_CENTRE) -> np.ndarray:
    """(per_axis³, 3) grid points within the training targets' x, y, z limits (module docstring)."""
    t = np.asarray(train_targets, dtype=np.float64)
    lo_box, hi_box = t.min(axis=0), t.max(axis=0)
    r, az, el = polar(t, centre)
    A, E = np.meshgrid(np.linspace(az.min(), az.max(), per_axis), np.linspace(el.min(), el.max(), per_axis),
                       indexing="ij")
    d = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=-1).reshape(-1, 3)
    # where each direction's ray from the centre is inside the box (slab method), within the radii
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo_box - centre) / d, (hi_box - centre) / d
    enter = np.nanmax(np.where(d != 0, np.minimum(t1, t2), -np.inf), axis=1)
    leave = np.nanmin(np.where(d != 0, np.maximum(t1, t2), np.inf), axis=1)
    near, far = np.maximum(r.min(), enter), np.minimum(r.max(), leave)
    empty = near > far  # a corner direction that misses the box within the radii: one clamped point
    near[empty] = far[empty] = np.clip(0.5 * (r.min() + r.max()), enter[empty], leave[empty])
    radii = near[:, None] + (far - near)[:, None] * np.linspace(0.0, 1.0, per_axis)[None]
    points = centre + d[:, None, :] * radii[..., None]
    return np.clip(points.reshape(-1, 3), lo_box, hi_box)


def cylinder_ranges(train_targets: np.ndarray) -> dict:
    """Height, arc (azimuth about the pelvis axis) and radius ranges of the training targets."""
    t = np.asarray(train_targets, dtype=np.float64)
    return {"height_m": (float(t[:, 2].min()), float(t[:, 2].max())),
            "azimuth_deg": (float(np.degrees(np.arctan2(t[:, 1], t[:, 0])).min()),
                            float(np.degrees(np.arctan2(t[:, 1], t[:, 0])).max())),
            "radius_m": (float(np.hypot(t[:, 0], t[:, 1]).min()), float(np.hypot(t[:, 0], t[:, 1]).max()))}


def sample_cylinder(n: int, ranges: dict, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) targets uniform in height, arc and radius of the half-cylinder (paper's test sampler)."""
    az = np.radians(rng.uniform(*ranges["azimuth_deg"], size=n))
    radius = rng.uniform(*ranges["radius_m"], size=n)
    return np.stack([radius * np.cos(az), radius * np.sin(az), rng.uniform(*ranges["height_m"], size=n)], axis=1)
