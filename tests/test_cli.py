"""One tiny end-to-end run of the real ``pointing`` command line (subprocesses)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

FIXTURE = Path(__file__).parent / "fixtures" / "point_right_cmu.bvh"


def pointing(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "experiments.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_data_pipeline_end_to_end(tmp_path):
    out = tmp_path / "ds"
    r = pointing("data", "synth", "--seed", 3, "--out", out)
    assert r.returncode == 0, r.stderr
    assert "SYNTHETIC" in r.stdout and "Scott bandwidth" in r.stdout
    assert "generating clips: 62/62" in r.stderr  # progress is shown
    assert "target clusters" in r.stdout and (out / "clusters.json").is_file()
    r = pointing("data", "clusters", out)
    assert r.returncode == 0 and "natural:" in r.stdout
    r = pointing("tasks", "--dataset", out, "--json")
    assert r.returncode == 0
    tasks = {t["task"]: t for t in json.loads(r.stdout)}
    assert tasks["Pointing-All-v0"]["clips"] == 104
    r = pointing("data", "validate", out)
    assert r.returncode == 0 and json.loads(r.stdout)["clips"] == 124
    r = pointing("data", "figures", out, "--out", tmp_path / "fig.png")
    assert r.returncode == 0 and (tmp_path / "fig.png").stat().st_size > 10_000
    r = pointing("data", "import-bvh", FIXTURE, "--target", -18, 138, 200, "--out", tmp_path / "bvh.npz")
    assert r.returncode == 0 and "right hand" in r.stdout and (tmp_path / "bvh.npz").is_file()


def test_bad_input_gives_one_line_and_status_2(tmp_path):
    cases = [
        ("data", "figures", tmp_path, "--out", tmp_path / "f.pdf"),          # not a dataset
        ("data", "figures", tmp_path, "--out", tmp_path / "f.txt"),          # bad extension
        ("data", "import-bvh", tmp_path / "none.bvh", "--target", 0, 0, 0),  # missing file
        ("data", "synth", "--seed", -1, "--out", tmp_path / "x"),
        ("data", "synth", "--out", FIXTURE),                                 # --out is a file
        ("data", "clusters", tmp_path),                                      # not a dataset
    ]
    for args in cases:
        r = pointing(*args)
        assert r.returncode == 2, args
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("pointing: error: "), r.stderr
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "precious.txt").write_text("x")
    r = pointing("data", "synth", "--out", tmp_path / "keep")
    assert r.returncode == 2 and (tmp_path / "keep" / "precious.txt").read_text() == "x"
    assert not (tmp_path / "f.pdf").exists()


def test_every_command_prints_its_help(capsys):
    """`pointing <command> [<sub>] --help` works for every command (a positional with a tuple metavar
    crashed argparse's help on Python 3.11)."""
    import argparse

    from experiments.cli import build_parser

    def commands(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield prefix + [name]
                    yield from commands(sub, prefix + [name])

    found = list(commands(build_parser(), []))
    assert ["point"] in found and ["study", "serve"] in found
    for argv in found:
        with pytest.raises(SystemExit) as exit_:
            build_parser().parse_args(argv + ["--help"])
        assert exit_.value.code == 0, argv
        assert "usage: pointing " + " ".join(argv) in capsys.readouterr().out


def test_ctrl_c_prints_one_line_and_exits_130(tmp_path):
    import signal
    import time

    # SIG_DFL in the child: a suite started as a background job inherits SIGINT ignored, and Python
    # then installs no KeyboardInterrupt handler (the Ctrl-C would be lost, not the CLI at fault)
    proc = subprocess.Popen([sys.executable, "-m", "experiments.cli", "data", "synth", "--out", str(tmp_path / "ds")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(6)  # past the imports, inside the generator
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    lines = [line for line in err.strip().splitlines() if not line.startswith("generating clips")]
    assert lines == ["pointing: interrupted"]
    assert not (tmp_path / "ds").exists()  # nothing half-written under the name asked for


def test_report_on_invalid_metrics_and_point_into_a_folder_are_one_line(tmp_path):
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "metrics.json").write_text("{not json")
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "report", str(tmp_path / "eval"), "--out",
                        str(tmp_path / "r.pdf")], capture_output=True, text=True)
    assert r.returncode == 2 and "metrics.json: not valid JSON" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.pdf").exists()
    (tmp_path / "g.npz").mkdir()
    r = subprocess.run([sys.executable, "-m", "experiments.cli", "point", "2", "-0.5", "1.4", "--system", "ik", "--out",
                        str(tmp_path / "g.npz")], capture_output=True, text=True)
    assert r.returncode == 2 and "is a folder" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_an_out_under_a_file_is_refused_before_any_work(tmp_path):
    (tmp_path / "afile").write_text("x")
    for cmd in (["data", "synth", "--out", str(tmp_path / "afile" / "ds")],
                ["eval", "--systems", "gt_nn", "--out", str(tmp_path / "afile" / "eval")]):
        r = subprocess.run([sys.executable, "-m", "experiments.cli", *cmd], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and r.stderr.strip() == (f"pointing: error: cannot create {tmp_path / 'afile' / cmd[-1].split('/')[-1]}: "
                                                         f"{tmp_path / 'afile'} is a file, not a folder")
        assert "generating clips" not in r.stderr  # refused before the work


@pytest.mark.parametrize("damage", ["empty", "corrupt"])
def test_a_dataset_with_a_broken_clip_is_one_line_naming_the_file(tmp_path, damage):
    import shutil

    from motions.dataset import DEFAULT_DATASET

    ds = tmp_path / "ds"
    shutil.copytree(DEFAULT_DATASET, ds)
    clip = sorted(ds.glob("train_*.npz"))[3]
    data = bytearray(clip.read_bytes())
    if damage == "empty":
        data = bytearray()
    else:
        for i in range(len(data) // 2, len(data) // 2 + 200):
            data[i] ^= 0xFF
    clip.write_bytes(bytes(data))
    for args in (("data", "validate", ds), ("data", "figures", ds, "--out", tmp_path / "f.png")):
        r = pointing(*args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("pointing: error: "), r.stderr
        assert clip.name in lines[0], lines[0]
    assert not (tmp_path / "f.png").exists()


@pytest.mark.parametrize("text", ["algorithm:\n  learning_rate: fast\n", "runner: 5\n", "actor:\n  hidden_dims: 32\n",
                                  "seed: zero\n"])
def test_a_yaml_of_the_wrong_type_leaves_no_run_folder(tmp_path, text):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\n" + text)
    r = pointing("train", bad, "--out", tmp_path / "runs")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and str(bad) in lines[0], r.stderr
    assert not (tmp_path / "runs").exists()


def test_a_usage_error_is_one_line_and_the_parser_loads_nothing_heavy():
    r = pointing("point", "a", "b", "c")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("pointing: error: point: argument X"), r.stderr
    r = pointing("data", "synth")  # a missing required option: one line too, naming the subcommand
    assert r.returncode == 2 and r.stderr.strip().startswith("pointing: error: data synth: ") and r.stderr.count("\n") == 1
    # --help and usage errors import neither numpy, torch, mujoco nor matplotlib (benchmarks/cli_startup.py times it)
    probe = ("import sys; from experiments.cli import build_parser; build_parser(); "
             "print(sorted(m for m in ('numpy', 'torch', 'mujoco', 'matplotlib', 'scipy') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_data_compare_exits_0_for_the_same_dataset_and_1_naming_what_differs(tmp_path):
    shipped = Path(__file__).parent.parent / "motions" / "synthetic"
    r = pointing("data", "compare", str(shipped), str(shipped))
    assert r.returncode == 0 and "hold the same dataset" in r.stdout, r.stderr
    (tmp_path / "manifest.json").write_text("{}")
    r = pointing("data", "compare", str(tmp_path), str(shipped))
    n = len(list(shipped.iterdir()))  # every other file missing here, and the manifest different
    assert r.returncode == 1 and "test_000.npz: only in" in r.stderr and f"differ in {n} file(s)" in r.stderr
