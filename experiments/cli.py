"""The ``pointing`` command line.

Subcommands (this layer is the only one that imports every package):

    pointing tasks [--json]                     the registered pointing tasks (clips, target ranges)
    pointing data synth --seed S --out DIR      generate the synthetic dataset
    pointing data import-bvh FILE --target X Y Z [--hand right|left] [--map MAP.yaml] [--out FILE.npz]
    pointing data import-bvh DIR --targets CSV --out DATASET [--test F] [--seed S]   a folder of takes
    pointing data export-bvh CLIP.npz|DATASET --out FILE.bvh|DIR   clips as BVH takes (+ targets.csv)
    pointing data clusters DIR                  (re)compute the dataset's target clusters
    pointing data figures DIR --out FILE        dataset figures (PDF or PNG)
    pointing data validate DIR                  check every clip of a dataset folder
    pointing study export-stimuli|serve|simulate|analyze   the perceptual study (experiments/study_cli.py)

Errors print one line ``pointing: error: ...`` and exit with status 2; a folder import exits with the
number of takes that failed (0: all imported; at least 1 when nothing was written).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from experiments.errors import CommandError, ExperimentError, progress_printer as _progress

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: offscreen rendering on headless machines

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT, as a shell reports a Ctrl-C."""




def cmd_synth(args: argparse.Namespace) -> None:
    from motions.generator import SynthConfig
    from motions.synth_dataset import synthesize_dataset
    from pointing_task.clusters import cluster_files

    if args.seed < 0:
        raise CommandError(f"--seed must be a non-negative integer, got {args.seed}")
    manifest = synthesize_dataset(args.out, seed=args.seed, config=SynthConfig(),
                                  progress=_progress("generating clips"), extra_files=cluster_files)
    cal = manifest["calibration"]
    bw = cal["scott_bandwidth_m"]
    paper = cal["paper_scott_bandwidth_m"]
    print(f"wrote {len(manifest['clips'])} clips to {args.out} (seed {args.seed}; SYNTHETIC data)")
    print("Scott bandwidth of the {} training targets (m): ".format(cal["num_train_clips"]) +
          ", ".join(f"{k} {bw[k]:.3f} (paper {paper[k]:.2f}, {100 * (bw[k] / paper[k] - 1):+.0f}%)"
                    for k in ("lateral", "height", "depth")))
    print(f"peak r_pt per clip: mean {cal['peak_r_pt']['mean']:.3f} (max possible 0.632); "
          f"peak wrist speed {cal['peak_wrist_speed_mps']['min']:.2f}–{cal['peak_wrist_speed_mps']['max']:.2f} m/s")
    _print_clusters(args.out)


def _print_clusters(root) -> None:
    from pointing_task.clusters import load_clusters

    clusters = load_clusters(root)
    print("target clusters (MeanShift, Scott bandwidth): " + "; ".join(
        f"{key}: {p.num_clusters} (bandwidth {p.bandwidth_m:.3f} m)" if p.num_clusters > 1 else f"{key}: 1"
        for key, p in clusters.partitions.items()))


def cmd_clusters(args: argparse.Namespace) -> None:
    from pointing_task.clusters import write_clusters

    path = write_clusters(args.dir)
    print(f"wrote {path}")
    _print_clusters(args.dir)


def cmd_import_bvh(args: argparse.Namespace) -> int:
    from motions.bvh import import_plan, retarget_bvh
    from motions.clip import save_clip

    if Path(args.file).is_dir():
        return _import_bvh_folder(args)
    if args.target is None or args.targets:
        raise CommandError("import-bvh FILE needs --target X Y Z (--targets CSV is for a folder of takes)")
    def say(plan: dict) -> None:  # printed before the slow part
        print(f"{args.file}: {plan['frames']} frames at {plan['fps']:g} fps; up {plan['up']}, scale "
              f"{plan['scale']:g} m per file unit" + (f" ({plan['detected']})" if plan["detected"] else ""))
        print("joints: " + ", ".join(f"{k}={v}" for k, v in plan["joint_map"].items()), flush=True)

    if args.dry_run:
        say(import_plan(args.file, map_path=args.map, up=args.up, scale=args.scale))
        return 0
    clip = retarget_bvh(args.file, target=args.target, hand=args.hand, map_path=args.map, up=args.up,
                        scale=args.scale, progress=_progress("retargeting frames"), on_plan=say)
    out = Path(args.out) if args.out else Path(Path(args.file).stem + ".npz")
    save_clip(clip, out)
    print(f"wrote {out}: {clip.num_frames} frames at {clip.fps:g} fps, {clip.hand} hand, target "
          f"{[round(float(v), 3) for v in clip.target]} m, phase bounds {clip.phase_bounds.tolist()}")
    return 0


