"""``pointing report``: the evaluation PDF, built from an evaluation folder's files only.

Pages: summary (ours beside the paper's numbers), grid-accuracy box plots (the paper's figure),
train/test targets in 3-D, KDE and per-system accuracy flattened onto the x–z plane, the KDE
correlation table, the referential tables, dataset and system speed profiles, and training curves
when a run folder (TensorBoard events) is given.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.backends.backend_pdf import PdfPages  # noqa: E402

from pointing_task.evaluation import paper  # noqa: E402
from motions.clip import atomic_write_bytes  # noqa: E402
from pointing_task.evaluation.accuracy import RETRACTED_M  # noqa: E402
from pointing_task.evaluation.run import METRICS  # noqa: E402
from pointing_task.evaluation.seeds import SEPARATOR  # noqa: E402

A4 = (8.27, 11.69)


class ReportError(ValueError):
    """The folder is not a complete evaluation folder."""


def _drop_constant_columns(header: list[str], rows: list[list[str]]) -> tuple[list[str], list[list[str]]]:
    """Without the columns (but the first) whose value is the same in every row: they say nothing.
    Rows that are the same in every column (two systems trained alike) keep them all."""
    if len(rows) < 2:
        return header, rows
    keep = [0] + [j for j in range(1, len(header)) if len({r[j] for r in rows}) > 1]
    if len(keep) == 1:
        return header, rows
    return [header[j] for j in keep], [[r[j] for j in keep] for r in rows]


def _column_widths(header: list[str], rows: list[list[str]]) -> list[float]:
    """Each column's share of the table's width, from its widest text (header or cell) plus a margin,
    so that a long cell (a range such as "0.66–0.74 / 0.92–0.96") does not run into its neighbour; a cell
    of several lines counts its longest."""
    chars = [max(len(line) for c in [h, *(r[j] for r in rows)] for line in str(c).split("\n")) + 2
             for j, h in enumerate(header)]
    return [c / sum(chars) for c in chars]


def _table_page(pdf, title: str, header: list[str], rows: list[list[str]], note: str = "",
                drop_constant: bool = True, row_scale: float = 1.4) -> None:
    if drop_constant:
        header, rows = _drop_constant_columns(header, rows)
    fig = plt.figure(figsize=A4)
    fig.text(0.06, 0.95, title, fontsize=14, weight="bold")
    ax = fig.add_axes([0.04, 0.25, 0.92, 0.65])
    ax.axis("off")
    table = ax.table(cellText=rows, colLabels=header, loc="upper center", cellLoc="center",
                     colWidths=_column_widths(header, rows))
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1.0, row_scale)
    if note:
        fig.text(0.06, 0.2, note, fontsize=8, wrap=True, va="top")
    pdf.savefig(fig)
    plt.close(fig)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ReportError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise ReportError(f"{path}: expected a JSON object")
    return data


def _load(folder: Path) -> tuple[dict, dict]:
    if not (folder / METRICS).is_file():
        raise ReportError(f"{folder} is not an evaluation folder (no {METRICS}); run `pointing eval` first")
    metrics = _read_json(folder / METRICS)
    if not isinstance(metrics.get("systems"), dict):
        raise ReportError(f"{folder / METRICS}: no 'systems' table; not a metrics.json of `pointing eval`")
    grids = {}
    for name in metrics["systems"]:
        path = folder / f"grid_{name}.csv"
        if not path.is_file():
            raise ReportError(f"{path} is missing; the evaluation folder is incomplete")
        grids[name] = pd.read_csv(path)
    return metrics, grids


CURVES = "curves.csv"
"""Training curves of a shipped policy: TensorBoard scalars as a table (step, one column per tag)."""


SHORT_CURVES = 200
"""A table of at most this many steps is kept whole by :func:`read_curves`."""


def read_curves(folder: Path, every: int = 1) -> pd.DataFrame:
    """The scalars of a training folder (its TensorBoard events, or a shipped ``curves.csv``) as a
    table indexed by step; ``every`` keeps every n-th step (and the last, and every step of a scalar
    logged more rarely than that) of a table longer than :data:`SHORT_CURVES`."""
    folder = Path(folder)
    if (folder / CURVES).exists() and not any(folder.glob("events.out.tfevents.*")):
        table = pd.read_csv(folder / CURVES, index_col="step")
    else:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        acc = EventAccumulator(str(folder), size_guidance={"scalars": 0})
        acc.Reload()
        table = pd.DataFrame({tag: pd.Series({e.step: e.value for e in acc.Scalars(tag)})
                              for tag in acc.Tags()["scalars"]
                              if not tag.startswith("Perf/") and not tag.endswith("/time")})
        table.index.name = "step"
    if every > 1 and len(table) > SHORT_CURVES:
        keep = (np.arange(len(table)) % every == 0) | (np.arange(len(table)) == len(table) - 1)
        sparse = [c for c in table.columns if table[c].notna().sum() <= len(table) / every]
        if sparse:  # a scalar logged now and then (a validation every 50 iterations): every value of it stays
            keep |= table[sparse].notna().any(axis=1).to_numpy()
        table = table[keep]
    return table


def _training_curves(pdf, run: Path) -> None:
    """One page of a training folder's scalars (``--run``): every policy (one per cluster) is a line;
    panels whose values never change are left out."""
    folders = sorted({e.parent for e in run.rglob("events.out.tfevents.*")} | {c.parent for c in run.rglob(CURVES)})
    if not folders:
        raise ReportError(f"{run} has no training curves (TensorBoard events or {CURVES})")
    series = [(folder.name, read_curves(folder)) for folder in folders]
    tags = [t for t in series[0][1].columns if any(t in tab and tab[t].dropna().nunique() > 1 for _, tab in series)]
    tags = tags[:12] or list(series[0][1].columns)[:1]
    fig, axes = plt.subplots(4, 3, figsize=A4)
    for ax, tag in zip(axes.ravel(), tags):
        for name, table in series:
            if tag in table:
                col = table[tag].dropna()
                ax.plot(col.index, col.values, lw=0.8, label=name)
        ax.set_title(tag, fontsize=8)
        ax.set_xlabel("iteration", fontsize=7)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(tags):]:
        ax.axis("off")
    if len(series) > 1:
        axes.ravel()[0].legend(fontsize=6)
    fig.suptitle(f"Training curves: {run.name} ({len(series)} polic{'y' if len(series) == 1 else 'ies'})")
    fig.tight_layout()
    pdf.savefig(fig)
    plt.close(fig)


CURVE_PANELS = (  # (title, tags, y label): the panels of a system's training page, those it has
    ("validation gestures", ("Validation/mean_r_pt", "Validation/score"), "r_pt / score"),
    ("retracted at the end", ("Validation/retracted_fraction",), "fraction"),
    ("discriminator accuracy", ("Loss/amp_acc_policy", "Loss/amp_acc_expert"), "accuracy"),
    ("rewards per step", ("/amp/task_reward", "/amp/style_reward"), "reward"),
    ("pointing angle in training", ("/env/pointing_angle_deg",), "degrees"),
    ("likelihood (MoGlow)", ("Validation/train_nll_bits", "Validation/test_nll_bits"), "bits / frame"),
)


def _system_runs(metrics: dict) -> dict[str, Path]:
    """{system: its training run folder} for the evaluated systems whose run is on disk."""
    runs = {}
    for name, s in metrics["systems"].items():
        run = (s.get("about") or {}).get("run")
        if run and Path(run).is_dir():
            runs[name] = Path(run)
    return runs


def _system_training_page(pdf, name: str, run: Path, facts: dict) -> None:
    """A trained system's curves against samples (bottom axis) and minutes (top axis), one line per
    policy; only the panels the run logged, and that change."""
    folders = sorted({e.parent for e in run.rglob("events.out.tfevents.*")} | {c.parent for c in run.rglob(CURVES)})
    series = [(f.name if f != run else name, read_curves(f), facts.get(f.name if f != run else "moglow", {}))
              for f in folders]
    panels = [(title, [t for t in tags if any(t in tab and tab[t].dropna().nunique() > 1 for _, tab, _ in series)],
               ylabel) for title, tags, ylabel in CURVE_PANELS]
    panels = [p for p in panels if p[1]]
    if not panels:
        return
    fig, axes = plt.subplots(3, 2, figsize=A4)
    for ax, (title, tags, ylabel) in zip(axes.ravel(), panels):
        minutes = []
        for label, table, train in series:
            steps = train.get("iterations") or train.get("steps") or (table.index.max() + 1)
            per_step = train.get("samples", steps) / max(steps, 1)
            minutes.append(train.get("seconds", 0.0) / 60 / max(steps, 1))
            for tag, style in zip(tags, ("-", "--")):
                if tag in table:
                    col = table[tag].dropna()
                    ax.plot(col.index * per_step / 1e6, col.values, style, lw=0.9,
                            label=f"{label}: {tag.rsplit('/', 1)[-1]}" if len(series) <= 3 else None)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("samples (millions; MoGlow: windows)", fontsize=7.5)
        ax.set_ylabel(ylabel, fontsize=7.5)
        ax.tick_params(labelsize=7)
        if len(series) <= 3:
            ax.legend(fontsize=6)
        rate = float(np.mean(minutes)) if minutes else 0.0
        if rate > 0:
            top = ax.secondary_xaxis("top", functions=(lambda x, r=rate, p=per_step: x * 1e6 / p * r,
                                                       lambda m, r=rate, p=per_step: m / r * p / 1e6))
            top.set_xlabel("minutes (mean over policies)", fontsize=7)
            top.tick_params(labelsize=6.5)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    n = len(series)
    fig.suptitle(f"Training: {name} ({n} polic{'y' if n == 1 else 'ies'}"
                 f"{'; one line per cluster' if n > 3 else ''}, dashed: the second quantity)", fontsize=11)
    fig.tight_layout()
    pdf.savefig(fig)
    plt.close(fig)


def _study_summary(folder: Path) -> dict:
    """The summary.json of a ``pointing study analyze`` folder."""
    from pointing_task.study.analysis import SUMMARY

    if not (folder / SUMMARY).is_file():
        raise ReportError(f"{folder} is not a study analysis folder (no {SUMMARY}); run `pointing study analyze`")
    return _read_json(folder / SUMMARY)


def _study_pages(pdf, folder: Path) -> None:
    """The perceptual study's tables and figures (a ``pointing study analyze`` folder)."""
    path = folder / "summary.json"
    if not path.is_file():
        raise ReportError(f"{folder} is not a study analysis folder (no summary.json); run `pointing study analyze`")
    summary = _read_json(path)
    def paper_cell(table: dict, name: str, percent: bool) -> str:
        return "–" if name not in table else (f"{100 * table[name]:.1f} %" if percent else f"{table[name]:.2f}")

    rows = [[name, str(s["participants"]), f"{s['accuracy_mean']:.2f} ± {s['accuracy_sd']:.2f}",
             paper_cell(paper.REFERENTIAL_OVERALL, name, True),
             f"{s['naturalness_mean']:.2f} ± {s['naturalness_sd']:.2f}", paper_cell(paper.NATURALNESS_MOS, name, False)]
            for name, s in summary["systems"].items()]
    _table_page(pdf, f"Perceptual study: {summary['participants']} participants, {summary['answers']} answers",
                ["system", "participants", "referential accuracy", "paper (VR, 39)", "naturalness MOS", "paper MOS"],
                rows, f"Means ± sd over participants' means; the paper's VR study (39 participants) beside them. "
                f"Database: {summary['db']}. Check who the participants were: "
                "`pointing study simulate` fills a database with SIMULATED participants (user agent "
                "'simulated participant'), whose answers are not human data.")
    rows = [[t["measure"], t["a"], t["b"], str(t["n"]), f"{t['p']:.2g}", f"{t['p_holm']:.2g}",
             "yes" if t["significant"] else "no"] for t in summary["tests"]]
    rows += [["across vs side", v["system"], "", str(v["n"]), f"{v['p']:.2g}", f"{v['p_holm']:.2g}",
              "yes" if v["significant"] else "no"] for v in summary["views"]]
    _table_page(pdf, f"Wilcoxon signed-rank tests, Holm–Bonferroni, α = {summary['alpha']}",
                ["measure", "a", "b", "n", "p", "p (Holm)", "significant"], rows,
                "Paired by participant; Holm within each measure's pairs and over the systems for the views.")
    for name in ("study_results.png", "study_views.png"):
        if (folder / name).is_file():
            fig, ax = plt.subplots(figsize=(8.27, 5.5))
            ax.imshow(plt.imread(folder / name))
            ax.axis("off")
            pdf.savefig(fig)
            plt.close(fig)


