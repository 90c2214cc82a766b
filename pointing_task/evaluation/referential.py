"""A simulated referential game (paper §VR perceptual test, stage 2), with a documented observer.

Trials: ``num_targets`` targets sampled uniformly on the training targets' half-cylinder (height, arc,
radius ranges); per target two distractors sampled the same way and kept only if 20–40 cm from the
target (rejection sampling). The system points at the target; the observer sees the pointing ray at
the gesture's pointing frame (the frame of :func:`pointing_accuracy`; a gesture that never holds
still is judged at its frame of smallest wrist speed) and picks the ball whose direction from the
ray origin is closest in angle to the *perceived* ray.

Rays: ``forearm`` (origin the wrist, direction elbow → wrist: what r_pt measures) and
``eye_finger`` (origin the eyes, direction eyes → index fingertip: how people often read pointing).

Perception noise: the true ray direction d is perturbed in the observer's view frame,
d' = normalise(d + σ_image·(n₁ e₁ + n₂ e₂) + σ_depth·n₃ v), n ~ N(0, 1), v the observer's line of
sight to the hand, e₁, e₂ ⊥ v. The image-plane components are seen (σ_image = tan 0.5°), the
component along the line of sight must be inferred (σ_depth = tan 1.5°). These are chosen so that an
exact pointer is read correctly in 96–98 % of trials (measured on 60 trials × 10 observers), as the
paper's best system was (96 %); with (1°, 3°) it would be ~90 %. Observer positions (the character at the
origin facing +x): ``across`` — eyes at (2.5, 0, 1.6), facing the character; ``side_by_side`` — eyes
at (0, ∓0.45, 1.6) beside the pointing shoulder, looking along +x. Each condition is played by
``num_observers`` observers (independent noise). Reported: the mean and sd over all 0/1 outcomes (the
paper's table: 0.84 ± 0.37 is √(p(1 − p)) of pooled trials) and the sd of the per-observer means.
"""

from __future__ import annotations

import numpy as np

from pointing_task.evaluation.accuracy import sample_cylinder, wrist_speed

CONDITIONS = ("across", "side_by_side")
RAYS = ("forearm", "eye_finger")
SIGMA_IMAGE = float(np.tan(np.radians(0.5)))
SIGMA_DEPTH = float(np.tan(np.radians(1.5)))
DISTRACTOR_RANGE_M = (0.20, 0.40)


def sample_trials(num_targets: int, ranges: dict, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Targets (n, 3) and distractors (n, 2, 3) 20–40 cm from their target (paper)."""
    targets = sample_cylinder(num_targets, ranges, rng)
    distractors = np.empty((num_targets, 2, 3))
    for i, t in enumerate(targets):  # rejection sampling; ~5 % of cylinder draws land in the shell
        found = 0
        while found < 2:
            cand = sample_cylinder(256, ranges, rng)
            d = np.linalg.norm(cand - t, axis=1)
            ok = cand[(d >= DISTRACTOR_RANGE_M[0]) & (d <= DISTRACTOR_RANGE_M[1])]
            take = ok[:2 - found]
            distractors[i, found:found + len(take)] = take
            found += len(take)
    return targets, distractors


def observer_eye(condition: str, hand: str) -> np.ndarray:
    """Observer eye position for a condition (the pointing hand's side for side-by-side)."""
    if condition == "across":
        return np.array([2.5, 0.0, 1.6])
    if condition == "side_by_side":
        return np.array([0.0, -0.45 if hand == "right" else 0.45, 1.6])
    raise ValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")


def pointing_ray(motion, target: np.ndarray, ray: str) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) of the ray at the gesture's pointing frame."""
    elbow, wrist = motion.pointing_arm()
    acc = motion.accuracy(target)
    frame = acc.frame if acc.held else int(np.argmin(wrist_speed(wrist, motion.fps)))
    if ray == "forearm":
        origin, tip = wrist[frame], wrist[frame] + (wrist[frame] - elbow[frame])
    elif ray == "eye_finger":
        origin, tip = motion.keypoint("eyes")[frame], motion.keypoint(f"{motion.hand}_index_tip")[frame]
    else:
        raise ValueError(f"unknown ray {ray!r}; expected one of {RAYS}")
    d = tip - origin
    return origin, d / np.linalg.norm(d)


def perceive(direction: np.ndarray, origin: np.ndarray, eye: np.ndarray, noise: np.ndarray,
             sigma_image: float = SIGMA_IMAGE, sigma_depth: float = SIGMA_DEPTH) -> np.ndarray:
    """The perceived direction for standard-normal ``noise`` (3,) (see the module docstring)."""
    v = origin - eye
    v /= np.linalg.norm(v)
    e1 = np.cross(v, [0.0, 0.0, 1.0])
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.cross(v, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(v, e1)
    d = direction + sigma_image * (noise[0] * e1 + noise[1] * e2) + sigma_depth * noise[2] * v
    return d / np.linalg.norm(d)


def choose(origin: np.ndarray, direction: np.ndarray, balls: np.ndarray) -> int:
    """Index of the ball closest in angle to the ray."""
    to_balls = balls - origin
    cos = to_balls @ direction / np.linalg.norm(to_balls, axis=1)
    return int(np.argmax(cos))


def play(motions, targets: np.ndarray, distractors: np.ndarray, rng: np.random.Generator,
         num_observers: int = 20, sigma_image: float = SIGMA_IMAGE, sigma_depth: float = SIGMA_DEPTH) -> dict:
    """Referential accuracy per condition and ray: {"across/forearm": {"mean", "sd", "per_trial"}, ...}.

    ``per_trial`` is the fraction of observers who picked the target, per trial (n,).
    """
    results = {}
    for condition in CONDITIONS:
        for ray in RAYS:
            correct = np.zeros((num_observers, len(targets)), dtype=bool)
            for i, (motion, target) in enumerate(zip(motions, targets)):
                origin, direction = pointing_ray(motion, target, ray)
                eye = observer_eye(condition, motion.hand)
                balls = np.vstack([target[None], distractors[i]])
                for k in range(num_observers):
                    d = perceive(direction, origin, eye, rng.standard_normal(3), sigma_image, sigma_depth)
                    correct[k, i] = choose(origin, d, balls) == 0
            per_observer = correct.mean(axis=1)
            results[f"{condition}/{ray}"] = {
                "mean": float(correct.mean()), "sd": float(correct.std()),  # over all 0/1 outcomes, as the paper
                "sd_over_observers": float(per_observer.std(ddof=1)) if num_observers > 1 else 0.0,
                "per_trial": correct.mean(axis=0).tolist()}
    return results