MAX_FAILED_EXIT = 100
"""A folder import exits with the number of takes that failed (at least 1 if it wrote nothing), up to this."""


def _import_bvh_folder(args: argparse.Namespace) -> int:
    """import-bvh DIR --targets CSV --out DATASET: every take, one line per failure, exit = failures."""
    from motions.bvh_dataset import import_bvh_folder, read_targets_csv
    from pointing_task.clusters import cluster_files

    if not args.targets or not args.out or args.target is not None or args.hand or args.dry_run:
        raise CommandError("import-bvh DIR needs --targets CSV and --out DATASET (and takes no --target, --hand "
                           "or --dry-run: the CSV gives each take's target and hand)")
    rows = read_targets_csv(args.targets)
    print(f"{args.file}: {len(rows)} takes listed in {args.targets}")
    result = import_bvh_folder(args.file, args.targets, args.out, test_fraction=args.test, seed=args.seed,
                               map_path=args.map, up=args.up, scale=args.scale,
                               progress=_progress("importing takes"), extra_files=cluster_files, rows=rows)
    for take, why in result.failed.items():
        print(f"failed: {take}: {why}", file=sys.stderr)
    if result.out is None:
        print(f"pointing: error: {result.error}", file=sys.stderr)
        return min(max(len(result.failed), 1), MAX_FAILED_EXIT)
    counts = {s: list(result.splits.values()).count(s) for s in ("train", "test")}
    print(f"wrote {result.out}: {len(result.imported)} takes ({counts['train']} train, {counts['test']} test), "
          f"{2 * len(result.imported)} clips with mirrors; {len(result.failed)} failed")
    _print_clusters(result.out)
    return min(len(result.failed), MAX_FAILED_EXIT)


def cmd_export_bvh(args: argparse.Namespace) -> None:
    from motions.bvh_export import clip_to_bvh, export_takes
    from motions.clip import atomic_write_bytes, load_clip
    from motions.dataset import load_dataset

    src = Path(args.src)
    if src.is_dir():
        ds = load_dataset(src)
        names = [r["file"] for r in ds.manifest["clips"]]
        originals = [(Path(n).stem, c) for n, c in zip(names, ds.clips) if not c.mirrored]
        if args.takes is not None:
            if args.takes < 1:
                raise CommandError(f"--takes must be at least 1, got {args.takes}")
            originals = originals[:args.takes]
        csv_path = export_takes(originals, args.out, progress=_progress("writing takes"))
        print(f"wrote {len(originals)} takes and {csv_path} (targets in file coordinates: cm, y up) to {args.out}")
        return
    if Path(args.out).suffix.lower() != ".bvh":
        raise CommandError(f"--out must end in .bvh for one clip, got {args.out}")
    atomic_write_bytes(Path(args.out), clip_to_bvh(load_clip(src)).encode())
    print(f"wrote {args.out}")


def cmd_figures(args: argparse.Namespace) -> None:
    from motions.dataset import load_dataset
    from motions.figures import dataset_figures

    if Path(args.out).suffix.lower() not in (".pdf", ".png", ".svg"):
        raise CommandError(f"--out must end in .pdf, .png or .svg, got {args.out}")
    dataset_figures(load_dataset(args.dir), args.out)
    print(f"wrote {args.out}")


def cmd_compare(args: argparse.Namespace) -> int:
    from motions.synth_dataset import COMPARE_RTOL, compare_datasets

    differences = compare_datasets(args.dir, args.other)
    for line in differences[:20]:
        print(line, file=sys.stderr)
    if differences:
        print(f"{args.dir} and {args.other} differ in {len(differences)} file(s)", file=sys.stderr)
        return 1
    print(f"{args.dir} and {args.other} hold the same dataset (numbers within {COMPARE_RTOL:g})")
    return 0


def cmd_validate(args: argparse.Namespace) -> None:
    from motions.dataset import load_dataset

    ds = load_dataset(args.dir)
    counts = {s: ds.splits.count(s) for s in ("train", "test")}
    print(json.dumps({"dir": str(args.dir), "clips": len(ds.clips), **counts,
                      "source": ds.manifest.get("source")}))


