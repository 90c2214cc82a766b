"""The perceptual study without a browser: plans, storage rules, the JSON API, concurrency, analysis, CLI."""

from __future__ import annotations

import csv
import io
import json
import sqlite3
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from experiments.cli import main
from pointing_task.study.analysis import analyze, holm, participant_means, signed_rank
from pointing_task.study.server import create_app
from pointing_task.study.simulate import apex_ray
from pointing_task.study.stimuli import load_manifest, load_record, record_motion, resample
from pointing_task.study.store import StudyStore, participant_plan
from study_support import ADMIN, SYSTEMS, export_small_stimuli, live_server


@pytest.fixture(scope="module")
def stimuli(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study") / "stimuli"
    export_small_stimuli(folder)
    return folder


def make_client(stimuli, db, **kw):
    return TestClient(create_app(stimuli, db, ADMIN, naturalness_samples=kw.pop("nat", 2),
                                 referential_samples=kw.pop("ref", 4), seed=kw.pop("seed", 0), **kw))


def new_participant(client):
    who = client.post("/api/participants", json={}).json()
    return who["participant_id"], {"Authorization": f"Bearer {who['token']}"}


def test_resample_keeps_duration_and_interpolates():
    # 3 frames at 10 fps (0.2 s) of x = 0, 1, 2 → 5 frames at 20 fps: 0, 0.5, 1, 1.5, 2
    kp = np.array([0.0, 1.0, 2.0])[:, None, None] * np.ones((1, 1, 3))
    out = resample(kp, 10.0, 20.0)
    assert out.shape == (5, 1, 3)
    np.testing.assert_allclose(out[:, 0, 0], [0, 0.5, 1, 1.5, 2])


def test_motion_records_share_one_keypoint_order():
    from motions.humanoid import keypoint_names
    from pointing_task.evaluation.systems import Motion
    from pointing_task.study.stimuli import motion_record

    names = keypoint_names("full_body")
    kp = np.random.default_rng(0).normal(size=(3, len(names), 3))
    shuffled = np.random.default_rng(1).permutation(len(names))
    m = Motion(kp[:, shuffled], tuple(names[i] for i in shuffled), 30.0, "right")
    rec = motion_record(m, names)  # back in the canonical order
    np.testing.assert_allclose(np.asarray(rec["keypoints_mm"]) / 1000, kp, atol=5e-4)
    with pytest.raises(ValueError, match="no keypoints"):
        motion_record(Motion(kp[:, :5], tuple(names[:5]), 30.0, "right"), names)
    # an upper-body motion (no legs) with a full-body qpos: the legs come from forward kinematics
    from motions.dataset import load_dataset

    clip = load_dataset().split("train")[0]
    full = Motion.from_clip(clip)
    upper = [i for i, n in enumerate(full.keypoint_names) if not n.endswith(("hip", "knee", "ankle", "toe"))]
    part = Motion(full.keypoints[:, upper], tuple(full.keypoint_names[i] for i in upper), full.fps, full.hand, full.qpos)
    a, b = motion_record(part, names, fps=full.fps), motion_record(full, names, fps=full.fps)
    assert np.abs(np.asarray(a["keypoints_mm"]) - np.asarray(b["keypoints_mm"])).max() <= 2  # mm


def test_stimuli_folder_round_trips(stimuli):
    manifest = load_manifest(stimuli, ["gt_nn"])
    assert manifest["systems"] == list(SYSTEMS) and manifest["num_targets"] == 16
    targets, distractors = np.array(manifest["targets"]), np.array(manifest["distractors"])
    d = np.linalg.norm(distractors - targets[:, None], axis=2)
    assert np.all((d >= 0.20 - 1e-3) & (d <= 0.40 + 1e-3))  # paper: distractors 20–40 cm away
    rec = load_record(stimuli, "ik", 0)
    motion = record_motion(rec, manifest["keypoint_names"])
    assert rec["fps"] == 30.0 and motion.keypoints.shape == (rec["frames"], len(manifest["keypoint_names"]), 3)
    # millimetre keypoints keep the paper's accuracy to well under a degree (IK points exactly)
    assert motion.accuracy(targets[0]).r_pt == pytest.approx(manifest["r_pt"]["ik"][0], abs=2e-3)
    with pytest.raises(ValueError, match="no stimuli for"):
        load_manifest(stimuli, ["moglow"])


def test_participant_plan_follows_the_paper_design():
    rng = np.random.default_rng(0)
    targets, distractors = rng.uniform(size=(30, 3)), rng.uniform(size=(30, 2, 3))
    plan = participant_plan(["a", "b", "c"], targets, distractors, 5, 10, rng)
    stage = [t["stage"] for t in plan]
    assert stage == [1] * 15 + [2] * 30  # stage 1 finished before stage 2
    for s in (1, 2):  # every system sees the same targets (and, in stage 2, each target in the same view)
        per = {sys: sorted((t["target_index"], t["view"]) for t in plan if t["stage"] == s and t["system"] == sys)
               for sys in "abc"}
        assert per["a"] == per["b"] == per["c"]
    first = {t["target_index"] for t in plan if t["stage"] == 1}
    second = {t["target_index"] for t in plan if t["stage"] == 2}
    assert len(first) == 5 and len(second) == 10 and not first & second
    views = [t["view"] for t in plan if t["stage"] == 2 and t["system"] == "a"]
    assert views.count("across") == 5 and views.count("side_by_side") == 5
    for t in plan[15:]:  # the correct ball is the target
        np.testing.assert_allclose(t["balls"][t["correct_ball"]], targets[t["target_index"]].round(4))
    assert [t["system"] for t in plan[:15]] != sorted(t["system"] for t in plan[:15])  # shuffled


def test_api_refuses_what_it_must(stimuli, tmp_path):
    client = make_client(stimuli, tmp_path / "s.sqlite")
    pid, headers = new_participant(client)
    other, other_headers = new_participant(client)
    trial = client.get(f"/api/participants/{pid}/next", headers=headers).json()["trial"]
    assert trial["stage"] == 1 and trial["balls"] is None and "system" not in trial
    url = f"/api/participants/{pid}/answers"

    def post(body, h=headers, u=url):
        r = client.post(u, headers=h, json=body) if not isinstance(body, str) else client.post(u, headers=h, content=body)
        return r.status_code, r.json().get("error", "")

    assert post({"trial_id": trial["id"], "rating": 0})[0] == 422
    code, msg = post({"trial_id": trial["id"], "rating": 9})
    assert code == 422 and "rating" in msg and "less than or equal to 5" in msg
    assert post({"trial_id": trial["id"], "choice": 1}) == (422, f"trial {trial['id']} is a naturalness trial: "
                                                             "send 'rating' (1–5) only")
    assert post("{not json")[0] == 422
    assert post({"trial_id": "seven", "rating": 3})[0] == 422
    assert post({"trial_id": trial["id"], "rating": 3, "admin": True})[0] == 422  # unknown keys refused
    assert post({"trial_id": 10**6, "rating": 3})[0] == 404
    # another participant's token, and another participant's trial
    assert post({"trial_id": trial["id"], "rating": 3}, h=other_headers)[0] == 403
    assert post({"trial_id": trial["id"], "rating": 3}, h=other_headers,
                u=f"/api/participants/{other}/answers") == (403, f"trial {trial['id']} does not belong to "
                                                                 f"participant {other}")
    assert client.get(f"/api/participants/{pid}/next").status_code == 401
    assert client.get(f"/api/participants/{pid}/next", headers={"Authorization": "Bearer nope"}).status_code == 401
    assert post({"trial_id": trial["id"], "rating": 3}) == (201, "")
    assert post({"trial_id": trial["id"], "rating": 4}) == (409, f"trial {trial['id']} is already answered")
    # the admin export
    assert client.get("/api/admin/export.csv").status_code == 401
    assert client.get("/api/admin/export.csv", headers=headers).status_code == 403
    res = client.get("/api/admin/export.csv", headers={"Authorization": f"Bearer {ADMIN}"})
    assert res.status_code == 200 and res.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(res.text)))
    assert len(rows) == 2 * 12 and [r["rating"] for r in rows if r["rating"]] == ["3"]


