"""Dataset figures (the paper's data figures): averaged normalised accuracy and hand-speed profiles,
dominant vs non-dominant hand, and a 3-D scatter of the targets."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from motions.clip import atomic_write_bytes
from motions.dataset import Dataset
from motions.kinematics import point_speed
from motions.reward import R_PT_MAX, pointing_reward

PROFILE_SAMPLES = 101


def gesture_profiles(clip) -> tuple[np.ndarray, np.ndarray]:
    """Normalised accuracy r_pt / max and wrist speed (m/s), resampled over the gesture
    [raise_start, end] to :data:`PROFILE_SAMPLES` points of normalised time."""
    elbow = clip.keypoint(f"{clip.hand}_elbow")
    wrist = clip.keypoint(f"{clip.hand}_wrist")
    accuracy = pointing_reward(elbow, wrist, clip.target) / R_PT_MAX
    speed = point_speed(wrist, clip.fps)
    start, end = int(clip.phase_bounds[0]), int(clip.phase_bounds[3])
    frames = np.arange(start, end + 1)
    u = np.linspace(start, end, PROFILE_SAMPLES)
    return np.interp(u, frames, accuracy[start:end + 1]), np.interp(u, frames, speed[start:end + 1])


def actor_hand(clip, dominant: str) -> str:
    """``"dominant"`` or ``"non-dominant"`` for the hand the actor used (a mirror swaps it back)."""
    hand = clip.hand
    if clip.mirrored:
        hand = "left" if hand == "right" else "right"
    return "dominant" if hand == dominant else "non-dominant"


def dataset_figures(dataset: Dataset, out: str | os.PathLike, include_mirrored: bool = False) -> dict:
    """Draw the figures to ``out`` (.pdf or .png, by extension); returns the plotted means."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    clips = [c for c in dataset.split("train") if include_mirrored or not c.mirrored]
    dominant = dataset.manifest.get("config", {}).get("dominant_hand", "right")
    groups: dict[str, list] = {"dominant": [], "non-dominant": []}
    for c in clips:
        groups[actor_hand(c, dominant)].append(gesture_profiles(c))
    synthetic = dataset.manifest.get("source") == "synthetic"
    label = "SYNTHETIC data (pointing-amp generator)" if synthetic else f"data: {dataset.root.name}"

    fig = plt.figure(figsize=(15, 4.6))
    u = np.linspace(0, 1, PROFILE_SAMPLES)
    summary = {}
    for panel, (index, ylabel) in enumerate(((0, "normalised pointing accuracy r_pt / max"),
                                             (1, "wrist speed (m/s)"))):
        ax = fig.add_subplot(1, 3, panel + 1)
        for name, color in (("dominant", "tab:blue"), ("non-dominant", "tab:orange")):
            if not groups[name]:
                continue
            curves = np.array([g[index] for g in groups[name]])
            mean, sd = curves.mean(0), curves.std(0)
            ax.plot(u, mean, color=color, label=f"{name} hand (n={len(curves)})")
            ax.fill_between(u, mean - sd, mean + sd, color=color, alpha=0.2)
            summary.setdefault(name, {})["accuracy" if index == 0 else "speed"] = mean.tolist()
        ax.set_xlabel("normalised time (raise start → back at rest)")
        ax.set_ylabel(ylabel)
        if index == 0:
            ax.set_ylim(0.0, 1.05)
            ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
        ax.legend(loc="lower center" if index == 0 else "upper right", fontsize=8)
        ax.set_title(("Averaged accuracy profile" if index == 0 else "Averaged hand-speed profile"), fontsize=10)
    ax = fig.add_subplot(1, 3, 3, projection="3d")
    for split, color in (("train", "tab:blue"), ("test", "tab:red")):
        targets = dataset.targets(split) if dataset.split(split) else np.zeros((0, 3))
        ax.scatter(targets[:, 0], targets[:, 1], targets[:, 2], color=color, s=12, label=f"{split} ({len(targets)})")
    ax.scatter([0], [0], [0], color="k", marker="^", s=40, label="character")
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y left (m)")
    ax.set_zlabel("z up (m)")
    ax.legend(fontsize=8)
    ax.set_title("Targets", fontsize=10)
    fig.suptitle(label, fontsize=11)
    fig.tight_layout()

    out = Path(out)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=out.suffix.lstrip(".").lower(), dpi=110)
    finally:
        plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
    return summary
