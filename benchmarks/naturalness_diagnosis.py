"""Where a system's distance to the clips comes from: the Fréchet distance split by feature, the raise's
onset, and what a later start would change.

For each system, its gestures at the held-out test clips' targets (as the evaluation makes them) are
compared with those clips:

* the Fréchet distance over all window features (the evaluation's number), its mean term, and the
  distance over one feature group alone: positions or velocities, window means or sds, and each
  keypoint's 12 columns;
* the raise's onset (median, s) and the speed-profile correlation with the clips';
* the same two numbers and the Fréchet distance with every gesture shifted later by ``--delays``
  seconds (its first frame held, its end cut): if the gap were the onset's, this would close it;
* per feature group, the trace of the system's window covariance beside the clips' (how much its
  windows vary: a trace below the clips' is motion that varies less from window to window);
* the Fréchet distance over the span GT-NN's gesture at the same target lasts (``same_span``): a
  policy is rolled out for its reference clip's duration plus the env's ``episode_margin_s``, and
  the margin's still frames weigh the rest windows more than the clips do;
* per stage of the gesture (``stages``): each window labelled by its centre frame, from the pointing
  wrist's distance to where it started (rest before the raise: under 5 cm; the raise; the hold:
  within ``HOLD_BAND_M`` of the farthest reach; the retraction; rest after it), the share of the
  windows in that stage and the Fréchet distance of the system's windows there to the clips' there;
* the way back (``way_back``): per gesture, the seconds from the last frame of the hold band to the
  first at which the pointing wrist is within ``WAY_BACK_M`` of where it started (medians), beside the
  clips': a gesture that sags out of its hold and then drops reads late at 50 cm and on time at 5 cm;
* the reach's overshoot (``overshoot``): per gesture, the pointing wrist's farthest distance from its
  start less the median distance over the frames it is beyond ``UP_SHARE`` of that farthest (the arm
  up), median and p90, beside the clips': a wrist that shoots past its hold and settles back leaves the
  5 cm hold band for the rest of its hold, and those windows read as the way back.

Systems are names (``gt_nn``, ``amp_pfnn_8``, ...) or ``LABEL=RUN`` for a run folder (a shipped seed
folder, a ``pointing train`` output).

    python benchmarks/naturalness_diagnosis.py [--systems gt_nn amp_pfnn_8 amp_base] [--delays 0.5 0.8]
        [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch


def feature_columns(kind: str, stat: str, keypoints: list[str], names: list[str]) -> list[int]:
    """Columns of :func:`naturalness.window_features` rows: [mean(frame), sd(frame)], a frame being
    [positions (K × 3), velocities (K × 3)] over ``names`` (K keypoints)."""
    k3 = 3 * len(names)
    base = (0 if stat == "mean" else 2 * k3) + (0 if kind == "pos" else k3)
    return [base + 3 * names.index(n) + a for n in keypoints for a in range(3)]


def delayed(motion, seconds: float):
    """The motion shifted later by ``seconds``: its first frame held, as many frames cut at the end."""
    from pointing_task.evaluation.motion import Motion

    k = min(int(round(seconds * motion.fps)), len(motion.keypoints) - 2)
    kp = motion.keypoints if k <= 0 else np.concatenate(
        [np.repeat(motion.keypoints[:1], k, axis=0), motion.keypoints[:len(motion.keypoints) - k]])
    return Motion(kp, motion.keypoint_names, motion.fps, motion.hand, None)


def cut(motion, frames: int):
    """The motion's first ``frames`` frames (all of them if it has fewer)."""
    from pointing_task.evaluation.motion import Motion

    return Motion(motion.keypoints[:frames], motion.keypoint_names, motion.fps, motion.hand, None)


STAGES = ("rest before", "raise", "hold", "retraction", "rest after")
WAY_BACK_M = (0.5, 0.3, 0.2, 0.1, 0.05)
"""Distances from the start (m) at which :func:`way_back` times the retraction."""


UP_SHARE = 0.6
"""The share of its farthest reach beyond which a gesture's arm counts as up (:func:`overshoot`)."""


def _from_start(motion) -> np.ndarray:
    """(T,) the pointing wrist's distance from where it is in the motion's first frame, m."""
    wrist = motion.keypoint(f"{motion.hand}_wrist")
    return np.linalg.norm(wrist - wrist[0], axis=1)


