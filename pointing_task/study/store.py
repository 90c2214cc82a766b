"""SQLite storage of the perceptual study: participants, their trial plans and their answers.

One database file in WAL mode (readers never block the writer), one connection shared by the
server's threads behind a lock, every write in one transaction. Participants are anonymous: a random
id and a secret token, of which only the SHA-256 is stored. Each participant's whole plan is drawn
and stored when they are created (paper §VR perceptual test):

- stage 1 (naturalness): ``naturalness_samples`` targets drawn from the test targets, shown by every
  system (so the systems are compared on the same targets), in a random order; across view, no balls;
- stage 2 (referential game): ``referential_samples`` other draws, likewise shared by every system;
  half of the targets are seen 'across' and half 'side-by-side' (the same target has the same view
  for every system); the three balls (target + two distractors) in a random order.

Stage 1 is finished before stage 2 (trial positions). Answers are checked here, not only in the web
layer: the trial must exist and belong to the participant, the rating must be 1–5 on stage 1 and
the choice 0–2 on stage 2, and a trial is answered once (a primary key, so two concurrent posts
cannot both land).
"""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import io
import json
import os
import secrets
import sqlite3
import threading
from pathlib import Path
from typing import Sequence

import numpy as np

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    id TEXT PRIMARY KEY, token_sha256 TEXT NOT NULL UNIQUE, created_at TEXT NOT NULL, user_agent TEXT);
CREATE TABLE IF NOT EXISTS trials (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    participant_id TEXT NOT NULL REFERENCES participants(id),
    position INTEGER NOT NULL, stage INTEGER NOT NULL CHECK (stage IN (1, 2)),
    system TEXT NOT NULL, target_index INTEGER NOT NULL, view TEXT NOT NULL,
    balls TEXT, correct_ball INTEGER,
    UNIQUE (participant_id, position));
CREATE TABLE IF NOT EXISTS answers (
    trial_id INTEGER PRIMARY KEY REFERENCES trials(id),
    participant_id TEXT NOT NULL REFERENCES participants(id),
    rating INTEGER CHECK (rating BETWEEN 1 AND 5), choice INTEGER CHECK (choice BETWEEN 0 AND 2),
    correct INTEGER, response_ms REAL, answered_at TEXT NOT NULL);
"""
DESIGN_KEY = "design"


SQLITE_MAGIC = b"SQLite format 3\x00"


class StudyStoreError(ValueError):
    """A --db that is a folder or not an SQLite study database."""


class AnswerError(ValueError):
    """A refused request; ``status`` is the HTTP status the server answers with."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


def now() -> str:
    """UTC timestamp, ISO 8601 with milliseconds."""
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="milliseconds")


