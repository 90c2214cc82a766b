"""``pointing study ...``: the perceptual study's commands (docs/study.md).

    pointing study export-stimuli [--systems ...] [--targets 100] [--seed 0] --out DIR
    pointing study serve --systems ... --db study.sqlite [--stimuli DIR] [--host 127.0.0.1 --port 8000]
    pointing study simulate --db DB [--stimuli DIR] --participants 39 [--seed 0]
    pointing study analyze DB --out DIR
"""

from __future__ import annotations

import argparse
import os
import secrets
import sys
from pathlib import Path

from experiments.errors import CommandError, progress_printer as _progress

DEFAULT_STIMULI = "study_stimuli"
ADMIN_ENV = "POINTING_STUDY_ADMIN_TOKEN"


def cmd_export(args: argparse.Namespace) -> None:
    from pointing_task.study.stimuli import export_stimuli

    if args.targets < 1:
        raise CommandError(f"--targets must be ≥ 1, got {args.targets}")
    manifest = export_stimuli(args.systems, args.out, num_targets=args.targets, seed=args.seed,
                              progress=lambda m: print(m, file=sys.stderr, flush=True))
    print(f"wrote {len(manifest['systems'])} systems × {manifest['num_targets']} stimuli to {args.out}")


def _app(args: argparse.Namespace, admin_token: str):
    from pointing_task.study.server import create_app

    try:
        return create_app(args.stimuli, args.db, admin_token, systems=args.systems,
                          naturalness_samples=args.naturalness_samples, referential_samples=args.referential_samples,
                          seed=args.seed)
    except ValueError as e:
        raise CommandError(str(e)) from e


def cmd_serve(args: argparse.Namespace) -> None:
    from pointing_task.study.server import serve

    token = os.environ.get(ADMIN_ENV)
    if args.admin_token_file:
        try:
            token = Path(args.admin_token_file).read_text().strip()
        except OSError as e:
            raise CommandError(f"--admin-token-file {args.admin_token_file}: {e.strerror}") from None
    token = args.admin_token or token
    generated = not token
    if generated:
        token = secrets.token_urlsafe(18)
    app = _app(args, token)  # the database and stimuli are checked before anything is written
    if generated:  # the new secret goes to a private file beside the database, never to stdout
        path = Path(f"{args.db}.admin-token")
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(token + "\n")
        os.chmod(path, 0o600)
        print(f"admin token written to {path} (mode 0600); CSV export: GET /api/admin/export.csv with "
              "'Authorization: Bearer <token>'", flush=True)
    where = f"http://{'localhost' if args.host in ('127.0.0.1', 'localhost') else args.host}:{args.port}/"
    print(f"study of {', '.join(app.state.systems)} on {where} (WebXR needs https or localhost); "
          f"answers in {args.db}", flush=True)
    serve(app, host=args.host, port=args.port)


def cmd_simulate(args: argparse.Namespace) -> None:
    from fastapi.testclient import TestClient

    from pointing_task.study.simulate import simulate_participants

    if args.participants < 1:
        raise CommandError(f"--participants must be ≥ 1, got {args.participants}")
    with TestClient(_app(args, secrets.token_urlsafe(18))) as client:
        ids = simulate_participants(client, args.participants, seed=args.seed,
                                    progress=_progress("simulated participants"))
    print(f"{len(ids)} SIMULATED participants answered every trial in {args.db}")


def cmd_analyze(args: argparse.Namespace) -> None:
    from pointing_task.study.analysis import analyze

    summary = analyze(args.db, args.out, alpha=args.alpha)
    print(Path(args.out, "study.md").read_text())
    print(f"wrote {args.out} ({summary['participants']} participants)")


def add_study_parser(sub) -> None:
    """Register ``pointing study`` and its subcommands on the main parser's subparsers."""
    from pointing_task.evaluation.paper import PAPER_SYSTEMS

    study = sub.add_parser("study", help="the perceptual study: stimuli, server, simulated participants, analysis")
    cmds = study.add_subparsers(dest="study_command", required=True)

    p = cmds.add_parser("export-stimuli", help="every system's gesture for every test target, for the page")
    p.add_argument("--systems", nargs="+", default=list(PAPER_SYSTEMS), help="default: the paper's four")
    p.add_argument("--targets", type=int, default=100, help="test targets (paper: 100)")
    p.add_argument("--seed", type=int, default=0, help="seed of the targets and distractors")
    p.add_argument("--out", default=DEFAULT_STIMULI, help=f"output folder (default {DEFAULT_STIMULI}/)")
    p.set_defaults(func=cmd_export)

    def design_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--db", required=True, help="SQLite file (created if missing)")
        p.add_argument("--stimuli", default=DEFAULT_STIMULI, help=f"stimuli folder (default {DEFAULT_STIMULI}/)")
        p.add_argument("--systems", nargs="+", help="systems to compare (default: all in the stimuli)")
        p.add_argument("--naturalness-samples", type=int, default=5, help="stage-1 targets per system (paper 5)")
        p.add_argument("--referential-samples", type=int, default=10, help="stage-2 targets per system (paper 10)")

    p = cmds.add_parser("serve", help="run the study server and page")
    design_args(p)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--admin-token", help="secret of the CSV export (visible in the process list: prefer "
                                         f"${ADMIN_ENV} or --admin-token-file; default: a new one written to DB.admin-token)")
    p.add_argument("--admin-token-file", help="a file holding the admin token")
    p.add_argument("--seed", type=int, default=None, help="seed of the participants' plans (default: random)")
    p.set_defaults(func=cmd_serve)

    p = cmds.add_parser("simulate", help="fill a database with SIMULATED participants (pipeline checks only)")
    design_args(p)
    p.add_argument("--participants", type=int, default=39, help="how many (paper: 39 people)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_simulate)

    p = cmds.add_parser("analyze", help="per-participant means, Wilcoxon + Holm, across vs side-by-side, figures")
    p.add_argument("db", help="study SQLite file")
    p.add_argument("--out", required=True, help="output folder (tables, summary.json, figures)")
    p.add_argument("--alpha", type=float, default=0.01, help="significance level after Holm (paper 0.01)")
    p.set_defaults(func=cmd_analyze)
