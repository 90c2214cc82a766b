"""A folder of BVH takes and a targets CSV → a dataset folder (``pointing data import-bvh DIR``).

The CSV has a header and the columns ``file,x,y,z[,hand]``: the take's path relative to the folder,
its target in the file's own coordinates and units (as ``import-bvh FILE --target``), and optionally
the pointing hand (``right``/``left``; empty or absent: the wrist that travels farther). Each take is
retargeted (:func:`motions.bvh.retarget_bvh`), given phase bounds from its wrist displacement and a
mirror; takes are split into train and test by a seeded shuffle (a take and its mirror always share
a split), and ``clusters.json`` is computed as for the synthetic data (MeanShift, Scott bandwidth;
the cluster counts the training targets allow). A take that fails is reported with its reason and
the rest still import; the folder is written whole (temp folder, rename) or not at all.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import re
from pathlib import Path
from typing import Callable

import numpy as np

from motions.bvh import BVHError, retarget_bvh
from motions.clip import Clip
from motions.dataset import check_output_folder, write_dataset
from motions.mirror import mirror_clip

IMPORTER_VERSION = "bvh-folder-import-1"
MIN_WRIST_TRAVEL_M = 0.05
"""A take whose pointing wrist never gets this far from its first position holds no gesture."""
CSV_COLUMNS = ("file", "x", "y", "z")
MIN_TRAIN_TAKES = 2
"""Training takes a dataset needs: with their mirrors, the 4 targets a 3-D KDE (the clusters) needs."""


@dataclasses.dataclass
class TakeRow:
    file: str
    target: np.ndarray
    hand: str | None
    line: int


@dataclasses.dataclass
class FolderImport:
    """What a folder import did."""

    out: Path | None
    """The dataset written (None when no take imported)."""
    imported: list[str]
    """Takes imported, as the CSV names them."""
    failed: dict[str, str]
    """Take → why it failed."""
    splits: dict[str, str]
    """Imported take → ``"train"`` or ``"test"``."""
    error: str | None = None
    """Why nothing was written, when nothing was."""


def read_targets_csv(path: str | os.PathLike) -> list[TakeRow]:
    """The rows of a targets CSV; raises :class:`BVHError` naming the line that is wrong."""
    path = Path(path)
    if not path.is_file():
        raise BVHError(f"{path}: no such targets file")
    with path.open(newline="", errors="replace") as f:
        reader = csv.DictReader(f)
        header = [h.strip().lower() for h in (reader.fieldnames or [])]
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            raise BVHError(f"{path}: the header must name the columns file,x,y,z[,hand]; missing {missing}")
        reader.fieldnames = header
        rows, seen = [], set()
        for line, rec in enumerate(reader, start=2):
            name = (rec.get("file") or "").strip()
            try:
                target = np.array([float(rec[c]) for c in "xyz"])
            except (TypeError, ValueError):
                raise BVHError(f"{path}, line {line}: x, y, z must be numbers, got "
                               f"{[rec.get(c) for c in 'xyz']}") from None
            hand = (rec.get("hand") or "").strip().lower() or None
            if not name or not np.isfinite(target).all() or hand not in (None, "right", "left"):
                raise BVHError(f"{path}, line {line}: need a file name, finite x, y, z and a hand of right, "
                               f"left or empty")
            if name in seen:
                raise BVHError(f"{path}, line {line}: {name} is listed twice")
            seen.add(name)
            rows.append(TakeRow(name, target, hand, line))
    if not rows:
        raise BVHError(f"{path}: no takes listed")
    return rows


def _clip_name(take: str) -> str:
    """A dataset file stem for a take path: its path without the suffix, odd characters as '_'."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", str(Path(take).with_suffix("")).replace(os.sep, "__")).strip("._") or "take"


def _import_take(folder: Path, row: TakeRow, **retarget) -> Clip:
    path = folder / row.file
    if not path.is_file():
        raise BVHError("listed in the targets file but not found")
    clip = retarget_bvh(path, target=row.target, hand=row.hand, **retarget)
    wrist = clip.keypoint(f"{clip.hand}_wrist")
    travel = float(np.linalg.norm(wrist - wrist[0], axis=1).max())
    if travel < MIN_WRIST_TRAVEL_M:
        raise BVHError(f"the {clip.hand} wrist travels only {100 * travel:.1f} cm: no pointing gesture")
    return dataclasses.replace(clip, source=f"bvh:{row.file}", params={**clip.params, "take": row.file})