def cmd_tasks(args: argparse.Namespace) -> None:
    import numpy as np

    from pointing_task.clusters import ClusterError, load_clusters
    from pointing_task.registry import get_task, list_tasks

    clusters = load_clusters(args.dataset)
    rows = []
    for task_id in list_tasks():
        cfg = get_task(task_id).make_cfg()
        description = get_task(task_id).description
        try:
            idx = (np.arange(len(clusters.train_files)) if cfg.cluster is None
                   else clusters.partition(cfg.num_clusters).clip_indices(cfg.cluster))
        except ClusterError:  # IDs are registered from the shipped dataset's clusters
            idx = np.zeros(0, dtype=int)
            description += " (no such cluster in this dataset)"
        t = clusters.train_targets[idx] if len(idx) else np.full((1, 3), np.nan)
        rows.append({"task": task_id, "clips": int(len(idx)),
                     **{f"{a}_m": [round(float(t[:, i].min()), 2), round(float(t[:, i].max()), 2)]
                        for i, a in enumerate("xyz")},
                     "description": description})
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'task':26s} {'clips':>5s}  {'x range (m)':>13s}  {'y range (m)':>13s}  {'z range (m)':>13s}  description")
    for r in rows:
        rng = "  ".join(f"{r[a + '_m'][0]:6.2f}–{r[a + '_m'][1]:<6.2f}" for a in "xyz")
        print(f"{r['task']:26s} {r['clips']:5d}  {rng}  {r['description']}")
    print(f"targets of the training clips of {args.dataset}; each episode adds a uniform 20 cm cube offset")


def cmd_eval(args: argparse.Namespace) -> None:
    from pointing_task.evaluation.run import evaluate, print_progress
    from pointing_task.evaluation.systems import list_systems

    if args.grid_per_axis < 2 or args.referential_targets < 1 or args.observers < 1:
        raise CommandError("--grid-per-axis must be ≥ 2, --referential-targets and --observers ≥ 1")
    options = {}
    for item in args.policy_run:
        name, sep, run = item.partition("=")
        if not sep or name not in args.systems:
            raise CommandError(f"--policy-run {item!r}: expected SYSTEM=RUN_FOLDER for one of --systems")
        options[name] = {"run": run}
    unknown = [s for s in args.systems if s not in options and s not in list_systems()]
    if unknown:
        raise CommandError(f"unknown system(s) {', '.join(unknown)}; available: {', '.join(list_systems())}")
    metrics = evaluate(args.systems, args.out, dataset=args.dataset, grid_per_axis=args.grid_per_axis,
                       referential_targets=args.referential_targets, observers=args.observers, seed=args.seed,
                       system_options=options, progress=print_progress)
    for name, s in metrics["systems"].items():
        g, ref = s["grid"], s["referential"]
        print(f"{name}: grid mean r_pt {g['mean_r_pt']:.3f} ({g['mean_angle_deg']:.1f}° mean, "
              f"{g['median_angle_deg']:.1f}° median), Spearman r {s['kde_correlation']['spearman_r']:+.3f}, "
              f"referential across {ref['across/forearm']['mean']:.2f} / side-by-side "
              f"{ref['side_by_side/forearm']['mean']:.2f}, Fréchet {s['naturalness']['frechet_distance']:.3f}, "
              f"{g['seconds']:.1f} s for the grid")
    print(f"wrote {args.out}/metrics.json and the per-point CSVs ({metrics['dataset']['source']} data)")


def study_analysis(study: str | None, out: Path) -> Path | None:
    """A study given to ``main`` or ``report``: an analysis folder as it is, or a study database
    (SQLite), analysed into ``out`` (Wilcoxon + Holm, pointing_task.study.analysis)."""
    if study is None:
        return None
    path = Path(study)
    if path.is_dir():
        return path
    if not path.is_file():
        raise CommandError(f"--study {study}: no such study database or analysis folder")
    from pointing_task.study.analysis import analyze

    summary = analyze(path, out)
    print(f"analysed {path}: {summary['participants']} participants into {out}")
    return out


def cmd_report(args: argparse.Namespace) -> None:
    from pointing_task.evaluation.report import build_report

    if Path(args.out).suffix.lower() != ".pdf":
        raise CommandError(f"--out must end in .pdf, got {args.out}")
    study = study_analysis(args.study, Path(args.out).parent / f"{Path(args.out).stem}_study")
    build_report(args.dir, args.out, run=args.run, study=study)
    print(f"wrote {args.out}")


