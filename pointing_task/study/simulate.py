"""Scripted, **simulated** participants that take the study through its JSON API (for testing the
pipeline and the analysis; their answers are not human data and must never be reported as such).

Each simulated participant sees only what the page shows: the stimulus keypoints, the balls and
the view. Choice (stage 2): the ray from the pointing wrist along the forearm at the gesture's apex
(:func:`apex_frame`: the middle of the longest still stretch with the hand raised), perceived with the evaluation's observer noise from the trial's eye
position (:func:`pointing_task.evaluation.referential.perceive`), and the ball closest in angle.
Rating (stage 1): round(3 + bias + 0.8·[hand returns within 10 cm of its start] − 0.8·[peak wrist
speed > 2.5 m/s] + N(0, 0.6)), clipped to 1–5; bias ~ N(0, 0.4) per participant.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from pointing_task.evaluation.accuracy import retracted, still_frames, wrist_speed
from pointing_task.evaluation.referential import choose, perceive

FAST_MPS = 2.5


def apex_frame(wrist: np.ndarray, fps: float) -> int:
    """The middle of the longest still run among the frames where the wrist is more than half its
    largest excursion from its start (the hold, as a viewer reads it); the frame of largest
    excursion when none is still."""
    away = np.linalg.norm(wrist - wrist[0], axis=1)
    candidate = still_frames(wrist, fps) & (away > 0.5 * away.max())
    if not candidate.any():
        return int(np.argmax(away))
    edges = np.flatnonzero(np.diff(np.r_[0, candidate.astype(int), 0]))  # run starts and ends, alternating
    starts, ends = edges[::2], edges[1::2]
    k = int(np.argmax(ends - starts))
    return int((starts[k] + ends[k] - 1) // 2)


def apex_ray(keypoints: np.ndarray, names: list[str], hand: str, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) of the forearm ray at the gesture's apex, without knowing the target."""
    elbow, wrist = keypoints[:, names.index(f"{hand}_elbow")], keypoints[:, names.index(f"{hand}_wrist")]
    frame = apex_frame(wrist, fps)
    d = wrist[frame] - elbow[frame]
    return wrist[frame], d / np.linalg.norm(d)


def simulated_rating(keypoints: np.ndarray, names: list[str], hand: str, fps: float, bias: float,
                     rng: np.random.Generator) -> int:
    """The documented rating rule (module docstring)."""
    wrist = keypoints[:, names.index(f"{hand}_wrist")]
    back = retracted(wrist)
    fast = wrist_speed(wrist, fps).max() > FAST_MPS
    score = 3.0 + bias + 0.8 * back - 0.8 * fast + rng.normal(0.0, 0.6)
    return int(np.clip(np.rint(score), 1, 5))


def _check(res, expected: int) -> dict:
    if res.status_code != expected:
        raise RuntimeError(f"{res.request.method} {res.request.url} → {res.status_code}: {res.text[:200]}")
    return res.json()


def simulate_participants(client, num_participants: int, seed: int = 0,
                          progress: Callable[[int, int], None] | None = None) -> list[str]:
    """Run ``num_participants`` simulated participants through the API; return their ids.

    Args:
        client: an HTTP client with ``get``/``post`` (``httpx.Client(base_url=...)`` or FastAPI's TestClient).
    """
    rng = np.random.default_rng(seed)
    design = _check(client.get("/api/design"), 200)
    names = design["keypoint_names"]
    ids = []
    for p in range(num_participants):
        who = _check(client.post("/api/participants", json={"user_agent": "simulated participant"}), 201)
        pid, headers = who["participant_id"], {"Authorization": f"Bearer {who['token']}"}
        bias = rng.normal(0.0, 0.4)
        while True:
            nxt = _check(client.get(f"/api/participants/{pid}/next", headers=headers), 200)
            if nxt["done"]:
                break
            trial = nxt["trial"]
            motion = trial["motion"]
            kp = np.asarray(motion["keypoints_mm"], dtype=float) / 1000.0
            if trial["stage"] == 1:
                body = {"rating": simulated_rating(kp, names, motion["hand"], motion["fps"], bias, rng)}
            else:
                origin, direction = apex_ray(kp, names, motion["hand"], motion["fps"])
                seen = perceive(direction, origin, np.asarray(trial["view"]["eye"]), rng.standard_normal(3))
                body = {"choice": choose(origin, seen, np.asarray(trial["balls"]))}
            _check(client.post(f"/api/participants/{pid}/answers", headers=headers,
                               json={"trial_id": trial["id"], **body, "response_ms": float(rng.uniform(600, 3000))}),
                   201)
        ids.append(pid)
        if progress:
            progress(p + 1, num_participants)
    return ids
