"""The study server: the page, its static files and the JSON API under ``/api`` (FastAPI).

API (every error is ``{"error": "<one line>"}`` with a 4xx status; the page uses only these):

``POST /api/participants``                     → 201 ``{"participant_id", "token", "total"}``
    Create an anonymous participant and draw their trial plan. Keep the token: it is shown once.
``GET  /api/participants/{id}/next``           → 200 ``{"done", "progress", "trial"}``
    Header ``Authorization: Bearer <token>``. The first unanswered trial: ``id``, ``stage`` (1 or 2),
    ``question``, ``view`` (``eye`` and ``look_at``, world metres), ``balls`` (stage 2: three
    positions, or null) and ``motion`` (the stimulus: ``fps``, ``hand``, ``keypoints_mm``). The
    system's name is not sent.
``POST /api/participants/{id}/answers``        → 201 ``{"trial_id", "answered_at"}``
    Same header; body ``{"trial_id", "rating": 1–5}`` (stage 1) or ``{"trial_id", "choice": 0–2}``
    (stage 2), optional ``"response_ms"``. 401 no/unknown token, 403 another participant's trial or
    token, 404 no such trial, 409 already answered, 422 a malformed body.
``GET  /api/admin/export.csv``                 → 200 text/csv of every trial and answer
    Header ``Authorization: Bearer <admin token>``; 401/403 otherwise.
``GET  /api/design``                           → the public design (counts, questions, conditions).
"""

from __future__ import annotations

import functools
import hmac
import os
import threading
import time
from pathlib import Path
from typing import Sequence

import numpy as np
from fastapi import FastAPI, Header, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException
from pydantic import BaseModel, ConfigDict, Field

from pointing_task.study.stimuli import load_manifest, load_record, view_eye
from pointing_task.study.store import AnswerError, StudyStore, participant_plan

STATIC = Path(__file__).parent / "static"
QUESTIONS = {1: "How natural do you find the animation?",
             2: "Which ball is the character pointing at?"}
LOOK_AT_ACROSS = [0.0, 0.0, 1.3]
"""Across: the participant faces the character's chest."""
SIDE_LOOK_DISTANCE_M = 2.0


class Answer(BaseModel):
    """An answer post (exactly one of rating / choice, checked against the trial's stage)."""

    model_config = ConfigDict(extra="forbid")
    trial_id: int = Field(ge=0, le=2**63 - 1)  # an SQLite INTEGER
    rating: int | None = Field(default=None, ge=1, le=5)
    choice: int | None = Field(default=None, ge=0, le=2)
    response_ms: float | None = Field(default=None, ge=0)


class NewParticipant(BaseModel):
    model_config = ConfigDict(extra="forbid")
    user_agent: str | None = Field(default=None, max_length=300)


MAX_BODY_BYTES = 64 * 1024
"""Largest request body the server reads (an answer is ~100 bytes); more is refused with 413 unread."""


class BodyLimit:
    """ASGI middleware: 413 for a body over ``limit`` bytes, by its Content-Length before reading it,
    or as soon as a body without one passes the limit."""

    def __init__(self, app, limit: int):
        self.app, self.limit = app, limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.limit):
            return await self._refuse(send)
        seen = 0

        async def counted():
            nonlocal seen
            message = await receive()
            seen += len(message.get("body", b""))
            if seen > self.limit:
                raise _TooLarge()
            return message

        try:
            await self.app(scope, counted, send)
        except _TooLarge:
            await self._refuse(send)

    async def _refuse(self, send):
        await JSONResponse({"error": f"request body over {self.limit} bytes"}, status_code=413)(
            {"type": "http"}, None, send)


class _TooLarge(Exception):
    pass


class AdminFailures:
    """Wrong admin tokens in the last minute: after ``limit`` of them the export answers 429."""

    def __init__(self, limit: int = 10, window_s: float = 60.0):
        self.limit, self.window_s, self._times, self._lock = limit, window_s, [], threading.Lock()

    def add(self) -> None:
        with self._lock:
            self._times.append(time.monotonic())

    def blocked(self) -> bool:
        with self._lock:
            cutoff = time.monotonic() - self.window_s
            self._times = [t for t in self._times if t > cutoff]
            return len(self._times) >= self.limit