def test_a_database_keeps_its_design(stimuli, tmp_path):
    make_client(stimuli, tmp_path / "s.sqlite")
    with pytest.raises(ValueError, match="another design"):
        make_client(stimuli, tmp_path / "s.sqlite", nat=3)


def test_storage_is_wal_and_tokens_are_hashed(stimuli, tmp_path):
    client = make_client(stimuli, tmp_path / "s.sqlite")
    who = client.post("/api/participants").json()
    con = sqlite3.connect(tmp_path / "s.sqlite")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    stored = con.execute("SELECT token_sha256 FROM participants").fetchone()[0]
    assert who["token"] not in stored and len(stored) == 64


def test_200_concurrent_answer_posts_lose_nothing(stimuli, tmp_path):
    db = tmp_path / "s.sqlite"
    app = create_app(stimuli, db, ADMIN, naturalness_samples=2, referential_samples=3, seed=0)
    with live_server(app) as url, httpx.Client(base_url=url, timeout=30) as client:
        jobs = []
        for _ in range(20):  # 20 participants × 10 trials = 200 answers, all posted at once
            pid, headers = new_participant(client)
            store = StudyStore(db)
            trials = store._query("SELECT id, stage FROM trials WHERE participant_id = ?", (pid,))
            store.close()
            jobs += [(pid, headers, t["id"], {"rating": 3} if t["stage"] == 1 else {"choice": 0}) for t in trials]
        assert len(jobs) == 200

        def post(job):
            pid, headers, tid, body = job
            return client.post(f"/api/participants/{pid}/answers", headers=headers,
                               json={"trial_id": tid, **body}).status_code

        with ThreadPoolExecutor(max_workers=32) as pool:
            codes = list(pool.map(post, jobs))
            dup = list(pool.map(post, jobs[:20]))  # the same answers again, concurrently: all refused
    assert codes == [201] * 200 and dup == [409] * 20
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM answers").fetchone()[0] == 200


