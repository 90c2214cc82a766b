"""The study page in a real browser: Playwright driving Debian's headless Chromium (/usr/bin/chromium,
WebGL through SwiftShader; ``apt install chromium``, never ``playwright install``). WebXR is emulated with
iwer (``?emulate=quest3``). Screenshots go to $POINTING_STUDY_SCREENSHOTS when it is set."""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest

from pointing_task.study.server import create_app
from study_support import ADMIN, export_small_stimuli, live_server

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
SPEED = 4  # playback fast-forward (test pages only)
PLAYING_CHECK = """() => {
    const s = window.__study;
    if (s.state === 'done') return {state: 'done'};
    if (s.state !== 'playing') return null;
    const out = {state: 'playing', trial: s.trial};
    if (s.trial.stage === 2) {
        out.color = s.ballColor(0);
        const p = s.ballScreen(0);
        document.querySelector('canvas').dispatchEvent(
            new MouseEvent('click', {clientX: p.x, clientY: p.y, bubbles: true}));
        out.after_click = s.state;
    }
    return out;
}"""
"""Polled every animation frame: null until a trial plays (or the study is done); then the trial and,
in stage 2, the target's colour and the state after a click on it, all in that one frame."""

if not Path(CHROMIUM).exists():
    pytest.fail(f"the browser tests need Chromium at {CHROMIUM}: apt-get install chromium", pytrace=False)
sync_api = pytest.importorskip("playwright.sync_api", reason="pip install playwright (the [test] extra)")


@pytest.fixture(scope="module")
def stimuli(tmp_path_factory):
    folder = tmp_path_factory.mktemp("browser") / "stimuli"
    export_small_stimuli(folder, num_targets=8)
    return folder


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        yield b
        b.close()


