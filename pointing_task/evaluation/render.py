"""``pointing render``: a gesture as a video (MuJoCo offscreen rendering, EGL, imageio-ffmpeg).

The motion's full-body qpos is played kinematically in the task model (humanoid, floor, red target
ball) and filmed by the model's ``front`` camera. Set ``MUJOCO_GL=egl`` on a headless machine (the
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
    with mujoco.Renderer(model, height, width) as renderer:
        for t in times:
            data.qpos[:] = motion.qpos[min(int(round(t * motion.fps)), len(motion.qpos) - 1)]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="front")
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

