"""``pointing render``: a gesture as a video (MuJoCo offscreen rendering, EGL, imageio-ffmpeg).

The motion's full-body qpos is played kinematically in the task model (humanoid, floor, red target
ball) and filmed by a camera that frames the character and the ball together (:func:`framing_camera`:
from the front-right of the line between them, far enough for both and the floor). Set ``MUJOCO_GL=egl`` on a headless machine (the
CLI does it). Output is written to a temporary file and renamed, so a failed render leaves nothing.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from motions.clip import default_mode


class RenderError(ValueError):
    """The motion cannot be rendered (no qpos) or the output is unusable."""


VERTICAL_FOV_DEG = 45.0
"""MuJoCo's default free-camera field of view."""


def framing_camera(target: np.ndarray, width: int, height: int):
    """An ``mjvCamera`` that sees the character (at the origin, 0–2 m tall) and the target at once: it
    looks at the middle of the two from the character's front-right, across the line between them,
    slightly from above, at the distance at which both extents fit the frame with a margin."""
    import mujoco

    target = np.asarray(target, dtype=np.float64)
    along = target[:2] / max(np.linalg.norm(target[:2]), 1e-6)  # character → target, on the floor
    side = np.array([-along[1], along[0]])  # the character's left of that line
    look = np.append(0.5 * target[:2], 0.5 * max(2.0, target[2] + 0.3))
    view = side - 0.6 * along  # looking left and back: from the front-right
    view /= np.linalg.norm(view)
    length = np.linalg.norm(target[:2]) + 0.8  # the character's width and the ball, with margins
    tall = max(2.1, target[2] + 0.4)
    vertical = np.radians(VERTICAL_FOV_DEG) / 2
    horizontal = np.arctan(np.tan(vertical) * width / height)
    across = abs(np.dot(along, [view[1], -view[0]]))  # how much of the line lies across the view
    distance = 1.15 * max(across * length / 2 / np.tan(horizontal), tall / 2 / np.tan(vertical)) + 0.5
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = look
    cam.distance = float(distance)
    cam.azimuth = float(np.degrees(np.arctan2(view[1], view[0])))
    cam.elevation = -12.0
    return cam


def render_motion(motion, target: np.ndarray, out: str | os.PathLike, fps: float = 30.0,
                  width: int = 640, height: int = 480) -> Path:
    """Write an MP4 (or GIF, by suffix) of the motion pointing at ``target``; return the path."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import imageio.v2 as imageio
    import mujoco

    from pointing_task.model import TARGET_BODY, build_model

    out = Path(out)
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise RenderError(f"--out must end in .mp4 or .gif, got {out}")
    if motion.qpos is None:
        raise RenderError("this system gives keypoints only; rendering needs the full-body qpos")
    model = build_model("full_body")
    model.vis.global_.offwidth, model.vis.global_.offheight = max(width, 640), max(height, 480)
    data = mujoco.MjData(model)
    data.mocap_pos[model.body_mocapid[model.body(TARGET_BODY).id]] = np.asarray(target, dtype=np.float64)
    frames = []
    times = np.arange(0.0, (len(motion.qpos) - 1) / motion.fps + 1e-9, 1.0 / fps)
    camera = framing_camera(target, width, height)
    with mujoco.Renderer(model, height, width) as renderer:
        for t in times:
            data.qpos[:] = motion.qpos[min(int(round(t * motion.fps)), len(motion.qpos) - 1)]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera)
            frames.append(renderer.render().copy())
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=out.suffix)
    os.close(fd)
    try:
        if out.suffix.lower() == ".mp4":
            imageio.mimwrite(tmp, frames, fps=fps, codec="libx264", macro_block_size=16)
        else:
            imageio.mimwrite(tmp, frames[::2], duration=2000.0 / fps, loop=0)
        os.chmod(tmp, default_mode())
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out