def cmd_render(args: argparse.Namespace) -> None:
    import numpy as np

    from pointing_task.config import validate_targets
    from pointing_task.evaluation.render import render_motion
    from pointing_task.evaluation.systems import list_systems, load_system

    if args.system not in list_systems():
        raise CommandError(f"unknown system {args.system!r}; available: {', '.join(list_systems())}")
    target = validate_targets(np.array([args.target]))[0]
    motion = load_system(args.system).generate(target[None])[0]
    path = render_motion(motion, target, args.out, fps=args.fps, width=args.width, height=args.height)
    print(f"wrote {path}: {args.system} pointing at {target.tolist()} with the {motion.hand} hand")


def cmd_point(args: argparse.Namespace) -> None:
    import io

    import numpy as np

    from motions.clip import atomic_write_bytes
    from motions.kinematics import full_body_qpos_names
    from pointing_task.config import validate_targets
    from pointing_task.evaluation.systems import list_systems, load_system

    if args.policy_run and args.system in ("gt_nn", "ik"):
        raise CommandError(f"--policy-run is for trained systems, not {args.system!r}")
    if not args.policy_run and args.system not in list_systems():
        raise CommandError(f"unknown system {args.system!r}; available: {', '.join(list_systems())}")
    for path, suffixes in ((args.out, (".npz",)), (args.video, (".mp4", ".gif"))):
        if path and Path(path).suffix.lower() not in suffixes:
            raise CommandError(f"{path}: must end in {' or '.join(suffixes)}")
        if path and Path(path).is_dir():
            raise CommandError(f"{path}: is a folder; give a file name")
    target = validate_targets(np.array([[args.x, args.y, args.z]], dtype=np.float64))[0]
    motion = load_system(args.system, **({"run": args.policy_run} if args.policy_run else {})).generate(target[None])[0]
    acc = motion.accuracy(target)
    if args.out:
        buf = io.BytesIO()
        arrays = {"keypoints": motion.keypoints.astype(np.float32), "keypoint_names": np.array(motion.keypoint_names),
                  "fps": np.array(motion.fps), "hand": np.array(motion.hand), "target": target,
                  "system": np.array(args.system), "r_pt": np.array(acc.r_pt), "angle_deg": np.array(acc.angle_deg),
                  "pointing_frame": np.array(acc.frame)}
        if motion.qpos is not None:
            arrays |= {"qpos": motion.qpos.astype(np.float32), "qpos_names": np.array(full_body_qpos_names())}
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(Path(args.out), buf.getvalue())
    if args.video:
        from pointing_task.evaluation.render import render_motion

        render_motion(motion, target, args.video)
    held = f"frame {acc.frame} ({acc.frame / motion.fps:.2f} s)" if acc.held else "no still frame"
    print(f"{args.system}: {motion.hand} hand at {target.tolist()}: r_pt {acc.r_pt:.3f}, {acc.angle_deg:.1f}° "
          f"off, {held}; {len(motion.keypoints)} frames at {motion.fps:g} fps"
          + "".join(f"; wrote {p}" for p in (args.out, args.video) if p))


def cmd_ship(args: argparse.Namespace) -> None:
    from experiments.train import ship_run

    for path in ship_run(args.run, args.out):
        print(f"shipped {path}")


def cmd_revalidate(args: argparse.Namespace) -> None:
    from experiments.revalidate import revalidate_run, revalidation_overrides

    overrides = revalidation_overrides(args.set)
    for folder, record in revalidate_run(args.run, overrides, progress=lambda line: print(line, flush=True)
                                         if args.verbose else None).items():
        best = next(r for r in record["candidates"] if r["iteration"] == record["kept_iteration"])
        before = record["candidates"][0]  # the previous policy.pt
        print(f"{folder}: kept iteration {record['previous_kept_iteration']} → {record['kept_iteration']} "
              f"(score {before['score']:.4f} → {best['score']:.4f}, r_pt {before['mean_r_pt']:.4f} → "
              f"{best['mean_r_pt']:.4f}; {len(record['candidates'])} candidates)", flush=True)


