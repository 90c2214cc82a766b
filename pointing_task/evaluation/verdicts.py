"""Which of the paper's findings hold on our data: one row per claim, with the paper's value, ours
with its 95 % interval, and a verdict decided by a stated rule (:data:`RULES`).

Verdicts: **reproduced**, **not reproduced**, or **not comparable** (a system the claim needs was
not evaluated, or ours measures something else than the paper's: the objective naturalness proxy
against the paper's MOS). Our data is synthetic (``motions/synthetic``), the paper's is motion
capture; a verdict says whether the *pattern* holds on our data, not that our numbers are the paper's.
"""

from __future__ import annotations

import numpy as np

from pointing_task.evaluation import paper
from pointing_task.evaluation.statistics import ALPHA

REPRODUCED, NOT_REPRODUCED, NOT_COMPARABLE = "reproduced", "not reproduced", "not comparable"
MARGIN = 0.02
"""r_pt: a paper value within our 95 % interval widened by this margin counts as reproduced
(r_pt spans 0 – 0.632; 0.02 is about 3 % of it)."""

RULES = {
    "value": f"the paper's value lies inside our 95 % bootstrap interval widened by ±{MARGIN} (r_pt)",
    "interval": "our 95 % interval overlaps the paper's (the paper's: mean ± 1.96·√(p(1−p)/n) over its "
                f"{paper.VR_PARTICIPANTS} participants × {paper.VR_REFERENTIAL_TRIALS} trials per system)",
    "order": f"every pair the claim orders differs that way: paired Wilcoxon signed-rank test over the same "
             f"items, Holm-corrected over all pairs of the measure, p_holm < {ALPHA}, effect in the claimed direction",
    "same": f"the paired Wilcoxon test finds no difference (p_holm ≥ {ALPHA})",
    "density": f"the Spearman r between KDE density and r_pt has the paper's sign and significance (p < {ALPHA} "
               "for both, or for neither)",
    "density_only": "each AMP variant's r lies below MoGlow's, with non-overlapping 95 % intervals (Fisher z)",
    "proxy": "objective proxy, not the paper's measure: our 95 % jackknife intervals (over the test gestures) of "
             "the Fréchet distance to held-out clips (lower = closer to the clips) are ordered as the paper's MOS, "
             "without overlap",
    "study": "the study's Wilcoxon tests over participants (Holm, α = {alpha}) order the systems as the paper's",
}
NAMES = {"gt_nn": "GT-NN", "amp_no_runtime": "AMP base no runtime", "amp_base": "AMP base",
         "amp_pfnn_1": "AMP-pfnn 1", "amp_pfnn_3": "AMP-pfnn 3", "amp_pfnn_8": "AMP-pfnn 8", "moglow": "MoGlow"}
AMP = ("amp_no_runtime", "amp_base", "amp_pfnn_1", "amp_pfnn_3", "amp_pfnn_8")


def _row(section: str, claim: str, paper_value: str, ours: str, verdict: str, rule: str) -> dict:
    return {"section": section, "claim": claim, "paper": paper_value, "ours": ours, "verdict": verdict, "rule": rule}


def _fmt(value: float, ci: list[float] | None, digits: int = 3, percent: bool = False) -> str:
    if percent:
        text = f"{100 * value:.1f} %"
        return text + (f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]" if ci else "")
    return f"{value:.{digits}f}" + (f" [{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]" if ci else "")


def _pair(comparisons: list[dict], a: str, b: str) -> tuple[float, float] | None:
    """(effect size of a over b, p_holm) from a measure's comparisons, or None."""
    for c in comparisons:
        if (c["a"], c["b"]) == (a, b):
            return c["effect_size"], c["p_holm"]
        if (c["a"], c["b"]) == (b, a):
            return -c["effect_size"], c["p_holm"]
    return None


def ordered(comparisons: list[dict], pairs: list[tuple[str, str]]) -> tuple[str, str]:
    """The verdict of "a > b for every (a, b) in pairs" under the "order" rule, and the evidence."""
    found = [_pair(comparisons, a, b) for a, b in pairs]
    if not pairs or any(f is None for f in found):
        return NOT_COMPARABLE, "a system was not evaluated"
    failed = [f"{NAMES.get(a, a)} vs {NAMES.get(b, b)} (r {e:+.2f}, p_holm {p:.2g})"
              for (a, b), (e, p) in zip(pairs, found) if not (e > 0 and p < ALPHA)]
    if failed:
        more = f"; +{len(failed) - 2} more" if len(failed) > 2 else ""
        return NOT_REPRODUCED, "fails: " + "; ".join(failed[:2]) + more
    worst = max(p for _, p in found)
    return REPRODUCED, f"all {len(pairs)} pair(s) p_holm ≤ {worst:.2g}"