XZ_CELLS = 9
"""Cells per axis of the x–z maps: the spherical grid's points fill every cell at 9 (≥ 2 each at 10 per
axis; 12 leaves empty rows)."""


def _xz_means(frame: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mean of ``column`` over y in each x–z cell (NaN where a cell is empty), and the cell edges."""
    bins = [np.linspace(frame.x.min(), frame.x.max(), XZ_CELLS + 1),
            np.linspace(frame.z.min(), frame.z.max(), XZ_CELLS + 1)]
    total, xe, ze = np.histogram2d(frame.x, frame.z, bins=bins, weights=frame[column])
    count, _, _ = np.histogram2d(frame.x, frame.z, bins=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        return total / count, xe, ze


def _training_cells(facts: list[dict]) -> list[str]:
    """Iterations (MoGlow: steps), kept iterations and samples of a system's train.json facts."""
    moglow = all("steps" in f for f in facts)
    total = sum(f.get("steps" if moglow else "iterations", 0) for f in facts)
    kept = [f.get("best_step" if moglow else "kept_iteration") for f in facts]
    kept = [k for k in kept if k is not None]
    if not kept:
        kept_cell = "–"
    elif len(kept) <= 3:
        kept_cell = "/".join(str(k) for k in kept)
    else:
        kept_cell = f"{min(kept)}–{max(kept)}"
    samples = sum(f.get("samples", 0) for f in facts)
    samples_cell = f"{samples / 1e3:.0f} k windows" if moglow else f"{samples / 1e6:.1f} M"
    return [str(total), kept_cell, samples_cell, _discriminator_cell(facts)]


def _discriminator_cell(facts: list[dict]) -> str:
    """The discriminator's accuracy on policy / expert pairs at the kept iterations (a range over
    policies); "–" for MoGlow and for policies trained before train.json recorded it."""
    kept = [f.get("kept", {}) for f in facts]
    if not kept or not all("amp_acc_policy" in k for k in kept):
        return "–"

    def span(key: str) -> str:
        values = [k[key] for k in kept]
        lo, hi = min(values), max(values)
        return f"{lo:.2f}" if hi - lo < 0.005 else f"{lo:.2f}–{hi:.2f}"

    return f"{span('amp_acc_policy')} / {span('amp_acc_expert')}"


def _motion_quality_table(metrics: dict, systems: list[str]) -> tuple | None:
    """The motion-quality table (heading, header, rows, note): each measure over the grid's gestures,
    beside GT-NN's and the clips'."""
    clips = metrics.get("clips_motion_quality")
    quality = {n: metrics["systems"][n].get("motion_quality") for n in systems}
    if clips is None or not all(quality.values()):
        return None  # an evaluation folder from before these measures existed
    gt = quality.get("gt_nn")

    def ratio(name: str, measure: str, stat: str) -> str:
        value = quality[name][measure][stat]
        if gt is None or gt[measure][stat] <= 0:
            return "–"
        return f"{value / gt[measure][stat]:.1f}×"

    rows = [["clips (train)", f"{clips['wrist_accel_rms_mps2']['median']:.1f}", "", _kick(clips, clips),
             f"{clips['peak_wrist_speed_mps']['p95']:.2f} (max {clips['peak_wrist_speed_mps']['max']:.2f})", "",
             f"{clips['free_arm_excursion_m']['p95'] * 100:.1f}", f"{clips['high_frequency_power']['mean']:.1%}",
             _onset(clips), _hold(clips), _rest_gap(clips)]]
    for name in systems:
        q = quality[name]
        rows.append([name, f"{q['wrist_accel_rms_mps2']['median']:.1f}", ratio(name, "wrist_accel_rms_mps2", "median"),
                     _kick(q, clips), f"{q['peak_wrist_speed_mps']['p95']:.2f}",
                     f"{q['peak_wrist_speed_mps']['p95'] / clips['peak_wrist_speed_mps']['max']:.2f}×",
                     f"{q['free_arm_excursion_m']['p95'] * 100:.1f}", f"{q['high_frequency_power']['mean']:.1%}",
                     _onset(q), _hold(q), _rest_gap(q)])
    return ("Motion quality over the grid's gestures (chatter, jerk, free arm)",
            ["system", "accel RMS", "× GT-NN", "peak accel p95", "peak speed p95", "× clips max", "free arm p95",
             "> 5 Hz", "onset", "hold speed", "rest gap"],
            rows,
                "Every gesture resampled to 30 fps. accel RMS: the pointing wrist's second differences, median "
                "over gestures (m/s²). peak speed: its largest forward-difference speed, 95th percentile over "
                "gestures (m/s), against the fastest training clip. free arm: the non-pointing wrist's largest "
                "distance from where it started, 95th percentile (cm). > 5 Hz: the mean share of the pointing "
                "wrist's velocity power above 5 Hz (chatter at the 30 Hz control rate sits at 15 Hz). onset: "
                "the median time until the pointing wrist is 5 cm from where it started (s; the clips wait "
                "through a lead-in, an arm that sets off at once shows here). hold speed: the pointing wrist's "
                "median speed over the frames within 5 cm of its farthest reach, median over gestures (m/s; the "
                "clips hold at ~0.02, an arm drifting back through the hold with the forearm on the target "
                "shows here). rest gap: how far from where it "
                "started the pointing wrist ends, median / 95th percentile (cm; a gesture counts as retracted "
                "under 10 cm, the clips end within 0.6 cm). peak accel: the pointing wrist's largest second "
                "difference, 95th percentile over gestures (m/s²; the clips' row: theirs, with their largest), "
                "× the clips' largest: a wrist kicked from rest within one control step shows here, where "
                "the median accel RMS spreads it over the gesture.")


def _kick(quality: dict, clips: dict) -> str:
    """The p95 peak acceleration (m/s²) of a motion-quality summary against the clips' largest, or "–"
    for one from before the measure existed."""
    kick, top = quality.get("peak_wrist_accel_mps2"), clips.get("peak_wrist_accel_mps2")
    if kick is None or top is None:
        return "–"
    if quality is clips:
        return f"{kick['p95']:.1f} (max {top['max']:.1f})"
    return f"{kick['p95']:.1f} ({kick['p95'] / top['max']:.1f}×)"


def _hold(quality: dict) -> str:
    """The median hold speed (m/s) of a motion-quality summary, or "–" for one from before it existed."""
    hold = quality.get("hold_speed_mps")
    return "–" if hold is None else f"{hold['median']:.2f}"


def _rest_gap(quality: dict) -> str:
    """The median / p95 rest gap (cm) of a motion-quality summary, or "–" for one from before it existed."""
    gap = quality.get("rest_gap_m")
    return "–" if gap is None else f"{gap['median'] * 100:.1f} / {gap['p95'] * 100:.1f}"


def _onset(quality: dict) -> str:
    """The median raise onset of a motion-quality summary, or "–" for one from before it existed."""
    onset = quality.get("raise_onset_s")
    return "–" if onset is None else f"{onset['median']:.2f} s"


def _fraction(value: float | None) -> str:
    """A fraction for a table cell; "–" where an older metrics file lacks it."""
    return "–" if value is None else f"{value:.2f}"


GLOSSARY = (
    ("r_pt", "the paper's pointing accuracy (e^θ̂ − 1)/e with θ̂ = 1 − ∠(wrist→target, elbow→wrist)/π; 0 when "
             "pointing straight away, (e − 1)/e = 0.632 when exact. A gesture's r_pt is its best over the frames "
             "where the wrist stays below 0.5 m/s for 0.15 s (forward differences at the motion's own rate, so "
             "a frame-to-frame zig-zag is motion); a gesture that never holds still scores 0."),
    ("angle", "∠(wrist→target, elbow→wrist) at that frame, in degrees; the table shows the mean over grid "
              "points (metrics.json also holds the median)."),
    ("back", f"retracted: the pointing wrist ends within {RETRACTED_M * 100:.0f} cm of where it started, as "
             "in every clip."),
    ("Spearman", "rank correlation between the KDE density of the training targets (scipy gaussian_kde, "
                 "Scott's rule) at each grid point and that point's r_pt."),
    ("ref. across / side", "the simulated referential game: the share of trials (target + 2 distractors "
                           "20–40 cm away) in which an observer picks the target from the forearm ray at the "
                           "pointing frame. The observer stands across from the character or beside its "
                           "pointing shoulder and sees the ray with Gaussian noise (0.5° in the image plane, "
                           "1.5° along the line of sight); an exact pointer is read right in 96–98 %."),
    ("Fréchet", "distance between Gaussians fitted to the statistics (mean, sd) of 0.5-s windows of the "
                "upper-body keypoints and their velocities, a system's gestures for the test targets against "
                "the held-out test clips; 0 is identical, lower is closer."),
    ("speed r", "Pearson r between a system's mean time-normalised pointing-wrist speed profile and the "
                "test clips'."),
    ("motion measures", "per gesture at 30 fps: the pointing wrist's acceleration RMS (second differences), "
                        "its peak speed (forward differences), the free wrist's largest distance from its start, "
                        "the share of wrist-velocity power above 5 Hz (chatter at the 30 Hz control rate "
                        "is a 15 Hz zig-zag), the raise's onset (until the wrist is 5 cm from its start), "
                        "the rest gap (how far from its start the wrist ends), the peak acceleration (the "
                        "largest second difference) and the hold speed (the median speed within 5 cm of "
                        "the wrist's farthest reach)."),
    ("95 % CI", "bootstrap percentile interval (2000 resamples, seeded) over grid points, referential trials "
                "or gestures; for the Fréchet distance the jackknife over gestures (the distance ± t · its "
                "leave-one-out standard error: a bootstrap's repeated gestures bias it upward); for Spearman r, "
                "Fisher's z."),
)
"""(term, definition) of every measure in the report."""


def _summary_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """Every system's headline numbers (constant columns dropped), and the glossary of the measures."""
    import textwrap

    paper_values = metrics["paper"]
    ds = metrics["dataset"]
    rows = []
    for name in systems:
        s = metrics["systems"][name]
        ref = s["referential"]
        ci = s["grid"].get("ci95", {}).get("mean_r_pt")
        rows.append([name, f"{s['grid']['mean_r_pt']:.3f}" + (f" [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else ""),
                     f"{s['grid']['mean_angle_deg']:.1f}", f"{s['grid']['held_fraction']:.2f}",
                     _fraction(s["grid"].get("retracted_fraction")), f"{s['kde_correlation']['spearman_r']:+.3f}",
                     f"{ref['across/forearm']['mean']:.2f}", f"{ref['side_by_side/forearm']['mean']:.2f}",
                     f"{s['naturalness']['frechet_distance']:.3f}", f"{s['naturalness']['speed_profile_r']:.2f}"])
    header, rows = _drop_constant_columns(["system", "grid r_pt [95 % CI]", "mean angle °", "held", "back",
                                           "Spearman", "ref. across", "ref. side", "Fréchet", "speed r"], rows)
    fig = plt.figure(figsize=A4)
    fig.text(0.04, 0.965, "Systems at a glance", fontsize=14, weight="bold")
    height = 0.026 * (len(rows) + 1)
    ax = fig.add_axes([0.03, 0.935 - height, 0.94, height])
    ax.axis("off")
    table = ax.table(cellText=rows, colLabels=header, loc="upper center", cellLoc="center",
                     colWidths=_column_widths(header, rows), bbox=[0, 0, 1, 1])
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    y = 0.935 - height - 0.02
    note = (f"Data: {ds['source']} ({ds['num_train']} training, {ds['num_test']} test clips). {ds['note']} "
            f"Grid: {metrics['grid']['points']} points; KDE bandwidth (m) "
            + ", ".join(f"{k} {v:.3f}" for k, v in metrics["kde_bandwidth_m"].items())
            + " (paper: lateral {:.2f}, height {:.2f}, depth {:.2f}). ".format(*paper_values["kde_bandwidth_m"])
            + f"Referential: {metrics['referential']['targets']} targets × {metrics['referential']['observers']} "
            "simulated observers per position. A column that is the same for every system is left out.")
    lines = textwrap.wrap(note, 130)
    fig.text(0.04, y, "\n".join(lines), fontsize=8, va="top", linespacing=1.2)
    y -= 0.0125 * len(lines) + 0.03
    fig.text(0.04, y, "Glossary", fontsize=12, weight="bold")
    y -= 0.022
    for term, text in GLOSSARY:
        fig.text(0.04, y, term, fontsize=8.5, weight="bold", va="top")
        lines = textwrap.wrap(text, 105)
        fig.text(0.22, y, "\n".join(lines), fontsize=8.5, va="top", linespacing=1.2)
        y -= 0.0133 * len(lines) + 0.009
    pdf.savefig(fig)
    plt.close(fig)


def _training_table(metrics: dict, systems: list[str]) -> tuple | None:
    """How each trained system was made (heading, header, rows, note): iterations, kept iterations,
    samples, discriminator, time."""
    rows = []
    for name in systems:
        about = metrics["systems"][name].get("about", {})
        pol = about.get("policies")
        if pol:
            per_seed = about.get("seed_policies") or [pol]  # a multi-seed system: every seed's policies
            facts = [f for seed in per_seed for f in seed.values() if "mirror_of" not in f]  # a twin was not trained
            twins = sum("mirror_of" in f for f in pol.values())
            commits = sorted({str(f.get("commit", "?"))[:8] for f in facts})
            count = f"{len(pol)}" + (f" ({twins} mirrored)" if twins else "")
            rows.append([name, count + (f" × {len(per_seed)} seeds" if len(per_seed) > 1 else ""), *_training_cells(facts),
                         f"{sum(f.get('seconds', 0) for f in facts) / 60:.0f}",
                         commits[0] + (f" (+{len(commits) - 1})" if len(commits) > 1 else "")])
    if not rows:
        return None
    return ("Trained systems (how each was made)",
            ["system", "policies", "iterations", "kept", "samples", "D acc pol / exp", "train min", "commit"], rows,
                    "Sums over the policies of each system (one per target cluster for the per-cluster variants; "
                    "\"mirrored\": clusters that use their mirror cluster's policy, mirror_clusters, counted once; "
                    "\"× N seeds\": every seed's policies). "
                    "kept: the iteration (MoGlow: step) each policy keeps, its best validation (a range over "
                    "more than three policies). samples: env steps (AMP) or 6 s training windows drawn (MoGlow). "
                    "D acc: the discriminator's accuracy on policy / expert pairs around the kept iteration "
                    "(healthy: well below 1; a saturated one gives a flat style reward). "
                    "Wall-clock on the machine that trained them; commit: the first of the commits recorded (+ how many "
                    "more); see train.json beside each policy.")


def _training_and_motion_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """The trained systems' facts and every system's motion quality, on one page."""
    tables = [t for t in (_training_table(metrics, systems), _motion_quality_table(metrics, systems)) if t]
    if tables:
        _tables_page(pdf, "How the systems were made, and how they move", tables)


def _accuracy_box_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """The distribution of r_pt over the grid per system, the paper's means as stars."""
    paper = metrics["paper"]
    fig, ax = plt.subplots(figsize=(8.27, 5.5))
    ax.boxplot([grids[n]["r_pt"] for n in systems], tick_labels=systems, showfliers=True)
    ax.tick_params(axis="x", labelrotation=25)
    starred = False
    for i, n in enumerate(systems, start=1):
        if n in paper["grid_mean_accuracy"]:
            ax.plot(i, paper["grid_mean_accuracy"][n], "r*", ms=12, label=None if starred else "paper's mean")
            starred = True
        ax.plot(i, grids[n]["r_pt"].mean(), "D", color="tab:blue", ms=5, label="our mean" if i == 1 else None)
    ax.axhline((np.e - 1) / np.e, color="grey", ls=":", lw=1, label="maximum (e − 1)/e = 0.632")
    ax.legend(fontsize=8, loc="lower left")
    ax.set_ylabel("pointing accuracy r_pt (unitless)")
    ax.set_title(f"Accuracy over the {metrics['grid']['points']}-point grid (boxes: quartiles; whiskers 1.5 IQR; "
                 "circles: outliers)", fontsize=10)
    fig.tight_layout()
    pdf.savefig(fig)
    plt.close(fig)


def _targets_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """The training and test targets among the grid points, in 3-D."""
    train = pd.read_csv(folder / "train_targets.csv")
    test = pd.read_csv(folder / "test_targets.csv")
    fig = plt.figure(figsize=(8.27, 7))
    ax = fig.add_subplot(projection="3d")
    g = grids[systems[0]]
    ax.scatter(g.x, g.y, g.z, s=1, c="lightgrey", label="grid")
    ax.scatter(train.x, train.y, train.z, c="tab:blue", s=12, label="train targets")
    ax.scatter(test.x, test.y, test.z, c="tab:red", s=16, label="test targets")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend()
    ax.set_title("Targets: training (blue), test (red), grid (grey)")
    pdf.savefig(fig)
    plt.close(fig)


def _density_maps_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """KDE density and each system's r_pt over the grid, averaged over y, on one colour scale."""
    g = grids[systems[0]]
    panels = [("KDE density of the training targets", "density", g)] + [(f"{n}: r_pt", "r_pt", grids[n])
                                                                       for n in systems]
    cols = 3
    rows = int(np.ceil(len(panels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(8.27, min(11.69, 2.9 * rows + 0.8)), squeeze=False)
    means = [_xz_means(frame, column) for _, column, frame in panels]
    r_low = min(np.nanmin(m[0]) for m in means[1:])  # one colour scale for every system's accuracy
    for ax, (label, column, _), (mean, xe, ze) in zip(axes.ravel(), panels, means):
        scale = {} if column == "density" else {"vmin": r_low, "vmax": (np.e - 1) / np.e}
        im = ax.imshow(mean.T, origin="lower", aspect="equal", cmap="viridis" if column == "density" else "coolwarm",
                       extent=[xe[0], xe[-1], ze[0], ze[-1]], **scale)
        bar = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        bar.ax.tick_params(labelsize=7)
        bar.set_label("density (1/m³)" if column == "density" else "mean r_pt", fontsize=7)
        ax.set_title(label, fontsize=8.5)
        ax.set_xlabel("x, forward (m)", fontsize=7.5)
        ax.set_ylabel("z, height (m)", fontsize=7.5)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    fig.suptitle("Where each system points well: grid points averaged over y (lateral), one colour scale for r_pt",
                 fontsize=10)
    fig.tight_layout()
    pdf.savefig(fig)
    plt.close(fig)


def _tables_page(pdf, title: str, tables: list[tuple[str, list[str], list[list[str]], str]]) -> None:
    """Several tables on one A4 page, each (heading, header, rows, note), stacked from the top (8 pt)."""
    import textwrap

    fig = plt.figure(figsize=A4)
    fig.text(0.04, 0.965, title, fontsize=13, weight="bold")
    y = 0.93
    for heading, header, rows, note in tables:
        header, rows = _drop_constant_columns(header, rows)
        fig.text(0.04, y, heading, fontsize=10, weight="bold")
        height = 0.021 * (len(rows) + 1)
        ax = fig.add_axes([0.04, y - 0.012 - height, 0.92, height])
        ax.axis("off")
        widths = _column_widths(header, rows)
        table = ax.table(cellText=rows, colLabels=header, loc="upper center", cellLoc="center", colWidths=widths,
                         bbox=[0, 0, 1, 1])
        table.auto_set_font_size(False)
        table.set_fontsize(8)
        y -= 0.012 + height + 0.012
        lines = textwrap.wrap(note, 135)
        fig.text(0.04, y, "\n".join(lines), fontsize=7.5, va="top", linespacing=1.2)
        y -= 0.0118 * len(lines) + 0.03
    pdf.savefig(fig)
    plt.close(fig)


def _correlation_and_referential_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """The Spearman correlation of accuracy with training-target density, and the referential game's
    accuracy per system and ray, each beside the paper's."""
    paper_values = metrics["paper"]
    spearman = []
    for name in systems:
        c = metrics["systems"][name]["kde_correlation"]
        p = paper_values["spearman_kde"].get(name)
        ci = c.get("ci95")
        spearman.append([name, f"{c['spearman_r']:+.3f}" + (f" [{ci[0]:+.2f}, {ci[1]:+.2f}]" if ci else ""),
                         f"{c['p_value']:.2g}", str(c["n"]), f"{p[0]:+.3f}" if p else "–", p[1] if p else "–"])
    for name, p in paper_values["spearman_kde"].items():
        if name not in systems:
            spearman.append([f"{name} (paper only)", "–", "–", "–", f"{p[0]:+.3f}", p[1]])
    referential = []
    for name in systems:
        ref = metrics["systems"][name]["referential"]
        vr = paper_values["referential_vr"].get(name)
        for ray in metrics["referential"]["rays"]:
            a, b = ref[f"across/{ray}"], ref[f"side_by_side/{ray}"]

            def cell(v):
                ci = v.get("ci95")
                return f"{v['mean']:.2f}" + (f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else f" ± {v['sd']:.2f}")

            paper_cells = ([f"{vr[0][0]:.2f} ± {vr[0][1]:.2f}", f"{vr[1][0]:.2f} ± {vr[1][1]:.2f}"]
                           if vr and ray == "forearm" else ["", ""])
            referential.append([name, ray, cell(a), cell(b), *paper_cells])
    ref = metrics["referential"]
    _tables_page(pdf, "Density against accuracy, and the referential game", [
        ("Correlation of accuracy with training-target density (Spearman)",
         ["system", "Spearman r [95 % CI]", "p", "n", "paper r", "paper p"], spearman,
         "scipy gaussian_kde (Scott's rule) on the training targets, evaluated at the grid points; Spearman rank "
         "correlation with each point's r_pt; interval by Fisher's z. The paper finds that only MoGlow's accuracy "
         "follows the density (page 1 says whether that holds here)."),
        ("Referential game: accuracy [95 % CI over trials]",
         ["system", "ray", "across", "side-by-side", "paper VR across", "paper VR side"], referential,
         f"{ref['targets']} trials per position (target + 2 distractors 20–40 cm away) × {ref['observers']} simulated "
         "observers. An observer sees the ray at the pointing frame with Gaussian noise (0.5° in the image plane, "
         "1.5° along the line of sight) and picks the ball closest to it; chance is 1/3. forearm: elbow → wrist "
         "(what r_pt measures); eye_finger: eyes → index tip. The paper's columns (mean ± sd) are its 39 VR "
         "participants, human observers: one row per system."),
    ])


def _speed_profile_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """The clips' accuracy and speed over the gesture, and each system's mean wrist speed."""
    prof = pd.read_csv(folder / "profiles.csv")
    dprof = pd.read_csv(folder / "dataset_profiles.csv")
    fig, axes = plt.subplots(2, 1, figsize=A4)
    u = np.linspace(0, 1, len(dprof))
    for col in [c for c in dprof.columns if c.startswith("accuracy_")]:
        axes[0].plot(u, dprof[col], label=col.split("_", 1)[1])
    axes[0].set_title("Training clips: accuracy and wrist speed over the gesture (each normalised to its peak)")
    for col in [c for c in dprof.columns if c.startswith("speed_")]:
        axes[0].plot(u, dprof[col] / dprof[col].max(), ls="--", label=f"wrist speed, {col.split('_', 1)[1]} hand")
    for line in axes[0].get_lines()[:len([c for c in dprof.columns if c.startswith("accuracy_")])]:
        line.set_label(f"r_pt, {line.get_label()} hand")
    axes[0].set_xlabel("normalised time (gesture start → end)")
    axes[0].set_ylabel("fraction of the clip's peak")
    axes[0].legend(fontsize=7)
    v = np.linspace(0, 1, len(prof))
    shown = [c for c in prof.columns if SEPARATOR not in c]  # a multi-seed system: its mean, not each seed
    colours = plt.get_cmap("tab10")  # past ten lines the colours come round again, dashed
    for k, col in enumerate(shown):
        q = metrics["systems"].get(col, {}).get("motion_quality")
        label = col if q is None else (f"{col}: peak p95 {q['peak_wrist_speed_mps']['p95']:.1f} m/s, accel "
                                       f"{q['wrist_accel_rms_mps2']['median']:.1f} m/s², >5 Hz "
                                       f"{q['high_frequency_power']['mean']:.0%}"
                                       + ("" if "raise_onset_s" not in q else f", onset {_onset(q)}"))
        axes[1].plot(v, prof[col], lw=2.5 if col == "gt" else 1.2, label=label, color=colours(k % 10),
                     ls="-" if k < 10 else "--")
    axes[1].set_title("Mean pointing-wrist speed over the time-normalised motion (test targets)")
    axes[1].set_xlabel("normalised time (motion start → end)")
    axes[1].set_ylabel("pointing-wrist speed (m/s)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    pdf.savefig(fig)
    plt.close(fig)


VERDICT_COLOURS = {"reproduced": "#1a7f37", "not reproduced": "#b42318", "not comparable": "#6b7280"}
COLUMNS = ((0.04, 40, "claim"), (0.37, 22, "paper"), (0.56, 38, "ours [95 % CI]"), (0.855, 14, "verdict"))
"""(x, characters per line, heading) of the verdict table's columns."""


def _verdict_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str], study: dict | None = None) -> None:
    """Page 1: one row per claim of the paper, the paper's value, ours with its interval, the verdict,
    and the rules that decide it (pointing_task/evaluation/verdicts.py)."""
    import textwrap

    from pointing_task.evaluation.verdicts import rule_text, verdicts

    rows = verdicts(metrics, study)
    ds = metrics["dataset"]
    fig = plt.figure(figsize=A4)
    fig.text(0.04, 0.965, "Which of the paper's findings hold on this data", fontsize=14, weight="bold")
    fig.text(0.04, 0.945, f"Data: {ds['source']} ({ds['num_train']} training, {ds['num_test']} test clips), not the "
             "paper's motion capture: a verdict says whether the paper's pattern holds here.", fontsize=8)
    line = 0.0118  # one 8-pt line, in figure heights
    y = 0.915
    for x, _, heading in COLUMNS:
        fig.text(x, y, heading, fontsize=8.5, weight="bold")
    y -= line * 1.3
    section = None
    marks = {}
    for row in rows:
        if row["section"] != section:
            section = row["section"]
            y -= line * 0.4
            fig.text(0.04, y, section, fontsize=8.5, weight="bold", style="italic")
            y -= line * 1.1
        mark = marks.setdefault(row["rule"], "¹²³⁴⁵⁶⁷⁸⁹"[len(marks)])
        cells = [row["claim"] + mark, row["paper"], row["ours"], row["verdict"]]
        wrapped = [textwrap.wrap(c, width) or [""] for c, (_, width, _) in zip(cells, COLUMNS)]
        for (x, _, _), lines, j in zip(COLUMNS, wrapped, range(4)):
            colour = VERDICT_COLOURS.get(row["verdict"].replace(" (proxy)", ""), "black") if j == 3 else "black"
            fig.text(x, y, "\n".join(lines), fontsize=8, va="top", color=colour, weight="bold" if j == 3 else None,
                     linespacing=1.15)
        y -= line * max(len(w) for w in wrapped) + line * 0.35
    y -= line * 0.6
    fig.text(0.04, y, "Rules", fontsize=8.5, weight="bold")
    y -= line * 1.1
    for rule, mark in marks.items():
        lines = textwrap.wrap(f"{mark} {rule_text(rule, study)}", 125)
        fig.text(0.04, y, "\n".join(lines), fontsize=8, va="top", linespacing=1.15)
        y -= line * len(lines) + line * 0.3
    fig.text(0.04, max(y - line, 0.015), textwrap.fill(
        "Intervals: bootstrap 95 % (percentile, 2000 resamples) over grid points, referential trials or gestures; "
        "the Fréchet distance's: the jackknife over gestures; Spearman r: Fisher z. The paper reports means only "
        "(its referential interval is derived from them). "
        "ik is our analytic upper bound, not a paper system. Definitions: the glossary page.", 125),
        fontsize=7.5, va="top", color="#374151")
    pdf.savefig(fig)
    plt.close(fig)


def _seeds_page(pdf, folder: Path, metrics: dict, grids: dict, systems: list[str]) -> None:
    """Systems trained with several seeds: each headline measure's mean ± sd over the seeds and the
    per-seed values (``metrics["seeds"]``; pointing_task.evaluation.seeds). No page without seeds."""
    seeds = metrics.get("seeds") or {}
    if not seeds:
        return
    names = [n for n in systems if n in seeds]
    measures = list(dict.fromkeys(m for n in names for m in seeds[n]["measures"]))
    rows = []
    for m in measures:
        cells = [m]
        for n in names:
            v = seeds[n]["measures"].get(m)
            cells.append("–" if v is None else f"{_seed_number(v['mean'])} ± {_seed_number(v['sd'])}\n(" +
                         ", ".join(_seed_number(x) for x in v["values"]) + ")")
        rows.append(cells)
    header = ["measure"] + [f"{n} ({len(seeds[n]['seeds'])} seeds)" for n in names]
    _table_page(pdf, "Seeds: mean ± sd over training seeds (each seed in brackets)", header, rows,
                note="Each system trained with several seeds (pointing train --seeds N) is evaluated seed by seed; "
                     "everywhere else in this report its numbers are the means over its seeds, and its 95 % "
                     "intervals are Student-t intervals over the seeds (the seed is the unit), not over grid points.",
                drop_constant=False, row_scale=2.6)


def _seed_number(x: float) -> str:
    """A seeds-table number: 3 decimals below 10 (r_pt, metres, fractions), 1 above (m/s²)."""
    return f"{x:.3f}" if abs(x) < 10 else f"{x:.1f}"


REPORT_PAGES = (_verdict_page, _summary_page, _seeds_page, _training_and_motion_page, _accuracy_box_page,
                _targets_page, _density_maps_page, _correlation_and_referential_page, _speed_profile_page)
"""The evaluation's pages, in order (each ``page(pdf, folder, metrics, grids, systems)``)."""


def build_report(folder: str | os.PathLike, out: str | os.PathLike, run: str | os.PathLike | None = None,
                 study: str | os.PathLike | None = None) -> Path:
    """Write the report PDF (atomically) from an evaluation folder (and a study analysis); return its path."""
    folder, out = Path(folder), Path(out)
    metrics, grids = _load(folder)
    systems = list(metrics["systems"])
    buf = io.BytesIO()
    with PdfPages(buf) as pdf:
        study_summary = _study_summary(Path(study)) if study is not None else None
        _verdict_page(pdf, folder, metrics, grids, systems, study_summary)
        for page in REPORT_PAGES[1:]:
            page(pdf, folder, metrics, grids, systems)
        for name, folder in _system_runs(metrics).items():
            _system_training_page(pdf, name, folder, metrics["systems"][name].get("about", {}).get("policies", {}))
        if run is not None:
            _training_curves(pdf, Path(run))
        if study is not None:
            _study_pages(pdf, Path(study))
    atomic_write_bytes(out, buf.getvalue())
    return out