def token_hash(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def participant_plan(systems: Sequence[str], targets: np.ndarray, distractors: np.ndarray,
                     naturalness_samples: int, referential_samples: int, rng: np.random.Generator) -> list[dict]:
    """One participant's trials in presentation order (see the module docstring).

    Args:
        systems: system names.
        targets: (N, 3) test targets; distractors: (N, 2, 3).
        naturalness_samples, referential_samples: targets per system in stage 1 and 2.
    """
    n = len(targets)
    if naturalness_samples + referential_samples > n:
        raise ValueError(f"{naturalness_samples} + {referential_samples} samples need that many of the "
                         f"{n} test targets")
    drawn = rng.permutation(n)
    stage1, stage2 = drawn[:naturalness_samples], drawn[naturalness_samples:naturalness_samples + referential_samples]
    views = np.array(["across", "side_by_side"])[np.arange(len(stage2)) % 2]
    rng.shuffle(views)
    trials = [{"stage": 1, "system": s, "target_index": int(t), "view": "across", "balls": None, "correct_ball": None}
              for s in systems for t in stage1]
    order1 = rng.permutation(len(trials))
    second = []
    for s in systems:
        for t, view in zip(stage2, views):
            balls = np.concatenate([targets[t][None], distractors[t]])
            perm = rng.permutation(3)
            second.append({"stage": 2, "system": s, "target_index": int(t), "view": str(view),
                           "balls": balls[perm].round(4).tolist(), "correct_ball": int(np.flatnonzero(perm == 0)[0])})
    order2 = rng.permutation(len(second))
    return [trials[i] for i in order1] + [second[i] for i in order2]


class StudyStore:
    """The study database (thread-safe; see the module docstring)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        if self.path.is_dir():
            raise StudyStoreError(f"{self.path}: is a folder, not a study database file")
        if self.path.is_file() and self.path.stat().st_size:
            with open(self.path, "rb") as f:
                if f.read(16) != SQLITE_MAGIC:
                    raise StudyStoreError(f"{self.path}: not an SQLite database (not a study database)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.path.exists():  # private from the first byte: answers and token hashes
            os.close(os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
        try:
            self._con = sqlite3.connect(self.path, check_same_thread=False, timeout=30.0, isolation_level=None)
            self._con.row_factory = sqlite3.Row
            self._lock = threading.Lock()
            with self._lock:
                self._con.execute("PRAGMA journal_mode=WAL")
                self._con.execute("PRAGMA foreign_keys=ON")
                self._con.executescript(SCHEMA)
        except sqlite3.DatabaseError as e:
            raise StudyStoreError(f"{self.path}: not a usable study database ({e})") from None
        for f in (self.path, Path(f"{self.path}-wal"), Path(f"{self.path}-shm")):
            if f.exists():
                os.chmod(f, 0o600)

    def close(self) -> None:
        with self._lock:
            self._con.close()

    def _write(self, sql_and_args: list[tuple[str, tuple]]) -> None:
        with self._lock:
            self._con.execute("BEGIN IMMEDIATE")
            try:
                for sql, args in sql_and_args:
                    self._con.execute(sql, args)
            except BaseException:
                self._con.execute("ROLLBACK")
                raise
            self._con.execute("COMMIT")

    def _query(self, sql: str, args: tuple = ()) -> list[sqlite3.Row]:
        with self._lock:
            return self._con.execute(sql, args).fetchall()

    # design ---------------------------------------------------------------------------------------
    def check_design(self, design: dict) -> None:
        """Record the study design on first use; refuse a database made for another design."""
        rows = self._query("SELECT value FROM meta WHERE key = ?", (DESIGN_KEY,))
        text = json.dumps(design, sort_keys=True)
        if not rows:
            self._write([("INSERT INTO meta (key, value) VALUES (?, ?)", (DESIGN_KEY, text))])
        elif json.loads(rows[0]["value"]) != json.loads(text):
            raise ValueError(f"{self.path} holds a study with another design ({rows[0]['value']}); "
                             "use a new --db for this one")

    def design(self) -> dict | None:
        rows = self._query("SELECT value FROM meta WHERE key = ?", (DESIGN_KEY,))
        return json.loads(rows[0]["value"]) if rows else None

    # participants ---------------------------------------------------------------------------------
    def create_participant(self, plan: list[dict], user_agent: str | None = None) -> tuple[str, str]:
        """Store a participant and their plan; return (participant id, secret token)."""
        pid, token = secrets.token_hex(8), secrets.token_urlsafe(24)
        ops = [("INSERT INTO participants (id, token_sha256, created_at, user_agent) VALUES (?, ?, ?, ?)",
                (pid, token_hash(token), now(), (user_agent or "")[:300]))]
        for pos, t in enumerate(plan):
            ops.append(("INSERT INTO trials (participant_id, position, stage, system, target_index, view, balls, "
                        "correct_ball) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                        (pid, pos, t["stage"], t["system"], t["target_index"], t["view"],
                         json.dumps(t["balls"]) if t["balls"] is not None else None, t["correct_ball"])))
        self._write(ops)
        return pid, token

    def authenticate(self, pid: str, token: str | None) -> None:
        """Raise AnswerError (401/403/404) unless ``token`` is participant ``pid``'s."""
        if not token:
            raise AnswerError(401, "missing participant token (send 'Authorization: Bearer <token>')")
        rows = self._query("SELECT id FROM participants WHERE token_sha256 = ?", (token_hash(token),))
        if not rows:
            raise AnswerError(401, "unknown participant token")
        if rows[0]["id"] != pid:
            raise AnswerError(403, f"this token does not belong to participant {pid}")

    def progress(self, pid: str) -> dict:
        row = self._query("SELECT COUNT(*) AS total, COUNT(a.trial_id) AS answered FROM trials t "
                          "LEFT JOIN answers a ON a.trial_id = t.id WHERE t.participant_id = ?", (pid,))[0]
        return {"answered": row["answered"], "total": row["total"]}

    def next_trial(self, pid: str) -> dict | None:
        """The participant's first unanswered trial (stage 1 comes first), or None when done."""
        rows = self._query("SELECT t.* FROM trials t LEFT JOIN answers a ON a.trial_id = t.id "
                           "WHERE t.participant_id = ? AND a.trial_id IS NULL ORDER BY t.position LIMIT 1", (pid,))
        if not rows:
            return None
        t = dict(rows[0])
        t["balls"] = json.loads(t["balls"]) if t["balls"] else None
        return t

    def answer(self, pid: str, trial_id: int, rating: int | None = None, choice: int | None = None,
               response_ms: float | None = None) -> dict:
        """Store one answer; return the stored row. Raises AnswerError with the HTTP status."""
        rows = self._query("SELECT participant_id, stage, correct_ball FROM trials WHERE id = ?", (trial_id,))
        if not rows:
            raise AnswerError(404, f"no trial {trial_id}")
        trial = rows[0]
        if trial["participant_id"] != pid:
            raise AnswerError(403, f"trial {trial_id} does not belong to participant {pid}")
        if trial["stage"] == 1:
            if rating is None or choice is not None:
                raise AnswerError(422, f"trial {trial_id} is a naturalness trial: send 'rating' (1–5) only")
            if not 1 <= rating <= 5:
                raise AnswerError(422, f"rating must be 1–5, got {rating}")
        else:
            if choice is None or rating is not None:
                raise AnswerError(422, f"trial {trial_id} is a referential trial: send 'choice' (0, 1 or 2) only")
            if not 0 <= choice <= 2:
                raise AnswerError(422, f"choice must be 0, 1 or 2, got {choice}")
        if response_ms is not None and not (0 <= response_ms < 1e9):
            raise AnswerError(422, f"response_ms must be ≥ 0, got {response_ms}")
        correct = None if choice is None else int(choice == trial["correct_ball"])
        row = {"trial_id": trial_id, "participant_id": pid, "rating": rating, "choice": choice, "correct": correct,
               "response_ms": response_ms, "answered_at": now()}
        try:
            self._write([("INSERT INTO answers (trial_id, participant_id, rating, choice, correct, response_ms, "
                          "answered_at) VALUES (:trial_id, :participant_id, :rating, :choice, :correct, "
                          ":response_ms, :answered_at)", row)])
        except sqlite3.IntegrityError as e:
            if "UNIQUE" in str(e) or "PRIMARY KEY" in str(e):
                raise AnswerError(409, f"trial {trial_id} is already answered") from e
            raise
        return row

    # export ---------------------------------------------------------------------------------------
    EXPORT_COLUMNS = ("participant_id", "trial_id", "position", "stage", "system", "target_index", "view",
                      "correct_ball", "rating", "choice", "correct", "response_ms", "answered_at")

    def answers_table(self) -> list[dict]:
        """Every trial with its answer (unanswered trials have empty answer fields)."""
        rows = self._query("SELECT t.participant_id, t.id AS trial_id, t.position, t.stage, t.system, t.target_index, "
                           "t.view, t.correct_ball, a.rating, a.choice, a.correct, a.response_ms, a.answered_at "
                           "FROM trials t LEFT JOIN answers a ON a.trial_id = t.id "
                           "ORDER BY t.participant_id, t.position")
        return [dict(r) for r in rows]

    def export_csv(self) -> str:
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.EXPORT_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.answers_table())
        return buf.getvalue()