def overshoot(motions) -> dict:
    """Median and p90 over gestures of the reach's overshoot, m (module docstring)."""
    values = []
    for d in map(_from_start, motions):
        values.append(float(d.max() - np.median(d[d > UP_SHARE * d.max()])))
    return {"median_m": float(np.median(values)), "p90_m": float(np.percentile(values, 90))}


def way_back(motions) -> dict:
    """Median seconds from the hold band's last frame to the first frame within each of
    :data:`WAY_BACK_M` of the pointing wrist's start (NaN-free: gestures that never get there are left
    out of that median, and counted in ``never``)."""
    from pointing_task.evaluation import naturalness as nat

    rows = []
    for m, d in zip(motions, map(_from_start, motions)):
        last = np.flatnonzero(d >= d.max() - nat.HOLD_BAND_M)[-1]
        rows.append([(np.flatnonzero(d[last:] < r)[:1] / m.fps).tolist() for r in WAY_BACK_M])
    out = {}
    for k, r in enumerate(WAY_BACK_M):
        times = [row[k][0] for row in rows if row[k]]
        out[f"{r:g}"] = {"median_s": float(np.median(times)) if times else None, "never": len(rows) - len(times)}
    return out


def window_stages(motion) -> np.ndarray:
    """(num_windows,) the stage (index into :data:`STAGES`) of each :func:`naturalness.window_features`
    window of a motion, by its centre frame (module docstring)."""
    from pointing_task.evaluation import naturalness as nat

    wrist = nat._resample(motion.keypoint(f"{motion.hand}_wrist"), motion.fps)
    d = np.linalg.norm(wrist - wrist[0], axis=1)
    hold = np.flatnonzero(d >= d.max() - nat.HOLD_BAND_M)
    away = np.flatnonzero(d >= nat.ONSET_DISTANCE_M)
    first, last = (away[0], away[-1]) if len(away) else (len(d), len(d))
    stage = np.full(len(d), 4)
    stage[:first], stage[first:hold[0]], stage[hold[0]:hold[-1] + 1] = 0, 1, 2
    stage[hold[-1] + 1:last + 1] = 3
    w, s = int(round(nat.WINDOW_S * nat.FPS)), int(round(nat.STRIDE_S * nat.FPS))
    return np.array([stage[a + w // 2] for a in range(0, max(len(d) - w, 0) + 1, s)])


def stage_split(motions, gt_motions, feats=None, gt_feats=None) -> dict:
    """Per stage: the share of the system's windows and of the clips' in it, and the Fréchet distance
    between the two sets of windows there (None with fewer than 10 windows on either side).
    ``feats``/``gt_feats``: the motions' stacked :func:`naturalness.window_features`, if already made."""
    from pointing_task.evaluation import naturalness as nat

    def stack(ms):
        return np.concatenate([nat.window_features(m) for m in ms])

    f = stack(motions) if feats is None else feats
    g = stack(gt_motions) if gt_feats is None else gt_feats
    st, gst = (np.concatenate([window_stages(m) for m in ms]) for ms in (motions, gt_motions))
    out = {}
    for k, name in enumerate(STAGES):
        a, b = f[st == k], g[gst == k]
        out[name] = {"share": float(np.mean(st == k)), "clips_share": float(np.mean(gst == k)),
                     "frechet_distance": nat.frechet_distance(a, b) if min(len(a), len(b)) >= 10 else None}
    return out


def diagnose(motions, gt_motions, delays, spans_s=None) -> dict:
    """The split of one system's Fréchet distance (module docstring); ``spans_s``: per gesture, the
    seconds its same-span variant keeps (None: not computed)."""
    from pointing_task.evaluation import naturalness as nat

    names = [n for n in nat.FEATURE_KEYPOINTS if n != "pelvis"]
    gt = np.concatenate([nat.window_features(m) for m in gt_motions])
    feats = np.concatenate([nat.window_features(m) for m in motions])
    (mu1, _), (mu2, _) = nat._gaussian(feats), nat._gaussian(gt)
    groups, traces = {}, {}
    for kind in ("pos", "vel"):
        for stat in ("mean", "sd"):
            c = feature_columns(kind, stat, names, names)
            groups[f"{kind} {stat}"] = nat.frechet_distance(feats[:, c], gt[:, c])
            traces[f"{kind} {stat}"] = [float(np.trace(np.cov(f[:, c], rowvar=False))) for f in (feats, gt)]
    per_keypoint = {}
    for n in names:  # the keypoint's 12 columns: positions and velocities, window means and sds
        c = [col for k in ("pos", "vel") for s in ("mean", "sd") for col in feature_columns(k, s, [n], names)]
        per_keypoint[n] = nat.frechet_distance(feats[:, c], gt[:, c])

    def timing(ms) -> dict:
        f = np.concatenate([nat.window_features(m) for m in ms])
        return {"frechet_distance": nat.frechet_distance(f, gt),
                "raise_onset_median_s": float(np.median([nat.gesture_quality(m)["raise_onset_s"] for m in ms])),
                "speed_profile_r": nat.naturalness(ms, gt_motions)["speed_profile_r"]}

    same_span = None
    if spans_s is not None:
        kept = [cut(m, int(round(s * m.fps)) + 1) for m, s in zip(motions, spans_s)]
        same_span = nat.frechet_distance(np.concatenate([nat.window_features(m) for m in kept]), gt)
    return {"frechet_distance": nat.frechet_distance(feats, gt), "mean_term": float(np.sum((mu1 - mu2) ** 2)),
            "groups": groups, "traces_system_clips": traces, "same_span_frechet_distance": same_span,
            "duration_s": float(np.mean([(len(m.keypoints) - 1) / m.fps for m in motions])),
            "per_keypoint": per_keypoint, "stages": stage_split(motions, gt_motions, feats, gt),
            "way_back": way_back(motions), "clips_way_back": way_back(gt_motions),
            "overshoot": overshoot(motions), "clips_overshoot": overshoot(gt_motions),
            "delayed": {f"{d:g}": timing([delayed(m, d) for m in motions]) for d in [0.0, *delays]}}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--systems", nargs="+", default=["gt_nn", "amp_pfnn_8", "amp_base"])
    parser.add_argument("--delays", nargs="*", type=float, default=[0.5, 0.8])
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    from common import write_json

    from motions.dataset import load_dataset
    from pointing_task.evaluation.motion import Motion
    from pointing_task.evaluation.systems import load_system

    test = load_dataset().split("test")
    gt = [Motion.from_clip(c) for c in test]
    targets = np.array([c.target for c in test])
    doc = {"test_clips": len(test), "clips_duration_s": float(np.mean([(len(m.keypoints) - 1) / m.fps for m in gt])),
           "systems": {}}
    gt_nn = load_system("gt_nn").generate(targets)  # its spans cut every system's same-span variant
    spans = [(len(m.keypoints) - 1) / m.fps for m in gt_nn]
    for name in args.systems:
        label, _, run = name.partition("=")
        if name == "gt_nn":
            motions = gt_nn
        else:
            motions = (load_system(label, run=run) if run else load_system(name)).generate(targets)
        r = doc["systems"][label] = diagnose(motions, gt, args.delays, spans)
        top = sorted(r["per_keypoint"].items(), key=lambda kv: -kv[1])[:4]
        print(f"{label}: Fréchet {r['frechet_distance']:.3f} (mean term {r['mean_term']:.3f}; over GT-NN's span "
              f"{r['same_span_frechet_distance']:.3f}; {r['duration_s']:.2f} s a gesture); "
              + ", ".join(f"{k} {v:.3f} (trace {t[0]:.2f} / clips {t[1]:.2f})"
                          for (k, v), t in zip(r["groups"].items(), r["traces_system_clips"].values()))
              + "; largest: " + ", ".join(f"{k} {v:.3f}" for k, v in top))
        print("    stages (share / clips' share, Fréchet): " + ", ".join(
            f"{k} {v['share']:.2f} / {v['clips_share']:.2f}, "
            + ("–" if v["frechet_distance"] is None else f"{v['frechet_distance']:.3f}") for k, v in r["stages"].items()))
        print("    way back, s from the hold's end to within " + ", ".join(
            f"{k} m: {'–' if v['median_s'] is None else format(v['median_s'], '.2f')} (clips "
            f"{r['clips_way_back'][k]['median_s']:.2f})" for k, v in r["way_back"].items()))
        print(f"    reach overshoot median / p90: {r['overshoot']['median_m'] * 100:.1f} / {r['overshoot']['p90_m'] * 100:.1f} cm "
              f"(clips {r['clips_overshoot']['median_m'] * 100:.1f} / {r['clips_overshoot']['p90_m'] * 100:.1f})")
        for d, t in r["delayed"].items():
            print(f"    start {d} s later: Fréchet {t['frechet_distance']:.3f}, onset {t['raise_onset_median_s']:.2f} s, "
                  f"speed-profile r {t['speed_profile_r']:+.2f}")
    if args.out:
        write_json(args.out, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