def split_takes(takes: list[str], test_fraction: float, seed: int) -> dict[str, str]:
    """Seeded train/test split of takes: round(fraction × n) test takes, at least one of each split
    when there are two or more takes and the fraction is above 0."""
    order = np.random.default_rng(seed).permutation(len(takes))
    n_test = int(round(test_fraction * len(takes)))
    if test_fraction > 0 and len(takes) >= 2:
        n_test = min(max(n_test, 1), len(takes) - 1)
    test = {takes[i] for i in order[:n_test]}
    return {t: ("test" if t in test else "train") for t in takes}


def import_bvh_folder(folder: str | os.PathLike, targets_csv: str | os.PathLike, out: str | os.PathLike,
                      test_fraction: float = 0.2, seed: int = 0, map_path: str | os.PathLike | None = None,
                      up: str = "auto", scale: float | None = None,
                      progress: Callable[[int, int], None] | None = None,
                      extra_files: Callable[[list], dict[str, bytes]] | None = None,
                      rows: list[TakeRow] | None = None) -> FolderImport:
    """Import every take of ``folder`` listed in ``targets_csv`` into the dataset folder ``out``.

    Args:
        folder: the folder of takes (``*.bvh``, searched recursively).
        targets_csv: ``file,x,y,z[,hand]`` per take (see the module docstring).
        out: the dataset folder to write (refused if it is a file or a non-dataset folder).
        test_fraction: the share of takes held out as the test split, in [0, 1).
        seed: the split's seed.
        map_path, up, scale: as :func:`motions.bvh.retarget_bvh`, for every take.
        progress: called with (takes done, total).
        extra_files: more dataset files from the entries (the CLI adds ``clusters.json``).
        rows: ``targets_csv`` already read (:func:`read_targets_csv`), else it is read here.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise BVHError(f"{folder}: not a folder of BVH takes")
    if not (math.isfinite(test_fraction) and 0.0 <= test_fraction < 1.0):
        raise BVHError(f"--test must be a fraction in [0, 1), got {test_fraction!r}")
    rows = rows if rows is not None else read_targets_csv(targets_csv)
    check_output_folder(out)  # before minutes of work
    listed = {r.file for r in rows}
    failed: dict[str, str] = {}
    for path in sorted(folder.rglob("*")):
        name = path.relative_to(folder).as_posix()
        if path.suffix.lower() == ".bvh" and path.is_file() and name not in listed:
            failed[name] = f"no row in {Path(targets_csv).name}"
    clips: dict[str, Clip] = {}
    for i, row in enumerate(rows):
        try:
            clips[row.file] = _import_take(folder, row, map_path=map_path, up=up, scale=scale)
        except (BVHError, ValueError, OSError) as e:
            failed[row.file] = str(e).removeprefix(f"{folder / row.file}: ")
        if progress:
            progress(i + 1, len(rows))
    if not clips:
        return FolderImport(None, [], failed, {}, f"none of the {len(failed)} takes imported; nothing written")
    splits = split_takes(sorted(clips), test_fraction, seed)
    num_train = list(splits.values()).count("train")
    if num_train < MIN_TRAIN_TAKES:
        return FolderImport(None, sorted(clips), failed, splits,
                            f"{num_train} training take(s) of {len(clips)} imported; a dataset needs at least "
                            f"{MIN_TRAIN_TAKES} (with mirrors, the 4 targets of the 3-D KDE and clusters); "
                            f"nothing written")
    entries, used = [], set()
    for take, clip in clips.items():
        name = _clip_name(take)
        name = next(f"{name}_{k}" if k else name for k in range(len(clips) + 1)
                    if (f"{name}_{k}" if k else name) not in used)
        used.add(name)
        entries.append((f"{name}.npz", clip, splits[take], {"mirror_of": None, "take": take}))
        entries.append((f"{name}_mirror.npz", mirror_clip(clip), splits[take],
                        {"mirror_of": f"{name}.npz", "take": take}))
    manifest = {
        "format": "pointing-amp-dataset", "format_version": 1, "source": "bvh",
        "note": f"imported from the BVH takes in {folder.name}/ with {Path(targets_csv).name} "
                f"by pointing-amp's importer ({IMPORTER_VERSION})",
        "importer": IMPORTER_VERSION, "seed": seed, "test_fraction": test_fraction,
        "failed_takes": dict(sorted(failed.items())),
    }
    written = write_dataset(Path(out), entries, manifest, extra_files(entries) if extra_files else None)
    return FolderImport(written, sorted(clips), dict(sorted(failed.items())), splits)
