"""How fast a BVH take imports (issue 18: a 60 s take at 120 fps in under a minute on 2 cores).

The take is built from the shipped synthetic clips' own motion: their originals, one after another,
resampled to ``--fps`` until ``--seconds`` are filled, and written as a BVH file by
:mod:`motions.bvh_export` (HumanIK names, y up, centimetres), so the import goes through parsing,
joint and unit detection, the body IK and the closed-form arms. Reported: wall-clock and frames/s of
the whole import (``retarget_bvh``), and, on the first ``--compare-seconds`` of the take, the same
import with the body solved at every frame (``solve_fps`` = the file's rate) for the ratio and the
keypoint error that solving at 30 Hz and interpolating costs, against the clips the take was made of.

    OMP_NUM_THREADS=1 python benchmarks/bvh_import.py [--seconds 60] [--fps 120] [--out benchmarks/results/bvh_import.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from common import write_json


def build_take(seconds: float, fps: float):
    """(qpos (T, 37), keypoints (T, K, 3)) of the shipped originals, end to end, resampled to fps."""
    from motions.dataset import load_dataset
    from motions.kinematics import full_body_kinematics
    from motions.retarget import interpolate_qpos

    clips = [c for c in load_dataset().clips if not c.mirrored]
    parts, total, i = [], 0, 0
    while total < seconds * fps:
        c = clips[i % len(clips)]
        at = np.arange(0.0, c.num_frames - 1, c.fps / fps)
        parts.append(interpolate_qpos(np.arange(c.num_frames), c.qpos, at))
        total += len(at)
        i += 1
    qpos = np.concatenate(parts)[: int(round(seconds * fps))]
    return qpos, full_body_kinematics().keypoints(qpos), clips[0]


def timed_import(path: Path, solve_fps: float):
    from motions.bvh import retarget_bvh

    t0 = time.perf_counter()
    clip = retarget_bvh(path, target=[100.0, 150.0, 200.0], hand="right", solve_fps=solve_fps)
    return clip, time.perf_counter() - t0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--fps", type=float, default=120.0)
    parser.add_argument("--compare-seconds", type=float, default=5.0)
    parser.add_argument("--out")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from motions.bvh_export import clip_to_bvh

    qpos, truth, template = build_take(args.seconds, args.fps)
    with tempfile.TemporaryDirectory() as tmp:
        long_take, short_take = Path(tmp) / "take.bvh", Path(tmp) / "short.bvh"
        long_take.write_text(clip_to_bvh(template, qpos=qpos, fps=args.fps))
        n_short = int(args.compare_seconds * args.fps)
        short_take.write_text(clip_to_bvh(template, qpos=qpos[:n_short], fps=args.fps))
        clip, seconds = timed_import(long_take, 30.0)
        short_30, s30 = timed_import(short_take, 30.0)
        short_all, s_all = timed_import(short_take, args.fps)
    kept = [i for i, n in enumerate(clip.keypoint_names) if n != "eyes"]  # the head's twist is not in positions
    err = lambda c, n: float(np.linalg.norm(c.keypoints[:, kept] - truth[:n, kept], axis=-1).max())  # noqa: E731
    arms = [clip.keypoint_names.index(f"{s}_{k}") for s in ("right", "left") for k in ("elbow", "wrist", "index_tip")]
    result = {
        "take": {"seconds": args.seconds, "fps": args.fps, "frames": len(qpos)},
        "import_s": round(seconds, 2), "frames_per_s": round(len(qpos) / seconds, 1),
        "under_a_minute": seconds < 60.0,
        "max_keypoint_error_m": round(err(clip, len(qpos)), 4),
        "max_arm_keypoint_error_m": round(float(np.linalg.norm(clip.keypoints[:, arms] - truth[:, arms], axis=-1).max()), 4),
        "compare": {"seconds": args.compare_seconds, "body_at_30hz_s": round(s30, 2),
                    f"body_at_{args.fps:g}hz_s": round(s_all, 2), "speed_up": round(s_all / s30, 2),
                    "max_keypoint_error_30hz_m": round(err(short_30, n_short), 4),
                    f"max_keypoint_error_{args.fps:g}hz_m": round(err(short_all, n_short), 4)},
        "note": "errors against the clips the take was made of, every keypoint but the eyes (the head's twist "
                "about the neck is not in joint positions; docs/data.md)",
    }
    print(json.dumps(result, indent=1))
    if args.out:
        write_json(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