def shot(page, name: str) -> None:
    folder = os.environ.get("POINTING_STUDY_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(folder) / f"{name}.png"))


def state(page) -> str:
    return page.evaluate("window.__study.state")


def wait_state(page, wanted: str, timeout_ms: int = 30000) -> None:
    page.wait_for_function(f"window.__study && window.__study.state === {wanted!r}", timeout=timeout_ms)


def answer_rows(db) -> list[tuple]:
    con = sqlite3.connect(db)
    try:
        return con.execute("SELECT t.stage, t.view, a.rating, a.choice, a.correct FROM answers a "
                           "JOIN trials t ON t.id = a.trial_id ORDER BY t.position").fetchall()
    finally:
        con.close()


def test_a_participant_completes_both_stages_and_a_reload_resumes(stimuli, tmp_path, browser):
    db = tmp_path / "study.sqlite"
    app = create_app(stimuli, db, ADMIN, naturalness_samples=1, referential_samples=2, seed=5)
    errors = []
    with live_server(app) as url:
        page = browser.new_page(viewport={"width": 960, "height": 640})
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{url}/?test=1&speed={SPEED}")
        wait_state(page, "welcome")
        assert page.evaluate("window.__study.webgl2") is True
        assert "SwiftShader" in page.evaluate("window.__study.glRenderer")
        page.get_by_role("button", name="Start").click()
        stages, resumed, clicked = [], False, []
        while True:
            # checked in the first animation frame of the playback, inside the page: a loaded machine
            # cannot let the (fast-forwarded) gesture end between the checks
            seen = page.wait_for_function(PLAYING_CHECK, timeout=30000).json_value()
            if seen["state"] == "done":
                break
            trial = seen["trial"]
            stages.append(trial["stage"])
            if trial["stage"] == 2:
                assert seen["color"] == 0x111111  # black while the gesture plays
                assert seen["after_click"] == "playing"  # a click on the target during the gesture: ignored
            wait_state(page, "answer")
            if trial["stage"] == 1:
                assert page.locator("#rating").is_visible()
                if len(stages) == 1:
                    shot(page, "stage1_naturalness")
                page.get_by_role("button", name="4", exact=True).click()
            else:
                assert page.evaluate("window.__study.ballColor(0)") == 0xF2F2F2  # white: selectable
                if len(stages) == 3:
                    shot(page, f"stage2_{trial['condition']}")
                ball = page.evaluate("window.__study.nearestBall()")  # no other ball can hide it
                clicked.append(ball)
                page.evaluate(f"window.__study.lookAt(window.__study.ballWorld({ball}))")  # the participant turns
                page.mouse.click(*xy(page.evaluate(f"window.__study.ballScreen({ball})")))
                if not resumed:  # reload mid-study: the page resumes at the next trial, not the welcome
                    page.wait_for_function(f"window.__study.trial && window.__study.trial.id !== {trial['id']}")
                    page.reload()
                    page.wait_for_function("['playing', 'done'].includes(window.__study.state)", timeout=30000)
                    assert page.locator("#welcome").is_hidden()
                    resumed = True
                    continue
            page.wait_for_function(f"!window.__study.trial || window.__study.trial.id !== {trial['id']}"
                                   " || window.__study.state === 'done'")
        shot(page, "done")
        assert page.locator("#done").is_visible()
        assert not errors and not page.evaluate("window.__study.errors")
    rows = answer_rows(db)
    assert [r[0] for r in rows] == [1, 1, 2, 2, 2, 2]  # stage 1 (2 systems × 1) before stage 2 (2 × 2)
    assert [r[2] for r in rows[:2]] == [4, 4] and all(r[3] is not None for r in rows[2:])
    assert [r[3] for r in rows[2:]] == clicked  # the clicked ball is the one stored
    assert len(stages) == 6  # each trial was shown once (the reload resumed at the next one)


def xy(p: dict) -> tuple[float, float]:
    return p["x"], p["y"]


def test_webxr_emulated_headset_answers_with_the_controller(stimuli, tmp_path, browser):
    db = tmp_path / "xr.sqlite"
    app = create_app(stimuli, db, ADMIN, naturalness_samples=1, referential_samples=1, seed=2)
    with live_server(app) as url:
        page = browser.new_page(viewport={"width": 800, "height": 600})
        page.goto(f"{url}/?test=1&speed={SPEED}&emulate=quest3")
        wait_state(page, "welcome")
        page.get_by_role("button", name="Start").click()
        wait_state(page, "playing")
        aimed = []
        vr = page.get_by_role("button", name="ENTER VR")
        vr.click()
        page.wait_for_function("window.__study.presenting === true", timeout=15000)
        for _ in range(4):  # 2 systems × (1 naturalness + 1 referential)
            page.wait_for_function("['answer', 'done'].includes(window.__study.state)", timeout=30000)
            trial = page.evaluate("window.__study.trial")
            ball = page.evaluate("window.__study.nearestBall()")
            aim = ("window.__study.tileWorld(4)" if trial["stage"] == 1 else f"window.__study.ballWorld({ball})")
            if trial["stage"] == 2:
                aimed.append(ball)
            assert page.evaluate(f"window.__study.aimController(1, {aim})")
            frames = page.evaluate("window.__study.frames")
            page.wait_for_function(f"window.__study.frames > {frames} + 2")
            if trial["stage"] == 2 and not os.path.exists(tmp_path / "xr_shot"):
                shot(page, "stage2_webxr")
                (tmp_path / "xr_shot").touch()
            page.evaluate("window.__study.xrDevice.controllers.right.updateButtonValue('trigger', 1)")
            page.wait_for_function(f"window.__study.frames > {frames} + 5")
            page.evaluate("window.__study.xrDevice.controllers.right.updateButtonValue('trigger', 0)")
            page.wait_for_function(f"window.__study.state === 'done' || window.__study.trial.id !== {trial['id']}",
                                   timeout=15000)
        wait_state(page, "done")
        assert page.evaluate("window.__study.xrSelects") >= 4
    rows = answer_rows(db)
    assert [r[0] for r in rows] == [1, 1, 2, 2]
    assert [r[2] for r in rows[:2]] == [4, 4] and [r[3] for r in rows[2:]] == aimed
