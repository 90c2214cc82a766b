"""Clips as BVH files: our humanoid in HumanIK joint names, y up, facing +z, centimetres.

For other tools (Blender, MotionBuilder, a BVH viewer) and for trying the BVH import path without
capture of one's own: ``pointing data export-bvh DATASET --out DIR`` writes each original clip as a
take plus the ``targets.csv`` that ``pointing data import-bvh DIR --targets`` reads back.

Every body of the model is a BVH joint at its origin, rotated by the product of its hinges (the root
by its free joint); the chest (``Spine1``), the head's centre (``Head``), the index fingertip and the
toe, which are sites on those bodies, are a fixed joint or an End Site. Channels are
``Zrotation Xrotation Yrotation`` (intrinsic, as BVH composes them) after the root's positions.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Callable

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from motions.clip import Clip, atomic_write_bytes
from motions.humanoid import build_model

TO_FILE = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""Our axes (x forward, y left, z up) → the file's (X left, Y up, Z forward): file = TO_FILE @ ours."""
UNITS_PER_METRE = 100.0
SIDE = {"right": "Right", "left": "Left"}


def _skeleton(model) -> list[tuple[str, str | None, str | None, np.ndarray, np.ndarray | None]]:
    """(BVH name, parent BVH name, model body or None for a fixed joint, offset in metres (our axes),
    End Site offset or None), parents first."""
    site = lambda n: model.site_pos[model.site(n).id].copy()  # noqa: E731
    body = lambda n: model.body_pos[model.body(n).id].copy()  # noqa: E731
    chest = site("chest")
    rows = [("Hips", None, "pelvis", np.zeros(3), None), ("Spine", "Hips", "torso", body("torso"), None),
            ("Spine1", "Spine", None, chest, None), ("Neck", "Spine1", "head", body("head") - chest, None),
            ("Head", "Neck", None, site("head"), np.array([0.0, 0.0, 0.1]))]
    for side, s in SIDE.items():
        rows += [(f"{s}Arm", "Spine1", f"{side}_upper_arm", body(f"{side}_upper_arm") - chest, None),
                 (f"{s}ForeArm", f"{s}Arm", f"{side}_lower_arm", body(f"{side}_lower_arm"), None),
                 (f"{s}Hand", f"{s}ForeArm", f"{side}_hand", body(f"{side}_hand"), site(f"{side}_index_tip"))]
    for side, s in SIDE.items():
        rows += [(f"{s}UpLeg", "Hips", f"{side}_thigh", body(f"{side}_thigh"), None),
                 (f"{s}Leg", f"{s}UpLeg", f"{side}_shin", body(f"{side}_shin"), None),
                 (f"{s}Foot", f"{s}Leg", f"{side}_foot", body(f"{side}_foot"), site(f"{side}_toe"))]
    return rows


def _local_rotations(model, qpos: np.ndarray, body: str) -> np.ndarray:
    """(T, 3, 3) rotation of a body relative to its parent: its hinges composed in order."""
    b = model.body(body).id
    out = np.tile(np.eye(3), (len(qpos), 1, 1))
    for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
        adr = model.jnt_qposadr[j]
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            quat = qpos[:, adr + 3:adr + 7]
            out = out @ Rotation.from_quat(quat[:, [1, 2, 3, 0]]).as_matrix()
        else:
            out = out @ Rotation.from_rotvec(qpos[:, adr, None] * model.jnt_axis[j]).as_matrix()
    return out


def clip_to_bvh(clip: Clip, qpos: np.ndarray | None = None, fps: float | None = None) -> str:
    """BVH text of a clip (or of ``qpos`` (T, 37) at ``fps``, e.g. a longer take built from clips)."""
    model = build_model("full_body")
    qpos = np.asarray(clip.qpos if qpos is None else qpos, dtype=np.float64)
    fps = clip.fps if fps is None else fps
    rows = _skeleton(model)
    children = {name: [r for r in rows if r[1] == name] for name, *_ in rows}
    lines = ["HIERARCHY"]

    def vec(v) -> str:
        f = TO_FILE @ np.asarray(v) * UNITS_PER_METRE
        return f"{f[0]:.4f} {f[1]:.4f} {f[2]:.4f}"

    def write(row, depth: int) -> None:
        name, parent, _, offset, end = row
        pad = "  " * depth
        lines.extend([f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}", f"{pad}{{", f"{pad}  OFFSET {vec(offset)}",
                      f"{pad}  CHANNELS " + ("6 Xposition Yposition Zposition " if parent is None else "3 ") +
                      "Zrotation Xrotation Yrotation"])
        for child in children[name]:
            write(child, depth + 1)
        if end is not None:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {vec(end)}", f"{pad}  }}"])
        lines.append(f"{pad}}}")

    write(rows[0], 0)
    columns = [(TO_FILE @ qpos[:, 0:3].T).T * UNITS_PER_METRE]
    for _, _, body, _, _ in rows:
        local = _local_rotations(model, qpos, body) if body else np.tile(np.eye(3), (len(qpos), 1, 1))
        columns.append(Rotation.from_matrix(TO_FILE @ local @ TO_FILE.T).as_euler("ZXY", degrees=True))
    motion = np.concatenate(columns, axis=1)
    text = io.StringIO()
    np.savetxt(text, motion, fmt="%.4f")
    lines += ["MOTION", f"Frames: {len(qpos)}", f"Frame Time: {1.0 / fps:.7f}"]
    return "\n".join(lines) + "\n" + text.getvalue()


def to_file_coordinates(point: np.ndarray) -> np.ndarray:
    """A world point (metres, our axes) in the exported file's coordinates (centimetres, y up)."""
    return TO_FILE @ np.asarray(point, dtype=np.float64) * UNITS_PER_METRE


def export_takes(clips: list[tuple[str, Clip]], out: str | os.PathLike,
                 progress: Callable[[int, int], None] | None = None) -> Path:
    """Write ``<name>.bvh`` per (name, clip) and ``targets.csv`` (file,x,y,z,hand in file coordinates)
    into the folder ``out``; each file is written to a temporary name and renamed."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")
    writer.writerow(["file", "x", "y", "z", "hand"])
    for i, (name, clip) in enumerate(clips):
        atomic_write_bytes(out / f"{name}.bvh", clip_to_bvh(clip).encode())
        writer.writerow([f"{name}.bvh", *(f"{v:.3f}" for v in to_file_coordinates(clip.target)), clip.hand])
        if progress:
            progress(i + 1, len(clips))
    atomic_write_bytes(out / "targets.csv", table.getvalue().encode())
    return out / "targets.csv"
