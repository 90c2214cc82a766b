"""Dataset folders: clips plus a ``manifest.json`` (clip list, split, seed, generator, calibration)."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

import numpy as np

from motions.paths import DEFAULT_DATASET  # noqa: F401  (re-exported: the shipped dataset)
from motions.clip import (Clip, ClipFormatError, atomic_write_bytes, load_clip, replace_folder, save_clip,
                          staging_folder)

MANIFEST = "manifest.json"
SPLITS = ("train", "test")


@dataclasses.dataclass
class Dataset:
    """A loaded dataset folder."""

    root: Path
    """The folder."""
    manifest: dict
    """The parsed manifest."""
    clips: list[Clip]
    """All clips, in manifest order."""
    splits: list[str]
    """The split of each clip (``"train"`` or ``"test"``)."""

    def split(self, name: str) -> list[Clip]:
        """Clips of one split."""
        if name not in SPLITS:
            raise ValueError(f"unknown split {name!r}; expected one of {SPLITS}")
        return [c for c, s in zip(self.clips, self.splits) if s == name]

    def targets(self, split: str = "train") -> np.ndarray:
        """(N, 3) world targets of a split."""
        return np.array([c.target for c in self.split(split)])


def write_manifest(root: Path, manifest: dict) -> None:
    """Write ``manifest.json`` deterministically (sorted keys) and atomically."""
    text = json.dumps(manifest, indent=1, sort_keys=True) + "\n"
    atomic_write_bytes(Path(root) / MANIFEST, text.encode())


def check_can_create(out: str | os.PathLike) -> None:
    """Refuse, naming the path given, an output whose nearest existing ancestor is a file or is not
    writable (checked before any work, so that minutes of it are not lost at the end)."""
    out = Path(out)
    ancestor = out.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise FileExistsError(f"cannot create {out}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise PermissionError(f"cannot create {out}: {ancestor} is not writable")


def check_output_folder(out: str | os.PathLike) -> None:
    """Refuse a destination that is a file or a non-empty folder that is not a dataset."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out} exists and is a file; --out must be a folder")
    check_can_create(out)
    if out.exists() and any(out.iterdir()) and not (out / MANIFEST).is_file():
        raise FileExistsError(f"{out} exists and is not a dataset folder (no {MANIFEST}); choose an empty --out")


def write_dataset(out: str | os.PathLike, entries: list[tuple[str, Clip, str, dict]], manifest: dict,
                  extra_files: dict[str, bytes] | None = None) -> Path:
    """Write a dataset folder as a whole: built in a temp folder, then renamed into place.

    Args:
        out: destination folder (replaced if it exists and holds a dataset, refused otherwise).
        entries: (file name, clip, split, extra manifest fields) per clip.
        manifest: top-level manifest fields (``clips`` is filled in here).
        extra_files: more files of the folder, name → bytes (e.g. the task layer's ``clusters.json``).
    """
    out = Path(out)
    check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(out)
    try:
        records = []
        for name, clip, split, extra in entries:
            if split not in SPLITS:
                raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
            save_clip(clip, tmp / name)
            records.append({"file": name, "split": split, "hand": clip.hand, "mirrored": clip.mirrored,
                            "target": [float(v) for v in clip.target], "num_frames": clip.num_frames, **extra})
        write_manifest(tmp, {**manifest, "clips": records})
        for name, data in (extra_files or {}).items():
            if name == MANIFEST or "/" in name or name.startswith("."):
                raise ValueError(f"extra dataset file name {name!r} is not allowed")
            atomic_write_bytes(tmp / name, data)
        replace_folder(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def load_manifest(root: str | os.PathLike) -> dict:
    """Read and check a dataset's manifest."""
    root = Path(root)
    path = root / MANIFEST
    if not path.is_file():
        raise ClipFormatError(f"{root}: not a dataset folder (no {MANIFEST})")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ClipFormatError(f"{path}: invalid JSON ({e})") from None
    clips = manifest.get("clips")
    if not isinstance(clips, list) or not clips:
        raise ClipFormatError(f"{path}: 'clips' must be a non-empty list")
    for i, rec in enumerate(clips):
        if not isinstance(rec, dict) or "file" not in rec or rec.get("split") not in SPLITS:
            raise ClipFormatError(f"{path}: clips[{i}] needs 'file' and a 'split' in {SPLITS}")
    return manifest


def load_dataset(root: str | os.PathLike = DEFAULT_DATASET) -> Dataset:
    """Load every clip of a dataset folder (validating each)."""
    root = Path(root)
    manifest = load_manifest(root)
    clips, splits = [], []
    for rec in manifest["clips"]:
        clip = load_clip(root / rec["file"])
        for key in ("hand", "mirrored"):
            if key in rec and rec[key] != getattr(clip, key):
                raise ClipFormatError(f"{root / rec['file']}: manifest says {key}={rec[key]!r}, "
                                      f"the clip says {getattr(clip, key)!r}")
        clips.append(clip)
        splits.append(rec["split"])
    return Dataset(root=root, manifest=manifest, clips=clips, splits=splits)