def test_holm_and_signed_rank_by_hand():
    # p = [0.01, 0.04, 0.03], m = 3: sorted 0.01·3 = 0.03, 0.03·2 = 0.06, max(0.06, 0.04·1) = 0.06
    np.testing.assert_allclose(holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    np.testing.assert_allclose(holm([0.5, 0.6]), [1.0, 1.0])  # capped at 1, monotone
    # differences 1..8 all positive: W = 0 (the sum of negative ranks); exact two-sided p = 2 / 2^8
    stat, p, n = signed_rank(np.arange(1, 9) + 10.0, np.full(8, 10.0))
    assert (stat, n) == (0.0, 8) and p == pytest.approx(2 / 256)
    assert signed_rank(np.ones(5), np.ones(5))[1] == 1.0


def test_participant_means_by_hand():
    import pandas as pd

    rows = [("p", 1, "a", "across", 4, None), ("p", 1, "a", "across", 2, None),
            ("p", 2, "a", "across", None, 1), ("p", 2, "a", "side_by_side", None, 0),
            ("p", 2, "a", "side_by_side", None, 1)]
    df = pd.DataFrame(rows, columns=["participant_id", "stage", "system", "view", "rating", "correct"])
    m = participant_means(df).iloc[0]
    assert (m.naturalness, m.accuracy, m.accuracy_across, m.accuracy_side_by_side) == (3.0, pytest.approx(2 / 3),
                                                                                      1.0, 0.5)


def test_simulated_study_analyze_and_report(stimuli, tmp_path, capsys):
    db = tmp_path / "sim.sqlite"
    code = main(["study", "simulate", "--db", str(db), "--stimuli", str(stimuli), "--participants", "8",
                 "--naturalness-samples", "2", "--referential-samples", "4"])
    assert code == 0
    client = make_client(stimuli, db, nat=2, ref=4)  # a participant who stops half-way is left out
    pid, headers = new_participant(client)
    assert main(["study", "analyze", str(db), "--out", str(tmp_path / "an")]) == 0
    summary = json.loads((tmp_path / "an" / "summary.json").read_text())
    assert summary["participants"] == 8 and summary["incomplete_participants_left_out"] == 1
    assert summary["answers"] == 8 * 2 * 6
    # the simulated observers read the IK pointer (exact) far better than chance
    assert summary["systems"]["ik"]["accuracy_mean"] > 0.8
    assert {(t["measure"], t["a"], t["b"]) for t in summary["tests"]} == {("accuracy", "gt_nn", "ik"),
                                                                        ("naturalness", "gt_nn", "ik")}
    for name in ("participant_means.csv", "tests.csv", "views.csv", "study.md", "study_results.png", "study_views.png"):
        assert (tmp_path / "an" / name).is_file()
    # the report's study pages: two tables and the two figures
    import io as _io

    from matplotlib.backends.backend_pdf import PdfPages

    from pointing_task.evaluation.report import ReportError, _study_pages

    with PdfPages(_io.BytesIO()) as pdf:
        _study_pages(pdf, tmp_path / "an")
        assert pdf.get_pagecount() == 4
        with pytest.raises(ReportError, match="not a study analysis folder"):
            _study_pages(pdf, tmp_path)
    assert main(["study", "analyze", str(tmp_path / "missing.sqlite"), "--out", str(tmp_path / "x")]) == 2
    assert "no study database" in capsys.readouterr().err
    # a database given to `pointing main` / `report --study` is analysed; the verdicts take its MOS
    from experiments.cli import study_analysis
    from pointing_task.evaluation.verdicts import NOT_COMPARABLE, verdicts

    assert study_analysis(str(db), tmp_path / "an2") == tmp_path / "an2" and (tmp_path / "an2" / "summary.json").is_file()
    assert study_analysis(str(tmp_path / "an"), tmp_path / "unused") == tmp_path / "an"
    rows = [r for r in verdicts({"systems": {}, "comparisons": {}}, summary) if r["section"] == "naturalness (study)"]
    gt = next(r for r in rows if r["claim"] == "GT-NN: MOS")
    ci = summary["systems"]["gt_nn"]["ci95"]["naturalness"]
    assert gt["paper"] == "4.01" and f"[{ci[0]:.2f}, {ci[1]:.2f}]" in gt["ours"] and gt["verdict"] != NOT_COMPARABLE
    assert next(r for r in rows if r["claim"] == "AMP-pfnn 8: MOS")["verdict"] == NOT_COMPARABLE  # not in this study
    assert rows[-1]["verdict"] == NOT_COMPARABLE  # the ordering needs all four of the paper's systems


def test_apex_frame_by_hand():
    from pointing_task.study.simulate import apex_frame

    # 10 fps: rest 0–4, raise 5–6, hold 7–14, retract 15–16, rest 17–19. Central-difference speeds are
    # fast at 6, 7 (1 m/s) and 14 (2 m/s); still = no fast frame within ±1 (0.15 s) → hold frames 9–12;
    # the middle (rounded down) is 10
    z = np.r_[np.zeros(5), 0.3, 0.6, np.full(8, 0.8), 0.4, 0.1, np.zeros(3)]
    wrist = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=1)
    assert apex_frame(wrist, 10.0) == 10