def cmd_main(args: argparse.Namespace) -> None:
    from experiments.config import load_experiment
    from experiments.kinds import experiment_path, train_or_load, train_pooled, with_init_sources
    from pointing_task.evaluation.report import build_report
    from pointing_task.evaluation.run import evaluate, print_progress

    if args.workers < 1 or args.seeds < 1:
        raise CommandError(f"--workers and --seeds must be at least 1, got {args.workers} and {args.seeds}")
    runs = {}
    exps = [load_experiment(experiment_path(given)) for given in args.experiments]  # names or YAML paths
    helpers: list[str] = []
    if args.train:  # what a variant starts from (init_from) trains first, into out; it is not evaluated
        exps, helpers = with_init_sources(exps, load_experiment)
    # --train with several workers: all experiments' AMP policies in one pool (no idle worker between them)
    pooled = set(train_pooled(exps, args.out, args.workers, args.seeds)) if args.train and args.workers > 1 else set()
    for exp in exps:
        if args.seeds > 1 and exp["model"] != "amp":
            print(f"{exp['name']}: one seed (--seeds applies to AMP experiments)", file=sys.stderr, flush=True)
        if exp["name"] in pooled:
            folder, trained = Path(args.out) / exp["name"], True
        else:
            folder, trained = train_or_load(exp, args.out, train=args.train, workers=args.workers, seeds=args.seeds)
        print(f"{exp['name']}: {'trained into' if trained else 'loaded'} {folder}"
              + (" (the start of a variant: not evaluated)" if exp["name"] in helpers else ""), flush=True)
        if exp["name"] not in helpers:
            runs[exp["name"]] = folder
    systems = ["gt_nn", "ik", *runs]
    out = Path(args.out)
    evaluate(systems, out / "eval", seed=args.seed, system_options={n: {"run": str(r)} for n, r in runs.items()},
             grid_per_axis=args.grid_per_axis, referential_targets=args.referential_targets,
             observers=args.observers, progress=print_progress)
    build_report(out / "eval", out / "report.pdf", study=study_analysis(args.study, out / "study"))
    print(f"wrote {out / 'eval'}/metrics.json and {out / 'report.pdf'}")


def cmd_train(args: argparse.Namespace) -> int | None:
    from experiments.config import load_experiment
    from experiments.kinds import experiment_kind

    exp = load_experiment(args.experiment, args.set)
    if not args.ray:  # on Ray the jobs' nodes need the GPU, not this one
        _check_device(args.device)
    if args.seeds != 1 or args.workers != 1 or args.ray:
        return _train_fanout(exp, args)
    for facts in experiment_kind(exp).train(exp, args.out, resume=args.resume, verbose=args.verbose, device=args.device):
        if "steps" in facts:  # MoGlow
            kept = facts["kept"]
            print(f"moglow: {facts['steps']} steps, {facts['seconds'] / 60:.1f} min; kept step {facts['best_step']}: "
                  f"validation score {kept['score']:.3f}, r_pt {kept['mean_r_pt']:.3f}, retracted "
                  f"{kept['retracted_fraction']:.2f}; {facts['parameters'] / 1e6:.2f} M parameters")
        else:
            print(f"{facts['task']}: {facts['iterations']} iterations, {facts['samples'] / 1e6:.2f} M samples, "
                  f"{facts['seconds'] / 60:.1f} min")
    print(f"run {Path(args.resume) if args.resume else Path(args.out) / exp['name']}")


def _check_device(device: str) -> None:
    """``--device cuda`` needs a CUDA build of torch and a GPU here (a Ray cluster's nodes: there)."""
    if device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise CommandError("--device cuda: torch sees no CUDA device here (torch.cuda.is_available() is False; "
                               f"torch {torch.__version__})")


def _train_fanout(exp: dict, args: argparse.Namespace) -> int:
    """train --seeds N --workers W [--ray ADDRESS]: every (policy × seed) as a job (experiments/fanout.py);
    exit status = the number of failed jobs."""
    from experiments.fanout import pending, plan_jobs, run_jobs, threads_per_worker

    if exp.get("model", "amp") != "amp":
        raise CommandError(f"--seeds/--workers/--ray fan out AMP experiments; {exp['name']} is {exp['model']}")
    out = Path(args.out)
    if args.resume:
        folder = Path(args.resume)
        if folder.name != exp["name"] or not folder.is_dir():
            raise CommandError(f"--resume with --seeds/--workers takes the experiment's run folder "
                               f"(.../{exp['name']}), got {folder}")
        out = folder.parent
    jobs = plan_jobs(exp, out, args.seeds)
    todo = pending(jobs, exp) if args.resume else jobs
    if not todo:
        raise CommandError(f"{out / exp['name']}: every job has trained the experiment's {exp['iterations']} "
                           f"iterations; --set iterations=N (the total) to train further")
    where = f"Ray ({args.ray})" if args.ray else f"{args.workers} local worker(s)"
    print(f"{exp['name']}: {len(todo)} job(s) of {len(jobs)} ({args.seeds} seed(s) × {len(jobs) // args.seeds} "
          f"polic{'y' if len(jobs) == args.seeds else 'ies'}) on {where}, "
          f"{threads_per_worker(args.workers)} thread(s) each", flush=True)
    results, failures = run_jobs(exp, todo, args.workers, ray_address=args.ray, resume=bool(args.resume),
                                 device=args.device)
    for name, error in failures.items():
        print(f"failed: {name}: {error.strip()}", file=sys.stderr)
    for name, facts in results.items():
        print(f"{name}: kept iteration {facts['kept_iteration']} of {facts['iterations']}, "
              f"{facts['seconds'] / 60:.1f} min")
    print(f"run {out / exp['name']}: {len(results)} job(s) done, {len(failures)} failed")
    return min(len(failures), MAX_FAILED_EXIT)


