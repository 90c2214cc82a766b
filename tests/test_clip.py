import dataclasses
import re

import numpy as np
import pytest

from motions.clip import ClipFormatError, clip_to_arrays, default_mode, load_clip, save_clip, validate_arrays


@pytest.fixture()
def clip(shipped):
    return shipped.clips[0]


def test_round_trip_and_deterministic_bytes(clip, tmp_path):
    save_clip(clip, tmp_path / "a.npz")
    save_clip(clip, tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    back = load_clip(tmp_path / "a.npz")
    np.testing.assert_array_equal(back.qpos, clip.qpos)
    np.testing.assert_array_equal(back.keypoints, clip.keypoints)
    assert (back.hand, back.source, back.mirrored) == (clip.hand, clip.source, clip.mirrored)
    assert back.params == clip.params
    assert not list(tmp_path.glob(".*tmp"))  # no temp files left behind
    assert (tmp_path / "a.npz").stat().st_mode & 0o777 == default_mode()  # not the temp file's 0600


def _broken(clip, **changes):
    a = clip_to_arrays(clip)
    for k, v in changes.items():
        if v is None:
            del a[k]
        else:
            a[k] = v
    return a


@pytest.mark.parametrize("change,needle", [
    ({"qpos": None}, "missing field(s) ['qpos']"),
    ({"fps": np.array(-30.0)}, "fps"),
    ({"hand": np.array("both")}, "hand"),
    ({"source": np.array("mocap")}, "source"),
    ({"phase_bounds": np.array([10, 5, 20, 30])}, "phase_bounds"),
    ({"target": np.array([1.0, 2.0])}, "target"),
    ({"mirrored": np.array(1)}, "mirrored"),
    ({"params": np.array("{not json")}, "params"),
    ({"format_version": np.array(99)}, "format_version"),
])
def test_schema_errors_name_the_field(clip, change, needle):
    with pytest.raises(ClipFormatError, match=None) as e:
        validate_arrays(_broken(clip, **change), "x.npz")
    assert needle in str(e.value) and str(e.value).startswith("x.npz")


def test_keypoint_errors(clip):
    a = clip_to_arrays(clip)
    a["keypoints"] = a["keypoints"][:, :-1]
    with pytest.raises(ClipFormatError, match="keypoints must be"):
        validate_arrays(a)
    names = list(clip.keypoint_names)
    names[names.index("right_elbow")] = "r_elbow"
    with pytest.raises(ClipFormatError, match=r"lacks required keypoint\(s\) \['right_elbow'\]"):
        validate_arrays(_broken(clip, keypoint_names=np.array(names)))
    bad = clip.qpos.copy()
    bad[3, 4] = np.nan
    with pytest.raises(ClipFormatError, match="qpos contains NaN"):
        validate_arrays(_broken(clip, qpos=bad))


def test_save_refuses_invalid_and_writes_nothing(clip, tmp_path):
    bad = dataclasses.replace(clip, hand="middle")
    with pytest.raises(ClipFormatError):
        save_clip(bad, tmp_path / "bad.npz")
    assert list(tmp_path.iterdir()) == []


def test_load_errors(tmp_path):
    with pytest.raises(ClipFormatError, match="no such clip"):
        load_clip(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ClipFormatError, match="not an .npz clip"):
        load_clip(tmp_path / "junk.npz")


@pytest.mark.parametrize("content,message", [
    (b"", "empty file (0 bytes)"),
    (bytes(range(256)) * 8, "not an .npz clip (not a zip archive"),
    (b"text, not a clip\n" * 20, "not an .npz clip (not a zip archive"),
])
def test_a_file_that_is_not_a_clip_gets_one_clear_error(tmp_path, content, message):
    from motions.clip import ClipFormatError, load_clip

    bad = tmp_path / "bad.npz"
    bad.write_bytes(content)
    with pytest.raises(ClipFormatError, match=re.escape(message)):
        load_clip(bad)


def test_a_clip_with_corrupt_compressed_bytes_gets_one_clear_error(tmp_path):
    from motions.clip import ClipFormatError, load_clip
    from motions.dataset import DEFAULT_DATASET

    src = sorted(DEFAULT_DATASET.glob("*.npz"))[0]
    data = bytearray(src.read_bytes())
    for i in range(len(data) // 2, len(data) // 2 + 200):
        data[i] ^= 0xFF
    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(ClipFormatError, match="not a readable .npz clip"):
        load_clip(bad)


def test_staging_folders_of_dead_processes_are_removed(tmp_path):
    import os

    from motions.clip import staging_folder

    out = tmp_path / "ds"
    dead = tmp_path / ".ds.pid999999999.abc"  # no such process
    live = tmp_path / f".ds.pid{os.getpid()}.xyz"  # this one: still building
    other = tmp_path / ".dsx.pid999999999.abc"  # another output's
    for folder in (dead, live, other):
        folder.mkdir()
    new = staging_folder(out)
    assert new.is_dir() and new.name.startswith(f".ds.pid{os.getpid()}.")
    assert not dead.exists() and live.exists() and other.exists()


def test_trimming_the_lead_in_keeps_the_gesture_and_moves_the_bounds(clip):
    raise_start = int(clip.phase_bounds[0])
    keep = 6  # frames of lead-in kept
    trimmed = clip.trimmed(keep / clip.fps)
    drop = raise_start - keep
    assert drop > 0 and clip.lead_in_frames(keep / clip.fps) == drop
    assert trimmed.num_frames == clip.num_frames - drop
    np.testing.assert_array_equal(trimmed.phase_bounds, clip.phase_bounds - drop)
    assert trimmed.phase_bounds[0] == keep
    np.testing.assert_array_equal(trimmed.qpos, clip.qpos[drop:])
    np.testing.assert_array_equal(trimmed.keypoints[0], clip.keypoints[drop])
    assert trimmed.params["trimmed_lead_in_frames"] == drop and "trimmed_lead_in_frames" not in clip.params
    validate_arrays(clip_to_arrays(trimmed))  # still a valid clip
    # keeping more lead-in than the clip has drops nothing
    whole = clip.trimmed(10.0)
    assert whole.num_frames == clip.num_frames and whole.params["trimmed_lead_in_frames"] == 0