def bearer(authorization: str | None) -> str | None:
    if authorization and authorization.lower().startswith("bearer "):
        return authorization[7:].strip() or None
    return None


SIDE_STEP_BACK_M = (-0.35, 0.10)
"""Side by side, the page's eye is this far behind (x) and further out (|y|) than the evaluation's
observer (0, ∓0.45, 1.6): at the shoulder, but with the pointing arm in view instead of filling it."""


def trial_view(view: str, hand: str) -> dict:
    """Where the participant's eyes are and what they look at (world metres)."""
    eye = view_eye(view, hand)
    if view == "side_by_side":
        eye = [eye[0] + SIDE_STEP_BACK_M[0], float(eye[1] + np.sign(eye[1]) * SIDE_STEP_BACK_M[1]), eye[2]]
    look = LOOK_AT_ACROSS if view == "across" else [SIDE_LOOK_DISTANCE_M, eye[1], eye[2] - 0.2]
    return {"condition": view, "eye": eye, "look_at": look}


def _add_error_handlers(app: FastAPI) -> None:
    """Every error is ``{"error": message}``: answer errors, HTTP errors and malformed bodies (422)."""

    @app.exception_handler(AnswerError)
    async def answer_error(request: Request, exc: AnswerError):
        return JSONResponse({"error": str(exc)}, status_code=exc.status)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException):
        if exc.status_code == 400:  # FastAPI could not decode the body (invalid UTF-8, say): malformed, as below
            return JSONResponse({"error": f"malformed request: {exc.detail}"}, status_code=422)
        return JSONResponse({"error": str(exc.detail)}, status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def invalid_body(request: Request, exc: RequestValidationError):
        parts = []
        for err in exc.errors():
            where = ".".join(str(p) for p in err.get("loc", ()) if p != "body") or "body"
            parts.append(f"{where}: {err.get('msg')}")
        return JSONResponse({"error": "malformed request: " + "; ".join(parts)}, status_code=422)


def _add_participant_routes(app: FastAPI, store: StudyStore, manifest: dict, systems: list[str], targets: np.ndarray,
                            distractors: np.ndarray, naturalness_samples: int, referential_samples: int,
                            record, rng: np.random.Generator) -> None:
    """The design, a new participant (their plan drawn from ``rng``), their next trial and their answers."""
    rng_lock = threading.Lock()

    @app.get("/api/design")
    def get_design():
        return {"naturalness_samples": naturalness_samples, "referential_samples": referential_samples,
                "num_systems": len(systems), "questions": QUESTIONS, "conditions": manifest["conditions"],
                "keypoint_names": manifest["keypoint_names"], "bones": manifest["bones"],
                "rating_scale": [1, 5]}

    @app.post("/api/participants", status_code=201)
    def new_participant(body: NewParticipant | None = None):
        with rng_lock:
            plan = participant_plan(systems, targets, distractors, naturalness_samples,
                                    referential_samples, np.random.default_rng(rng.integers(2**63)))
        pid, token = store.create_participant(plan, body.user_agent if body else None)
        return {"participant_id": pid, "token": token, "total": len(plan)}

    @app.get("/api/participants/{pid}/next")
    def next_trial(pid: str, authorization: str | None = Header(default=None)):
        store.authenticate(pid, bearer(authorization))
        trial = store.next_trial(pid)
        progress = store.progress(pid)
        if trial is None:
            return {"done": True, "progress": progress, "trial": None}
        motion = record(trial["system"], trial["target_index"])
        return {"done": False, "progress": progress, "trial": {
            "id": trial["id"], "stage": trial["stage"], "question": QUESTIONS[trial["stage"]],
            "view": trial_view(trial["view"], motion["hand"]), "balls": trial["balls"], "motion": motion}}

    @app.post("/api/participants/{pid}/answers", status_code=201)
    def post_answer(pid: str, answer: Answer, authorization: str | None = Header(default=None)):
        store.authenticate(pid, bearer(authorization))
        row = store.answer(pid, answer.trial_id, answer.rating, answer.choice, answer.response_ms)
        return {"trial_id": row["trial_id"], "answered_at": row["answered_at"]}


def _add_admin_routes(app: FastAPI, store: StudyStore, admin_token: str) -> None:
    """The CSV export, behind the admin token (wrong tokens are rate-limited)."""
    failures = AdminFailures()

    @app.get("/api/admin/export.csv")
    def export(authorization: str | None = Header(default=None)):
        given = bearer(authorization)
        if not given:
            raise AnswerError(401, "missing admin token (send 'Authorization: Bearer <admin token>')")
        if failures.blocked():
            raise AnswerError(429, "too many wrong admin tokens; try again in a minute")
        if not hmac.compare_digest(given.encode(), admin_token.encode()):
            failures.add()
            raise AnswerError(403, "wrong admin token")
        return Response(store.export_csv(), media_type="text/csv",
                        headers={"Content-Disposition": 'attachment; filename="study.csv"'})


def create_app(stimuli: str | os.PathLike, db: str | os.PathLike, admin_token: str,
               systems: Sequence[str] | None = None, naturalness_samples: int = 5, referential_samples: int = 10,
               seed: int | None = None) -> FastAPI:
    """The study app.

    Args:
        stimuli: folder written by ``pointing study export-stimuli``.
        db: the SQLite file (created if missing; refused if made for another design).
        admin_token: the secret of ``/api/admin/*``.
        systems: the systems to compare (default: every system in the stimuli).
        naturalness_samples, referential_samples: targets per system in stage 1 and stage 2 (paper: 5, 10).
        seed: seed of the participants' plans (None: fresh entropy; a seed makes a scripted study repeatable).
    """
    if len(admin_token) < 8:
        raise ValueError("the admin token must be at least 8 characters")
    manifest = load_manifest(stimuli, systems)
    systems = list(systems or manifest["systems"])
    targets, distractors = np.asarray(manifest["targets"]), np.asarray(manifest["distractors"])
    design = {"stimuli_seed": manifest["seed"], "num_targets": manifest["num_targets"], "systems": systems,
              "naturalness_samples": naturalness_samples, "referential_samples": referential_samples}
    if naturalness_samples < 1 or referential_samples < 1 or naturalness_samples + referential_samples > len(targets):
        raise ValueError(f"naturalness ({naturalness_samples}) and referential ({referential_samples}) samples must "
                         f"be ≥ 1 and together at most the {len(targets)} stimuli targets")
    store = StudyStore(db)
    store.check_design(design)

    @functools.lru_cache(maxsize=4096)
    def record(system: str, index: int) -> dict:
        return load_record(stimuli, system, index)

    for s in systems:  # every stimulus is readable before the first participant comes
        for i in range(len(targets)):
            record(s, i)
    app = FastAPI(title="pointing-amp perceptual study", version="1",
                  description=__doc__.split("\n\n", 1)[1] if __doc__ else None,
                  docs_url=None, redoc_url=None)  # no Swagger page: it loads from a CDN (the API is in docs/study.md)
    app.add_middleware(BodyLimit, limit=MAX_BODY_BYTES)
    app.state.store = store
    app.state.systems = systems

    _add_error_handlers(app)
    _add_participant_routes(app, store, manifest, systems, targets, distractors, naturalness_samples,
                            referential_samples, record, np.random.default_rng(seed))
    _add_admin_routes(app, store, admin_token)
    @app.get("/")
    def index():
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    return app


def serve(app: FastAPI, host: str = "127.0.0.1", port: int = 8000) -> None:
    """Run the app with uvicorn until interrupted."""
    import uvicorn

    uvicorn.run(app, host=host, port=port, log_level="info")