def _add_evaluation_size_args(p: argparse.ArgumentParser) -> None:
    """The evaluation's size options, shared by ``eval`` and ``main``."""
    from pointing_task.evaluation.defaults import GRID_PER_AXIS, OBSERVERS, REFERENTIAL_TARGETS

    p.add_argument("--grid-per-axis", type=int, default=GRID_PER_AXIS,
                   help=f"grid points per axis ({GRID_PER_AXIS} → {GRID_PER_AXIS ** 3} points)")
    p.add_argument("--referential-targets", type=int, default=REFERENTIAL_TARGETS)
    p.add_argument("--observers", type=int, default=OBSERVERS, help="simulated observers per condition")


def _add_run_commands(sub) -> None:
    """tasks, train, main, point, ship."""
    from motions.paths import DEFAULT_DATASET

    p = sub.add_parser("tasks", help="list the registered pointing tasks")
    p.add_argument("--dataset", default=str(DEFAULT_DATASET), help="dataset folder (default: the shipped one)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=cmd_tasks)

    p = sub.add_parser("train", help="train the AMP policies of an experiment YAML")
    p.add_argument("experiment", help="experiment YAML (experiments/*.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key, dotted (e.g. --set iterations=50 --set env.goal_gate=hold)")
    p.add_argument("--resume", help="a run folder (one task, or the experiment folder) to continue")
    p.add_argument("--verbose", action="store_true",
                   help="also show rsl-rl's model dumps and per-iteration tables (default: a progress bar)")
    p.add_argument("--out", default="runs", help="runs folder (default runs/)")
    p.add_argument("--seeds", type=int, default=1,
                   help="train each policy with N seeds (seed, seed+1, ...) into <out>/<name>/seed<k>/ (default 1)")
    p.add_argument("--workers", type=int, default=1,
                   help="jobs (policy × seed) at a time in local processes, cores/W threads each (default 1)")
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu",
                   help="where the learner (PPO and the discriminator) runs; the env stays on the CPU (default cpu)")
    p.add_argument("--ray", metavar="ADDRESS",
                   help="run the jobs on Ray: auto (a running cluster), local, or ray://HOST:PORT (docs/scaling.md)")
    p.set_defaults(func=cmd_train)

    from experiments.kinds import PAPER_EXPERIMENTS

    p = sub.add_parser("main", help="the main job: train-or-load every variant → evaluate → report PDF")
    p.add_argument("--experiments", nargs="+", default=list(PAPER_EXPERIMENTS),
                   help="experiment names (any experiments/<name>.yaml) or paths to YAML files "
                        "(default: the paper's five AMP variants and moglow)")
    p.add_argument("--train", action="store_true", help="train even where runs/ or shipped policies exist")
    p.add_argument("--workers", type=int, default=1,
                   help="policies trained side by side in local processes, cores/W threads each (default 1)")
    p.add_argument("--seeds", type=int, default=1,
                   help="AMP experiments: N seeds each (runs/<name>/seed<k>/), evaluated and reported over seeds")
    p.add_argument("--out", default="runs", help="runs folder: <name>/ policies, eval/, report.pdf")
    p.add_argument("--seed", type=int, default=0, help="evaluation seed")
    p.add_argument("--study", help="a perceptual-study database (SQLite) or analysis folder: the report judges "
                                   "naturalness by its MOS instead of the objective proxy")
    _add_evaluation_size_args(p)
    p.set_defaults(func=cmd_main)

    p = sub.add_parser("point", help="a gesture for one target: keypoints/qpos (.npz), optionally a video")
    for axis in "xyz":  # three positionals: argparse 3.11 cannot print help for a positional tuple metavar
        p.add_argument(axis, type=float, metavar=axis.upper(), help=f"target {axis}, world metres")
    p.add_argument("--system", default="amp_pfnn_8", help="system name (default amp_pfnn_8, the shipped policies)")
    p.add_argument("--out", help="write keypoints, qpos and the accuracy to this .npz")
    p.add_argument("--video", help="also render an .mp4 or .gif")
    p.add_argument("--policy-run", help="a `pointing train` experiment folder (default: runs/<system>, else shipped)")
    p.set_defaults(func=cmd_point)

    p = sub.add_parser("revalidate", help="choose a finished run's kept iterations again, under another "
                       "validation, from its saved checkpoints")
    p.add_argument("run", help="a task folder, an experiment's run folder or a multi-seed run (runs/<name>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="validation_region_fraction=F (share of targets from the dispatch region), "
                        "validation_targets=N")
    p.add_argument("--verbose", action="store_true", help="print every candidate's score")
    p.set_defaults(func=cmd_revalidate)

    p = sub.add_parser("ship", help="copy a run's inference files (config, train.json, policy.pt) to a folder")
    p.add_argument("run", help="experiment run folder (runs/<name>)")
    p.add_argument("--out", required=True, help="destination (experiments/policies/<name> to ship)")
    p.set_defaults(func=cmd_ship)


