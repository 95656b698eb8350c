"""The paper's statements about Fig. 5 (§III), each checked against the Table I runs: a statement is a set of
comparisons between two models on one column of ``docs/runs.csv``, and a comparison agrees when the
difference of the means over seeds is more than two standard errors in the stated direction. Two models
are alike when the difference, widened by two standard errors, stays within ``SIMILAR_MARGIN`` of the larger
mean; a difference beyond two standard errors says they differ; anything between cannot be told.

"Effective" in the paper is the reward accumulated along training (its Fig. 5), so it is compared here as
the area under the reward curve over the budget; "faster at first" over the first third of the budget;
"the curves meet" as the final reward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from navga3c.model.presets import PRESETS, model_name

EFFECTIVE, EARLY, FINAL = "auc_reward", "early_auc_reward", "final_reward"
SIMILAR_MARGIN = 0.1  # "alike": within 10% of the larger mean, two standard errors included
COLUMN_NAMES = {EFFECTIVE: "reward AUC", EARLY: "early reward AUC", FINAL: "final reward"}


@dataclass(frozen=True)
class Comparison:
    """``first`` is above ``second`` on ``column`` (``higher``), or the two are alike (``similar``)."""

    first: str
    second: str
    column: str
    kind: Literal["higher", "similar"] = "higher"


@dataclass(frozen=True)
class Claim:
    text: str
    comparisons: tuple[Comparison, ...]


def _above_all(first: str, others: tuple[str, ...], column: str) -> tuple[Comparison, ...]:
    return tuple(Comparison(first, other, column) for other in others)


CLAIMS = (
    Claim("D2 is the most effective single auxiliary task", _above_all("d2", ("none", "d1", "p"), EFFECTIVE)),
    Claim(
        "D1 is the second most effective single task, learns faster than NavGA3C at first, then the curves meet",
        (Comparison("d1", "p", EFFECTIVE), Comparison("d1", "none", EARLY), Comparison("d1", "none", FINAL, "similar")),
    ),
    Claim(
        "P is the least effective of all",
        tuple(Comparison(other, "p", EFFECTIVE) for other in PRESETS if other != "p"),
    ),
    Claim("D2P is the most effective two-task model", _above_all("d2p", ("d1d2", "d1p"), EFFECTIVE)),
    Claim(
        "D1D2 is the second two-task model, faster than NavGA3C at first, then close to it",
        (
            Comparison("d1d2", "d1p", EFFECTIVE),
            Comparison("d1d2", "none", EARLY),
            Comparison("d1d2", "none", FINAL, "similar"),
        ),
    ),
    Claim("D1P is less effective than NavGA3C", (Comparison("none", "d1p", EFFECTIVE),)),
    Claim(
        "D2P learns like D2",
        (Comparison("d2p", "d2", EFFECTIVE, "similar"), Comparison("d2p", "d2", FINAL, "similar")),
    ),
    Claim(
        "D2P is the best model overall (conclusions)",
        _above_all("d2p", tuple(p for p in PRESETS if p not in ("d2p", "d2")), EFFECTIVE),
    ),
)


def _verdict(kind: str, difference: float, error: float, scale: float) -> str:
    """The verdict on a ``kind`` comparison ("higher" or "similar") whose difference of means has standard
    error ``error``; ``scale`` is the larger of the two means in size (the reference of the "alike" margin)."""
    beyond = abs(difference) > 2 * error
    if kind == "similar":
        if beyond:
            return "differs"
        alike = abs(difference) + 2 * error <= SIMILAR_MARGIN * scale
        return "agrees" if alike else "within the spread"
    if not beyond:
        return "within the spread"
    return "agrees" if difference > 0 else "contradicts"


def _summary(verdicts: list[str]) -> str:
    for missing in ("not yet run", "one seed only"):
        if missing in verdicts:
            return missing
    agree = verdicts.count("agrees")
    against = verdicts.count("contradicts") + verdicts.count("differs")
    if agree == len(verdicts):
        return "**agrees**"
    if agree == 0:
        return "**does not agree**" if against else "**not shown**"
    return f"**partly** ({agree} of {len(verdicts)} agree, {against} against)"


def _with_spread(value: str, spread: float, decimals: int = 1) -> str:
    return value if math.isnan(spread) else f"{value} ± {spread:.{decimals}f}"


def compared(
    first: np.ndarray, second: np.ndarray, kind: str = "higher", decimals: int = 1, lower_is_better: bool = False
) -> list[str]:
    """The cells of one comparison of two models' values over seeds: each mean ± s.d. (n), the difference
    of the means ± its standard error, and the verdict (:func:`_verdict`; "one seed only" without a spread).
    ``lower_is_better``: "higher" means better, so a lower mean agrees (collisions per km)."""
    spreads = [v.std(ddof=1) if len(v) > 1 else math.nan for v in (first, second)]
    means = (float(first.mean()), float(second.mean()))
    difference = means[0] - means[1]
    error = math.sqrt(sum(s**2 / len(v) for s, v in zip(spreads, (first, second), strict=True)))
    scale = max(abs(m) for m in means)
    better = -difference if lower_is_better else difference
    verdict = "one seed only" if math.isnan(error) else _verdict(kind, better, error, scale)
    described = [
        f"{_with_spread(f'{v.mean():.{decimals}f}', s, decimals)} (n={len(v)})"
        for v, s in zip((first, second), spreads, strict=True)
    ]
    return [*described, _with_spread(f"{difference:+.{decimals}f}", error, decimals), verdict]


def write_claims(rows: list[dict[str, Any]], path: Path) -> None:
    """One Markdown table: every statement, its comparisons with means ± s.d. over seeds, and verdicts."""
    lines = [
        "| the paper says | comparison | first | second | difference ± s.e. | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for claim in CLAIMS:
        verdicts: list[str] = []
        cells: list[list[str]] = []
        for comparison in claim.comparisons:
            values = [
                np.array([r[comparison.column] for r in rows if r["preset"] == preset], dtype=float)
                for preset in (comparison.first, comparison.second)
            ]
            relation = ">" if comparison.kind == "higher" else "≈"
            name = (
                f"{model_name(comparison.first)} {relation} {model_name(comparison.second)}, "
                f"{COLUMN_NAMES[comparison.column]}"
            )
            if any(len(v) == 0 for v in values):
                verdicts.append("not yet run")
                cells.append([name, "–", "–", "–", "not yet run"])
                continue
            first_values, second_values = values
            cells.append([name, *compared(first_values, second_values, comparison.kind)])
            verdicts.append(cells[-1][-1])
        for i, cell in enumerate(cells):
            first = f"{claim.text} — {_summary(verdicts)}" if i == 0 else ""
            lines.append(f"| {first} | " + " | ".join(cell) + " |")
    lines.append(
        "\nA comparison agrees when the difference of the means is more than two standard errors in the stated "
        "direction; for ≈, when the difference and two standard errors together stay within "
        f"{SIMILAR_MARGIN:.0%} of the larger mean, and `differs` when the difference is beyond two standard "
        "errors; `within the spread` means the seeds cannot tell."
    )
    path.write_text("\n".join(lines) + "\n")