def _accuracy_rows(metrics: dict) -> list[dict]:
    systems, rows = metrics["systems"], []
    for name, value in paper.GRID_MEAN_ACCURACY.items():
        if name not in systems:
            rows.append(_row("grid accuracy", f"{NAMES[name]}: mean r_pt", f"{value:.2f}", "–", NOT_COMPARABLE,
                             "value"))
            continue
        grid = systems[name]["grid"]
        ci = grid.get("ci95", {}).get("mean_r_pt")
        if ci is None:  # an evaluation from before the intervals
            verdict = NOT_COMPARABLE
        else:
            verdict = REPRODUCED if ci[0] - MARGIN <= value <= ci[1] + MARGIN else NOT_REPRODUCED
        rows.append(_row("grid accuracy", f"{NAMES[name]}: mean r_pt", f"{value:.2f}", _fmt(grid["mean_r_pt"], ci),
                         verdict, "value"))
    comp = metrics.get("comparisons", {}).get("grid_r_pt", [])
    learned = [s for s in ("gt_nn",) + AMP + ("moglow",) if s in systems]
    claims = [("AMP-pfnn 8 is the most accurate system", [("amp_pfnn_8", s) for s in learned if s != "amp_pfnn_8"]),
              ("8 clusters beat 1 and 3 (AMP-pfnn 8 > 3, 1)", [("amp_pfnn_8", "amp_pfnn_3"), ("amp_pfnn_8", "amp_pfnn_1")]),
              ("phase input helps (AMP base > no runtime)", [("amp_base", "amp_no_runtime")]),
              ("MoGlow is the least accurate", [(s, "moglow") for s in learned if s != "moglow"])]
    for claim, pairs in claims:  # a pair with a system not evaluated has no comparison: not comparable
        verdict, evidence = ordered(comp, pairs)
        rows.append(_row("grid accuracy", claim, "yes", evidence, verdict, "order"))
    return rows


def _density_rows(metrics: dict) -> list[dict]:
    systems, rows = metrics["systems"], []
    for name, (r_paper, p_paper) in paper.SPEARMAN_KDE.items():
        if name not in systems:
            continue
        c = systems[name]["kde_correlation"]
        paper_sig = p_paper.startswith("<") or float(p_paper) < ALPHA
        ours_sig = c["p_value"] < ALPHA
        same = (ours_sig == paper_sig) and (not paper_sig or np.sign(c["spearman_r"]) == np.sign(r_paper))
        rows.append(_row("density vs accuracy", f"{NAMES[name]}: Spearman r", f"{r_paper:+.3f} (p {p_paper})",
                         f"{c['spearman_r']:+.3f} [{c['ci95'][0]:+.2f}, {c['ci95'][1]:+.2f}]" if "ci95" in c
                         else f"{c['spearman_r']:+.3f}", REPRODUCED if same else NOT_REPRODUCED, "density"))
    amp = [s for s in AMP if s in systems and "ci95" in systems[s]["kde_correlation"]]
    if "moglow" in systems and amp and "ci95" in systems["moglow"]["kde_correlation"]:
        low = systems["moglow"]["kde_correlation"]["ci95"][0]
        above = [NAMES[s] for s in amp if systems[s]["kde_correlation"]["ci95"][1] >= low]
        verdict = REPRODUCED if not above else NOT_REPRODUCED
        evidence = "every AMP variant below MoGlow" if not above else "overlap with MoGlow: " + ", ".join(above)
    else:
        verdict, evidence = NOT_COMPARABLE, "MoGlow or the AMP variants were not evaluated"
    rows.append(_row("density vs accuracy", "only MoGlow's accuracy follows the training density",
                     "MoGlow +0.718, AMP −0.14 … +0.15", evidence, verdict, "density_only"))
    return rows


def _paper_interval(p: float) -> list[float]:
    half = 1.959964 * np.sqrt(p * (1 - p) / (paper.VR_PARTICIPANTS * paper.VR_REFERENTIAL_TRIALS))
    return [p - half, p + half]