def _add_evaluation_commands(sub) -> None:
    """eval, report, render."""
    from motions.paths import DEFAULT_DATASET

    p = sub.add_parser("eval", help="evaluate systems: grid accuracy, KDE correlation, referential game, naturalness")
    p.add_argument("--systems", nargs="+", required=True, help="system names (e.g. gt_nn ik)")
    p.add_argument("--out", required=True, help="output folder (metrics.json and CSVs)")
    p.add_argument("--dataset", default=str(DEFAULT_DATASET), help="dataset folder (default: the shipped one)")
    _add_evaluation_size_args(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policy-run", action="append", default=[], metavar="SYSTEM=RUN",
                   help="run folder of a trained system (default runs/<system>), e.g. amp_base=runs/amp_base")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("report", help="build the evaluation PDF from an evaluation folder")
    p.add_argument("dir", help="folder written by `pointing eval`")
    p.add_argument("--out", required=True, help="output PDF")
    p.add_argument("--run", help="a training run folder (TensorBoard events) for training curves")
    p.add_argument("--study", help="a study database (SQLite) or a `pointing study analyze` folder: its tables, "
                                   "figures and the naturalness verdicts (MOS) are added")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("render", help="render a system's gesture at a target as a video")
    p.add_argument("system", help="system name (e.g. gt_nn, ik)")
    p.add_argument("--target", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"), help="world metres")
    p.add_argument("--out", required=True, help="output video (.mp4 or .gif)")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.set_defaults(func=cmd_render)


def _add_data_commands(data) -> None:
    """data synth, import-bvh, export-bvh, clusters, figures, compare, validate."""
    p = data.add_parser("synth", help="generate the synthetic pointing dataset")
    p.add_argument("--seed", type=int, default=0, help="random seed (0 gives the shipped dataset)")
    p.add_argument("--out", required=True, help="output dataset folder")
    p.set_defaults(func=cmd_synth)

    p = data.add_parser("import-bvh", help="retarget a BVH pointing take, or a folder of takes into a dataset")
    p.add_argument("file", help="a BVH file, or a folder of takes (with --targets and --out DATASET)")
    p.add_argument("--target", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="one file: the pointing target in the BVH file's coordinates and units")
    p.add_argument("--targets", help="a folder: CSV of file,x,y,z[,hand] per take (file coordinates and units)")
    p.add_argument("--test", type=float, default=0.2, help="a folder: share of takes held out for test (default 0.2)")
    p.add_argument("--seed", type=int, default=0, help="a folder: seed of the train/test split")
    p.add_argument("--hand", choices=("right", "left"), help="pointing hand (default: the wrist that moves most)")
    p.add_argument("--map", help="joint-map YAML (keypoint: BVH joint); default: told from names and hierarchy")
    p.add_argument("--up", choices=("y", "z", "auto"), default="auto",
                   help="the file's up axis (default auto: the axis along which the head is above the pelvis)")
    p.add_argument("--scale", type=float, help="file units → metres (default: from the skeleton height)")
    p.add_argument("--out", help="one file: output clip (.npz; default <file stem>.npz here); a folder: the dataset")
    p.add_argument("--dry-run", action="store_true", help="print the joints, up axis and units chosen, and stop")
    p.set_defaults(func=cmd_import_bvh)

    p = data.add_parser("export-bvh", help="write a clip, or a dataset's original clips, as BVH takes")
    p.add_argument("src", help="a clip (.npz) or a dataset folder")
    p.add_argument("--out", required=True, help="a .bvh file (one clip) or a folder (takes + targets.csv)")
    p.add_argument("--takes", type=int, help="a dataset: only its first N original clips")
    p.set_defaults(func=cmd_export_bvh)

    p = data.add_parser("clusters", help="(re)compute a dataset's target clusters (clusters.json)")
    p.add_argument("dir", help="dataset folder")
    p.set_defaults(func=cmd_clusters)

    p = data.add_parser("figures", help="accuracy/speed profiles and target scatter of a dataset")
    p.add_argument("dir", help="dataset folder")
    p.add_argument("--out", required=True, help="output figure (.pdf, .png or .svg)")
    p.set_defaults(func=cmd_figures)

    p = data.add_parser("compare", help="whether two dataset folders hold the same clips (numbers to 1e-9: "
                                        "the generator's last bits differ between CPUs)")
    p.add_argument("dir", help="a dataset folder")
    p.add_argument("other", help="the dataset folder to compare it with")
    p.set_defaults(func=cmd_compare)

    p = data.add_parser("validate", help="check every clip of a dataset folder against the format")
    p.add_argument("dir", help="dataset folder")
    p.set_defaults(func=cmd_validate)


def build_parser() -> argparse.ArgumentParser:
    from experiments.study_cli import add_study_parser

    parser = OneLineParser(prog="pointing", description="pointing-amp: pointing gestures with AMP")
    sub = parser.add_subparsers(dest="command", required=True)
    data = sub.add_parser("data", help="motion data: generate, import, inspect").add_subparsers(
        dest="data_command", required=True)
    _add_run_commands(sub)
    _add_evaluation_commands(sub)
    add_study_parser(sub)
    _add_data_commands(data)
    return parser


USER_ERRORS = ("motions.bvh:BVHError", "motions.clip:ClipFormatError", "pointing_task.clusters:ClusterError",
               "pointing_task.registry:TaskError", "pointing_task.config:TargetError",
               "pointing_task.evaluation.render:RenderError", "pointing_task.evaluation.report:ReportError",
               "pointing_task.study.analysis:StudyAnalysisError", "pointing_task.study.store:StudyStoreError",
               "pointing_task.study.stimuli:StimuliError")
"""Exceptions that are the user's input, not a bug (module:class). They are looked up only in modules
already imported (an exception of a module never imported cannot have been raised), so that the CLI
does not import them all to start: ``pointing --help`` stays fast."""


def is_user_error(error: BaseException) -> bool:
    """Whether ``error`` gets the one-line message and exit 2 (bad input), rather than a traceback."""
    if isinstance(error, (CommandError, ExperimentError, FileExistsError, FileNotFoundError, PermissionError,
                          NotADirectoryError, IsADirectoryError)):
        return True
    for spec in USER_ERRORS:
        module, name = spec.split(":")
        if module in sys.modules and isinstance(error, getattr(sys.modules[module], name)):
            return True
    return False


class OneLineParser(argparse.ArgumentParser):
    """Usage errors as one line, ``pointing: error: <command>: <message>``, exit 2 (usage on --help only)."""

    def error(self, message: str):
        command = self.prog.split(" ", 1)[1] + ": " if " " in self.prog else ""
        print(f"pointing: error: {command}{message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(EXIT_USAGE)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if "torch" in sys.modules or args.command in TORCH_COMMANDS:
        import torch

        torch.set_num_threads(1)  # 2-core machines: oversubscribed torch threads collapse throughput
    try:
        code = args.func(args)
    except KeyboardInterrupt:  # Ctrl-C: one line; outputs are written to temporary names, so nothing is half-done
        print("pointing: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:
        if not is_user_error(e):
            raise
        print(f"pointing: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    return code if isinstance(code, int) else 0


TORCH_COMMANDS = ("train", "main", "point", "eval", "render", "study")
"""Commands that run torch: its threads are set to 1 before they start."""


if __name__ == "__main__":
    sys.exit(main())
