"""Which hand points at a target: the dataset's own rule, fitted as a switch azimuth.

People point with the hand on the target's side; near the midline either hand occurs. The switch
azimuth is where a logistic regression of "right hand" on the target's azimuth (about the pelvis
axis, + to the character's left) crosses one half: targets at a smaller azimuth (further right) get
the right hand. On the shipped synthetic data (clips and mirrors) it is 0°, by symmetry.
"""

from __future__ import annotations

import numpy as np
from sklearn.linear_model import LogisticRegression

HANDS = ("left", "right")


def target_azimuth_deg(targets: np.ndarray) -> np.ndarray:
    """(N, 3) world targets → (N,) azimuth about the vertical pelvis axis, degrees, + to the left."""
    t = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    return np.degrees(np.arctan2(t[:, 1], t[:, 0]))


def fit_switch_azimuth(targets: np.ndarray, hands) -> float:
    """The azimuth (degrees) where the data's pointing hand changes from right to left.

    Args:
        targets: (N, 3) the clips' world targets.
        hands: (N,) their pointing hands, "left" or "right".

    Raises:
        ValueError: if a hand is unknown, or the data has only one hand (no switch to fit).
    """
    hands = np.asarray(hands)
    if not np.isin(hands, HANDS).all():
        raise ValueError(f"hands must be 'left' or 'right', got {sorted(set(hands.tolist()) - set(HANDS))}")
    right = hands == "right"
    if right.all() or not right.any():
        raise ValueError("a switch azimuth needs clips of both hands")
    az = target_azimuth_deg(targets)
    scale = max(float(np.std(az)), 1e-9)  # a standardised input keeps the regulariser scale-free
    model = LogisticRegression(C=100.0).fit((az / scale)[:, None], right)
    slope, intercept = float(model.coef_[0, 0]), float(model.intercept_[0])
    if slope >= 0:
        raise ValueError("in this data the right hand does not point further right than the left hand")
    return -intercept / slope * scale


def data_hand(targets: np.ndarray, switch_azimuth_deg: float) -> np.ndarray:
    """(N, 3) targets → (N,) "right" where the azimuth is below the switch, else "left"."""
    return np.where(target_azimuth_deg(targets) < switch_azimuth_deg, "right", "left")
