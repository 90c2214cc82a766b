"""The clip format: one pointing gesture per ``.npz`` file (documented in ``docs/clip_format.md``).

Files are written byte-deterministically (fixed zip timestamps, fixed compression, no pickles), so the
same generator seed gives the same bytes, and read back with a schema check that names the field that
is wrong.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import re
import shutil
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1
REQUIRED_KEYPOINTS = (
    "pelvis", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_index_tip", "right_index_tip",
)
HANDS = ("left", "right")
SOURCE_PATTERN = re.compile(r"^(synthetic|bvh:.+)$")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class ClipFormatError(ValueError):
    """A clip file or dataset folder does not follow the documented format."""


@dataclasses.dataclass
class Clip:
    """One pointing gesture.

    Shapes: T frames, nq = 37 (the full-body model's qpos), K keypoints.
    """

    fps: float
    """Frame rate, frames per second."""
    qpos: np.ndarray
    """(T, nq) full-body joint configuration: root xyz, root quaternion (w, x, y, z), hinges (rad)."""
    qpos_names: tuple[str, ...]
    """(nq,) names of the qpos columns."""
    keypoints: np.ndarray
    """(T, K, 3) world positions of the keypoints, metres."""
    keypoint_names: tuple[str, ...]
    """(K,) keypoint names; at least :data:`REQUIRED_KEYPOINTS`."""
    target: np.ndarray
    """(3,) world position of the pointing target, metres."""
    hand: str
    """The pointing hand, ``"left"`` or ``"right"``."""
    phase_bounds: np.ndarray
    """(4,) frame indices [raise_start, hold_start, retract_start, end]; ``end`` is where the hand is
    back at rest (frames after it are idle)."""
    mirrored: bool
    """True when this clip is the left/right mirror of another."""
    source: str
    """``"synthetic"`` or ``"bvh:<file>"`` (the take as its folder import names it, else the file name)."""
    params: dict = dataclasses.field(default_factory=dict)
    """Generator or importer parameters and per-clip facts (JSON-serialisable)."""

    @property
    def num_frames(self) -> int:
        return int(self.qpos.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    def keypoint(self, name: str) -> np.ndarray:
        """(T, 3) trajectory of one keypoint."""
        try:
            return self.keypoints[:, self.keypoint_names.index(name)]
        except ValueError:
            raise KeyError(f"clip has no keypoint {name!r}; it has {list(self.keypoint_names)}") from None

    def lead_in_frames(self, keep_s: float) -> int:
        """Frames before the raise beyond its last ``keep_s`` seconds: what :meth:`trimmed` drops."""
        return max(0, int(self.phase_bounds[0]) - int(round(keep_s * self.fps)))

    def trimmed(self, keep_s: float) -> "Clip":
        """This clip without its lead-in but the last ``keep_s`` seconds before the raise starts:
        frames, phase bounds and clip time start there (``params["trimmed_lead_in_frames"]`` says
        how many frames went)."""
        drop = self.lead_in_frames(keep_s)
        return dataclasses.replace(
            self, qpos=self.qpos[drop:], keypoints=self.keypoints[drop:],
            phase_bounds=np.asarray(self.phase_bounds, dtype=np.int64) - drop,
            params={**self.params, "trimmed_lead_in_frames": drop})


def _array_bytes(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(arr), allow_pickle=False)
    return buf.getvalue()


def default_mode(directory: bool = False) -> int:
    """Permissions a plain ``open``/``mkdir`` would give under the current umask (temp files and
    folders are created private, 0600/0700; what we rename into place should not stay so)."""
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write to a temp file beside ``path`` and rename, so no reader sees a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, default_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def staging_folder(out: Path) -> Path:
    """A new hidden temp folder beside ``out`` to build it in (then :func:`replace_folder`), named
    ``.<out>.pid<PID>.<random>``; staging folders of ``out`` left by processes that no longer run (a
    ``kill -9``) are removed first."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    for old in out.parent.glob(f".{out.name}.pid*"):
        m = re.fullmatch(rf"\.{re.escape(out.name)}\.pid(\d+)\..+", old.name)
        if m and old.is_dir() and not _pid_alive(int(m.group(1))):
            shutil.rmtree(old, ignore_errors=True)
    return Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.pid{os.getpid()}."))


def replace_folder(tmp: Path, out: Path) -> None:
    """Move a completed temp folder to ``out`` (replacing an old ``out``), with umask permissions."""
    os.chmod(tmp, default_mode(directory=True))
    if out.exists():
        old = out.with_name(f".{out.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old)
    else:
        tmp.rename(out)


def clip_to_arrays(clip: Clip) -> dict[str, np.ndarray]:
    """The arrays stored in the file, in a fixed order."""
    return {
        "format_version": np.array(FORMAT_VERSION, dtype=np.int64),
        "fps": np.array(clip.fps, dtype=np.float64),
        "qpos": np.asarray(clip.qpos, dtype=np.float32),
        "qpos_names": np.array(clip.qpos_names, dtype=str),
        "keypoints": np.asarray(clip.keypoints, dtype=np.float32),
        "keypoint_names": np.array(clip.keypoint_names, dtype=str),
        "target": np.asarray(clip.target, dtype=np.float64),
        "hand": np.array(clip.hand, dtype=str),
        "phase_bounds": np.asarray(clip.phase_bounds, dtype=np.int64),
        "mirrored": np.array(bool(clip.mirrored)),
        "source": np.array(clip.source, dtype=str),
        "params": np.array(json.dumps(clip.params, sort_keys=True), dtype=str),
    }


def save_clip(clip: Clip, path: str | os.PathLike) -> None:
    """Validate and write a clip atomically; identical clips give identical bytes."""
    arrays = clip_to_arrays(clip)
    validate_arrays(arrays, str(path))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for key, arr in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, _array_bytes(arr), compresslevel=6)
    atomic_write_bytes(Path(path), buf.getvalue())


def _fail(where: str, msg: str):
    raise ClipFormatError(f"{where}: {msg}")


def validate_arrays(a: dict[str, np.ndarray], where: str = "clip") -> None:
    """Check the schema of a clip's arrays; raise :class:`ClipFormatError` naming the bad field."""
    required = ("fps", "qpos", "qpos_names", "keypoints", "keypoint_names", "target", "hand",
                "phase_bounds", "mirrored", "source", "params")
    missing = [k for k in required if k not in a]
    if missing:
        _fail(where, f"missing field(s) {missing}; a clip needs {list(required)}")
    version = int(a["format_version"]) if "format_version" in a else FORMAT_VERSION
    if version != FORMAT_VERSION:
        _fail(where, f"format_version {version} is not supported (this code reads {FORMAT_VERSION})")
    fps = np.asarray(a["fps"])
    if fps.shape != () or not np.issubdtype(fps.dtype, np.number) or not (float(fps) > 0):
        _fail(where, f"fps must be a positive scalar, got {fps!r}")
    qpos = np.asarray(a["qpos"])
    if qpos.ndim != 2 or qpos.shape[0] < 2 or not np.issubdtype(qpos.dtype, np.floating):
        _fail(where, f"qpos must be a float array of shape (T >= 2, nq), got {qpos.dtype} {qpos.shape}")
    T, nq = qpos.shape
    names = np.asarray(a["qpos_names"])
    if names.shape != (nq,) or names.dtype.kind != "U":
        _fail(where, f"qpos_names must be {nq} strings (one per qpos column), got {names.dtype} {names.shape}")
    kp = np.asarray(a["keypoints"])
    kp_names = np.asarray(a["keypoint_names"])
    if kp_names.ndim != 1 or kp_names.dtype.kind != "U":
        _fail(where, f"keypoint_names must be a 1-D string array, got {kp_names.dtype} {kp_names.shape}")
    if kp.shape != (T, kp_names.shape[0], 3) or not np.issubdtype(kp.dtype, np.floating):
        _fail(where, f"keypoints must be float (T={T}, K={kp_names.shape[0]}, 3), got {kp.dtype} {kp.shape}")
    absent = [k for k in REQUIRED_KEYPOINTS if k not in set(kp_names.tolist())]
    if absent:
        _fail(where, f"keypoint_names lacks required keypoint(s) {absent}")
    for key, arr in (("qpos", qpos), ("keypoints", kp)):
        if not np.isfinite(arr).all():
            _fail(where, f"{key} contains NaN or inf")
    target = np.asarray(a["target"])
    if target.shape != (3,) or not np.isfinite(target).all():
        _fail(where, f"target must be 3 finite numbers (world xyz, metres), got {target!r}")
    hand = str(np.asarray(a["hand"]))
    if hand not in HANDS:
        _fail(where, f"hand must be one of {HANDS}, got {hand!r}")
    pb = np.asarray(a["phase_bounds"])
    if pb.shape != (4,) or not np.issubdtype(pb.dtype, np.integer):
        _fail(where, f"phase_bounds must be 4 integer frame indices, got {pb.dtype} {pb.shape}")
    if not (0 <= pb[0] <= pb[1] <= pb[2] <= pb[3] <= T - 1):
        _fail(where, f"phase_bounds {pb.tolist()} must satisfy 0 <= raise_start <= hold_start <= "
                     f"retract_start <= end <= T-1 = {T - 1}")
    mirrored = np.asarray(a["mirrored"])
    if mirrored.shape != () or mirrored.dtype != np.bool_:
        _fail(where, f"mirrored must be a boolean scalar, got {mirrored!r}")
    source = str(np.asarray(a["source"]))
    if not SOURCE_PATTERN.match(source):
        _fail(where, f"source must be 'synthetic' or 'bvh:<name>', got {source!r}")
    try:
        params = json.loads(str(np.asarray(a["params"])))
    except json.JSONDecodeError as e:
        _fail(where, f"params is not valid JSON ({e})")
    if not isinstance(params, dict):
        _fail(where, "params must be a JSON object")


def load_clip(path: str | os.PathLike) -> Clip:
    """Read and validate one clip file."""
    path = Path(path)
    if not path.is_file():
        raise ClipFormatError(f"{path}: no such clip file")
    with open(path, "rb") as f:
        head = f.read(4)
    if not head:
        raise ClipFormatError(f"{path}: empty file (0 bytes), not a clip")
    if head != b"PK\x03\x04":
        raise ClipFormatError(f"{path}: not an .npz clip (not a zip archive of .npy arrays)")
    try:
        with np.load(path, allow_pickle=False) as f:
            a = {k: f[k] for k in f.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise ClipFormatError(f"{path}: not a readable .npz clip ({e})") from None
    validate_arrays(a, str(path))
    return Clip(
        fps=float(a["fps"]),
        qpos=np.asarray(a["qpos"], dtype=np.float64),
        qpos_names=tuple(a["qpos_names"].tolist()),
        keypoints=np.asarray(a["keypoints"], dtype=np.float64),
        keypoint_names=tuple(a["keypoint_names"].tolist()),
        target=np.asarray(a["target"], dtype=np.float64),
        hand=str(a["hand"]),
        phase_bounds=np.asarray(a["phase_bounds"], dtype=np.int64),
        mirrored=bool(a["mirrored"]),
        source=str(a["source"]),
        params=json.loads(str(a["params"])),
    )