def test_apex_ray_of_a_gesture_points_at_its_target(stimuli):
    manifest = load_manifest(stimuli)
    names = manifest["keypoint_names"]
    rec = load_record(stimuli, "ik", 1)
    kp = np.asarray(rec["keypoints_mm"]) / 1000.0
    origin, direction = apex_ray(kp, names, rec["hand"], rec["fps"])
    to_target = np.array(manifest["targets"][1]) - origin
    assert np.degrees(np.arccos(direction @ to_target / np.linalg.norm(to_target))) < 3.0


def test_cli_refuses_bad_input(stimuli, tmp_path, capsys):
    assert main(["study", "serve", "--db", str(tmp_path / "a.sqlite"), "--stimuli", str(tmp_path / "none")]) == 2
    assert "export-stimuli" in capsys.readouterr().err
    assert main(["study", "simulate", "--db", str(tmp_path / "a.sqlite"), "--stimuli", str(stimuli),
                 "--naturalness-samples", "10", "--referential-samples", "10"]) == 2
    assert "at most the 16" in capsys.readouterr().err
    assert main(["study", "export-stimuli", "--systems", "gt_nn", "--out", str(stimuli)]) == 2
    assert "exists" in capsys.readouterr().err


def test_the_server_refuses_huge_ids_and_bodies_and_answers_in_one_format(stimuli, tmp_path):
    client = make_client(stimuli, tmp_path / "s.sqlite")
    pid, headers = new_participant(client)
    url = f"/api/participants/{pid}/answers"
    r = client.post(url, headers=headers, json={"trial_id": 2 ** 63, "rating": 3})
    assert r.status_code == 422 and "trial_id" in r.json()["error"]  # not a 500 from SQLite's INTEGER
    big = b'{"trial_id": 1, "rating": 3, "pad": "' + b"x" * (10 * 1024 * 1024) + b'"}'
    r = client.post(url, headers=headers, content=big)
    assert r.status_code == 413 and "over 65536 bytes" in r.json()["error"]  # refused by its length, unread
    r = client.post(url, headers={**headers, "Content-Type": "application/json"}, content=b'{"trial_id": "\xff\xfe"}')
    assert r.status_code == 422 and r.json()["error"].startswith("malformed request")  # invalid UTF-8
    r = client.get("/api/nowhere")
    assert r.status_code == 404 and set(r.json()) == {"error"}
    assert client.get("/docs").status_code == 404  # no Swagger page (it loads from a CDN)


