"""Analysis of a study database as the paper did it (§VR perceptual test, results).

Only participants who answered every trial enter (the others are counted in the summary).

1. Each participant's answers are averaged per system: naturalness = mean rating of the stage-1
   trials (MOS), referential accuracy = fraction of stage-2 trials where the target was chosen,
   and the accuracy per condition ('across', 'side_by_side').
2. Between systems, for each measure: a Wilcoxon signed-rank test over participants for every pair
   of systems (paired by participant; a participant enters a pair when they have both values;
   zero differences are dropped, scipy's "wilcox"), p-values corrected with Holm–Bonferroni within
   the measure's family of pairs, significance at α = 0.01.
3. Across vs side-by-side: the same test per system between the two conditions' accuracies, Holm
   over the systems.

Written to ``OUT`` (atomically): ``participant_means.csv``, ``tests.csv``, ``views.csv``,
``summary.json``, ``study.md`` (the tables) and the figures ``study_results.png`` (accuracy and
naturalness per system) and ``study_views.png`` (accuracy per condition), which ``pointing report
--study OUT`` includes.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from motions.clip import replace_folder, staging_folder
from pointing_task.evaluation.statistics import ci95, holm, signed_rank  # noqa: F401  (re-exported)
from pointing_task.study.store import StudyStore

ALPHA = 0.01
SUMMARY = "summary.json"
FIGURES = ("study_results.png", "study_views.png")


class StudyAnalysisError(ValueError):
    """A database that cannot be analysed (missing, empty)."""


def load_answers(db: str | os.PathLike) -> tuple[pd.DataFrame, int]:
    """The answered trials of the participants who finished, and how many others were left out."""
    if not Path(db).is_file():
        raise StudyAnalysisError(f"no study database at {db}")
    store = StudyStore(db)
    try:
        df = pd.DataFrame(store.answers_table(), columns=StudyStore.EXPORT_COLUMNS)
    finally:
        store.close()
    finished = df.groupby("participant_id").answered_at.apply(lambda a: a.notna().all())
    df = df[df.participant_id.isin(finished[finished].index)]
    if df.empty:
        raise StudyAnalysisError(f"{db} holds no participant who answered every trial yet")
    return df, int((~finished).sum())


def participant_means(answers: pd.DataFrame) -> pd.DataFrame:
    """One row per (participant, system): naturalness, accuracy, accuracy_across, accuracy_side_by_side."""
    nat = answers[answers.stage == 1].groupby(["participant_id", "system"]).rating.mean().rename("naturalness")
    ref = answers[answers.stage == 2]
    acc = ref.groupby(["participant_id", "system"]).correct.mean().rename("accuracy")
    per_view = ref.groupby(["participant_id", "system", "view"]).correct.mean().unstack("view")
    per_view = per_view.reindex(columns=["across", "side_by_side"]).add_prefix("accuracy_")
    return pd.concat([nat, acc, per_view], axis=1).reset_index()


def pairwise_tests(means: pd.DataFrame, measure: str, systems: list[str], alpha: float = ALPHA) -> pd.DataFrame:
    """Every pair of systems on one measure, Holm-corrected within the family."""
    wide = means.pivot(index="participant_id", columns="system", values=measure)
    rows = []
    for a, b in itertools.combinations(systems, 2):
        stat, p, n = signed_rank(wide[a], wide[b]) if a in wide and b in wide else (float("nan"), 1.0, 0)
        rows.append({"measure": measure, "a": a, "b": b, "n": n, "mean_a": float(wide[a].mean()) if a in wide else np.nan,
                     "mean_b": float(wide[b].mean()) if b in wide else np.nan, "W": stat, "p": p})
    table = pd.DataFrame(rows)
    if not table.empty:
        table["p_holm"] = holm(table.p.to_numpy())
        table["significant"] = table.p_holm < alpha
    return table


def view_tests(means: pd.DataFrame, systems: list[str], alpha: float = ALPHA) -> pd.DataFrame:
    """Per system: accuracy across vs side-by-side (mean ± sd over participants), Wilcoxon, Holm over systems."""
    rows = []
    for s in systems:
        m = means[means.system == s]
        stat, p, n = signed_rank(m.accuracy_across.to_numpy(), m.accuracy_side_by_side.to_numpy())
        rows.append({"system": s, "n": n, "across_mean": m.accuracy_across.mean(), "across_sd": m.accuracy_across.std(),
                     "side_by_side_mean": m.accuracy_side_by_side.mean(),
                     "side_by_side_sd": m.accuracy_side_by_side.std(), "W": stat, "p": p})
    table = pd.DataFrame(rows)
    table["p_holm"] = holm(table.p.to_numpy())
    table["significant"] = table.p_holm < alpha
    return table


def _markdown(df: pd.DataFrame, floatfmt: str = ".3f") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        cells = [format(v, floatfmt) if isinstance(v, (float, np.floating)) else str(v) for v in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _figures(tmp: Path, means: pd.DataFrame, systems: list[str], views: pd.DataFrame) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, measure, label, top, chance in ((axes[0], "accuracy", "referential accuracy", 1.0, 1 / 3),
                                            (axes[1], "naturalness", "naturalness (MOS, 1–5)", 5.0, None)):
        values = [means[means.system == s][measure].dropna().to_numpy() for s in systems]
        x = np.arange(len(systems))
        ax.bar(x, [v.mean() if len(v) else np.nan for v in values],
               yerr=[v.std(ddof=1) if len(v) > 1 else 0 for v in values], capsize=4, color="tab:blue", alpha=0.7)
        for i, v in enumerate(values):  # each participant's mean
            ax.plot(np.full(len(v), i) + np.linspace(-0.2, 0.2, len(v)) if len(v) else [], v, ".", color="k", ms=3)
        ax.axhline(top, color="red", ls="--", lw=1)
        if chance:
            ax.axhline(chance, color="tab:blue", ls=":", lw=1)
        ax.set_xticks(x, systems, rotation=20)
        ax.set_ylabel(label)
        ax.set_ylim(0 if measure == "accuracy" else 1, top * 1.05)
    fig.suptitle("Perceptual study: mean ± sd over participants (dots: participants)")
    fig.tight_layout()
    fig.savefig(tmp / FIGURES[0], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(systems))
    ax.bar(x - 0.18, views.across_mean, 0.36, yerr=views.across_sd.fillna(0), capsize=3, label="across")
    ax.bar(x + 0.18, views.side_by_side_mean, 0.36, yerr=views.side_by_side_sd.fillna(0), capsize=3,
           label="side-by-side")
    ax.axhline(1 / 3, color="grey", ls=":", lw=1)
    ax.set_xticks(x, systems, rotation=20)
    ax.set_ylabel("referential accuracy")
    ax.set_ylim(0, 1.05)
    ax.legend()
    ax.set_title("Referential accuracy by the character's position")
    fig.tight_layout()
    fig.savefig(tmp / FIGURES[1], dpi=120)
    plt.close(fig)


def analyze(db: str | os.PathLike, out: str | os.PathLike, alpha: float = ALPHA) -> dict:
    """Analyse a study database into the folder ``out`` (replaced atomically); return the summary."""
    answers, incomplete = load_answers(db)
    store = StudyStore(db)
    design = store.design() or {}
    store.close()
    systems = list(design.get("systems") or sorted(answers.system.unique()))
    means = participant_means(answers)
    tests = pd.concat([pairwise_tests(means, "accuracy", systems, alpha),
                       pairwise_tests(means, "naturalness", systems, alpha)], ignore_index=True)
    views = view_tests(means, systems, alpha)
    per_system = {}
    for s in systems:
        m = means[means.system == s]
        per_system[s] = {"participants": int(m.participant_id.nunique()),
                         "accuracy_mean": float(m.accuracy.mean()), "accuracy_sd": float(m.accuracy.std()),
                         "naturalness_mean": float(m.naturalness.mean()),
                         "naturalness_sd": float(m.naturalness.std()),
                         "ci95": {"accuracy": ci95(m.accuracy.to_numpy()),
                                  "naturalness": ci95(m.naturalness.to_numpy())}}
    summary = {"format": "pointing-amp-study-analysis", "db": str(db), "alpha": alpha, "design": design,
               "participants": int(answers.participant_id.nunique()), "answers": int(len(answers)),
               "incomplete_participants_left_out": incomplete,
               "systems": per_system, "tests": json.loads(tests.to_json(orient="records")),
               "views": json.loads(views.to_json(orient="records"))}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = staging_folder(out)
    try:
        means.to_csv(tmp / "participant_means.csv", index=False)
        tests.to_csv(tmp / "tests.csv", index=False)
        views.to_csv(tmp / "views.csv", index=False)
        (tmp / SUMMARY).write_text(json.dumps(summary, indent=1) + "\n")
        table = pd.DataFrame([{"system": s, **{k: v for k, v in d.items()}} for s, d in per_system.items()])
        (tmp / "study.md").write_text(
            f"# Perceptual study: {summary['participants']} participants, {summary['answers']} answers\n\n"
            f"## Per system (mean and sd over participants' means)\n\n{_markdown(table)}\n\n"
            f"## Wilcoxon signed-rank, Holm–Bonferroni within each measure, α = {alpha}\n\n"
            f"{_markdown(tests, '.3g')}\n\n## Across vs side-by-side\n\n{_markdown(views, '.3g')}\n")
        _figures(tmp, means, systems, views)
        replace_folder(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return summary