def _referential_rows(metrics: dict, ray: str = "forearm") -> list[dict]:
    systems, rows = metrics["systems"], []
    for name, value in paper.REFERENTIAL_OVERALL.items():
        pci = _paper_interval(value)
        if name not in systems or "referential_overall" not in systems[name]:
            rows.append(_row("referential game", f"{NAMES[name]}: accuracy", _fmt(value, pci, percent=True), "–",
                             NOT_COMPARABLE, "interval"))
            continue
        ours = systems[name]["referential_overall"][ray]
        ok = ours["ci95"][0] <= pci[1] and pci[0] <= ours["ci95"][1]
        rows.append(_row("referential game", f"{NAMES[name]}: accuracy", _fmt(value, pci, percent=True),
                         _fmt(ours["mean"], ours["ci95"], percent=True), REPRODUCED if ok else NOT_REPRODUCED,
                         "interval"))
    comp = metrics.get("comparisons", {}).get(f"referential_{ray}", [])
    vr = [s for s in paper.REFERENTIAL_OVERALL if s in systems]
    for claim, pairs in (("AMP-pfnn 8 is the most accurate", [("amp_pfnn_8", s) for s in vr if s != "amp_pfnn_8"]),
                         ("MoGlow is the least accurate", [(s, "moglow") for s in vr if s != "moglow"])):
        needed = {"amp_pfnn_8", "moglow", "gt_nn", "amp_base"}
        verdict, evidence = ordered(comp, pairs) if needed <= set(systems) else (NOT_COMPARABLE, "a system was not evaluated")
        rows.append(_row("referential game", claim, "yes", evidence, verdict, "order"))
    found = _pair(comp, "amp_base", "gt_nn") if {"amp_base", "gt_nn"} <= set(systems) else None
    if found is None:
        verdict, evidence = NOT_COMPARABLE, "a system was not evaluated"
    else:
        verdict = REPRODUCED if found[1] >= ALPHA else NOT_REPRODUCED
        evidence = f"r {found[0]:+.2f}, p_holm {found[1]:.2g}"
    rows.append(_row("referential game", "AMP base and GT-NN are alike", "no significant difference", evidence, verdict,
                     "same"))
    return rows


def _naturalness_rows(metrics: dict, study: dict | None) -> list[dict]:
    systems, rows = metrics["systems"], []
    order = sorted(paper.NATURALNESS_MOS, key=lambda s: -paper.NATURALNESS_MOS[s])  # gt_nn, pfnn_8, base, moglow
    claim = " > ".join(NAMES[s] for s in order)
    if study is not None:
        per = study.get("systems", {})
        for name in order:
            if name not in per:
                rows.append(_row("naturalness (study)", f"{NAMES[name]}: MOS", f"{paper.NATURALNESS_MOS[name]:.2f}",
                                 "–", NOT_COMPARABLE, "study"))
                continue
            ci = per[name].get("ci95", {}).get("naturalness")
            rows.append(_row("naturalness (study)", f"{NAMES[name]}: MOS", f"{paper.NATURALNESS_MOS[name]:.2f}",
                             _fmt(per[name]["naturalness_mean"], ci, digits=2), NOT_COMPARABLE
                             if ci is None else (REPRODUCED if ci[0] <= paper.NATURALNESS_MOS[name] <= ci[1]
                                                 else NOT_REPRODUCED), "study"))
        tests = [{"a": t["a"], "b": t["b"], "effect_size": np.sign(t["mean_a"] - t["mean_b"]), "p_holm": t["p_holm"]}
                 for t in study.get("tests", []) if t["measure"] == "naturalness"]
        alpha = study.get("alpha", ALPHA)
        pairs = list(zip(order, order[1:]))
        found = [_pair(tests, a, b) for a, b in pairs]
        if any(f is None for f in found):
            verdict, evidence = NOT_COMPARABLE, "a system is not in the study"
        else:
            bad = [f"{NAMES[a]} vs {NAMES[b]}" for (a, b), (e, p) in zip(pairs, found) if not (e > 0 and p < alpha)]
            verdict, evidence = (NOT_REPRODUCED, "fails: " + ", ".join(bad)) if bad else (REPRODUCED, "every step")
        rows.append(_row("naturalness (study)", claim, "MOS 4.01 > 3.57 > 2.93 > 2.61", evidence, verdict, "study"))
        return rows
    have = [s for s in order if s in systems and "ci95" in systems[s].get("naturalness", {})]
    if len(have) < len(order):
        rows.append(_row("naturalness (proxy)", claim, "MOS 4.01 > 3.57 > 2.93 > 2.61", "a system was not evaluated",
                         NOT_COMPARABLE, "proxy"))
        return rows
    ci = {s: systems[s]["naturalness"]["ci95"]["frechet_distance"] for s in order}
    bad = [f"{NAMES[a]} vs {NAMES[b]}" for a, b in zip(order, order[1:]) if not ci[a][1] < ci[b][0]]
    ours = ", ".join(f"{NAMES[s]} {systems[s]['naturalness']['frechet_distance']:.3g}" for s in order)
    rows.append(_row("naturalness (proxy)", claim + " (Fréchet: lower is closer to the clips)",
                     "MOS 4.01 > 3.57 > 2.93 > 2.61", ours + ("; overlap: " + ", ".join(bad) if bad else ""),
                     (NOT_REPRODUCED if bad else REPRODUCED) + " (proxy)", "proxy"))
    return rows


def verdicts(metrics: dict, study: dict | None = None) -> list[dict]:
    """Every claim's row (see the module docstring); ``study``: a study analysis' summary.json."""
    return (_accuracy_rows(metrics) + _density_rows(metrics) + _referential_rows(metrics)
            + _naturalness_rows(metrics, study))


def rule_text(rule: str, study: dict | None = None) -> str:
    return RULES[rule].format(alpha=(study or {}).get("alpha", ALPHA))