def test_wrong_admin_tokens_are_rate_limited(stimuli, tmp_path):
    client = make_client(stimuli, tmp_path / "s.sqlite")
    codes = [client.get("/api/admin/export.csv", headers={"Authorization": "Bearer wrong-token"}).status_code
             for _ in range(12)]
    assert codes[:10] == [403] * 10 and codes[10:] == [429, 429]
    assert client.get("/api/admin/export.csv", headers={"Authorization": f"Bearer {ADMIN}"}).status_code == 429


def test_the_database_is_private_and_a_wrong_file_is_refused(stimuli, tmp_path):
    import stat

    from pointing_task.study.store import StudyStore, StudyStoreError

    db = tmp_path / "s.sqlite"
    make_client(stimuli, db)
    assert stat.S_IMODE(db.stat().st_mode) == 0o600
    text = tmp_path / "notes.txt"
    text.write_text("not a database\n")
    with pytest.raises(StudyStoreError, match="not an SQLite database"):
        StudyStore(text)
    with pytest.raises(StudyStoreError, match="is a folder"):
        StudyStore(tmp_path)
    for args in (["serve", "--db", str(text), "--stimuli", str(stimuli)], ["analyze", str(text), "--out",
                                                                           str(tmp_path / "a")]):
        r = subprocess.run([sys.executable, "-m", "experiments.cli", "study", *args], capture_output=True, text=True)
        assert r.returncode == 2 and "not an SQLite database" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_generated_admin_token_goes_to_a_private_file_not_stdout(stimuli, tmp_path, monkeypatch, capsys):
    import argparse
    import stat

    import experiments.study_cli as study_cli

    served = {}
    monkeypatch.setattr("pointing_task.study.server.serve", lambda app, host, port: served.update(app=app))
    monkeypatch.delenv(study_cli.ADMIN_ENV, raising=False)
    db = tmp_path / "s.sqlite"
    args = argparse.Namespace(admin_token=None, admin_token_file=None, db=str(db), stimuli=str(stimuli), systems=None,
                              naturalness_samples=2, referential_samples=2, seed=0, host="127.0.0.1", port=8000)
    study_cli.cmd_serve(args)
    token_file = tmp_path / "s.sqlite.admin-token"
    token = token_file.read_text().strip()
    assert len(token) >= 20 and stat.S_IMODE(token_file.stat().st_mode) == 0o600 and "app" in served
    out = capsys.readouterr().out
    assert token not in out and str(token_file) in out
    client = TestClient(served["app"])
    assert client.get("/api/admin/export.csv", headers={"Authorization": f"Bearer {token}"}).status_code == 200
