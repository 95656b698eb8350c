"""The paper's statements checked against runs (agreement needs a difference beyond two standard errors),
and the generated tables kept in step inside docs/results.md."""

from pathlib import Path

import numpy as np

from navga3c.experiments.claims import CLAIMS, EARLY, EFFECTIVE, FINAL, compared, write_claims
from navga3c.experiments.report import embed_generated
from navga3c.model.presets import PRESETS


def rows(means: dict[str, float], spread: float, seeds: int = 3) -> list[dict]:
    offsets = [-spread, 0.0, spread][:seeds]
    return [
        {"preset": preset, "seed": seed, EFFECTIVE: mean + offsets[seed], EARLY: mean + offsets[seed], FINAL: 100.0}
        for preset, mean in means.items()
        for seed in range(seeds)
    ]


def verdict_of(path: Path, text: str) -> str:
    line = next(line for line in path.read_text().splitlines() if line.startswith(f"| {text} — "))
    return line.split(" — ")[1].split(" |")[0]


def test_claims_agree_contradict_or_cannot_tell(tmp_path: Path):
    path = tmp_path / "claims.md"
    paper_order = {"d2p": 90, "d2": 90, "d1d2": 80, "d1": 70, "none": 60, "d1d2p": 55, "d1p": 50, "p": 10}
    write_claims(rows(paper_order, spread=2.0), path)
    assert verdict_of(path, CLAIMS[0].text) == "**agrees**", "D2 above NavGA3C, D1 and P"
    assert verdict_of(path, CLAIMS[2].text) == "**agrees**", "P below all"
    assert verdict_of(path, CLAIMS[6].text) == "**agrees**", "D2P and D2 alike"

    reversed_order = {p: 100 - v for p, v in paper_order.items()}
    write_claims(rows(reversed_order, spread=2.0), path)
    assert verdict_of(path, CLAIMS[2].text) == "**does not agree**"
    assert "contradicts" in path.read_text()

    write_claims(rows(paper_order, spread=60.0), path)  # seeds far apart: nothing can be told
    assert verdict_of(path, CLAIMS[5].text) == "**not shown**"
    assert "within the spread" in path.read_text()
    alike_auc = next(line for line in path.read_text().splitlines() if "NavGA3C+D2P ≈ NavGA3C+D2, reward AUC" in line)
    assert alike_auc.endswith("| within the spread |"), "equal means with a wide spread are not shown to be alike"

    write_claims(rows({p: 50 for p in PRESETS if p != "d1p"}, spread=1.0), path)
    assert verdict_of(path, CLAIMS[5].text) == "not yet run"
    write_claims(rows(paper_order, spread=1.0, seeds=1), path)
    assert verdict_of(path, CLAIMS[0].text) == "one seed only"


def test_a_comparison_where_less_is_better_agrees_with_a_lower_mean():
    fewer, more = np.array([2.0, 3.0, 4.0]), np.array([20.0, 30.0, 40.0])
    cells = compared(fewer, more, lower_is_better=True)
    assert cells == ["3.0 ± 1.0 (n=3)", "30.0 ± 10.0 (n=3)", "-27.0 ± 5.8", "agrees"]
    assert compared(more, fewer, lower_is_better=True)[-1] == "contradicts"
    assert compared(fewer, more)[-1] == "contradicts"
    assert compared(np.array([0.5, 0.9]), np.array([0.6, 0.7]), decimals=2)[-1] == "within the spread"


def test_generated_sections_of_a_document_follow_their_files(tmp_path: Path):
    table = tmp_path / "table.md"
    table.write_text("| new | table |\n")
    document = tmp_path / "results.md"
    document.write_text("# Results\n<!-- generated: table1 -->\n| old |\n<!-- end: table1 -->\nprose stays\n")
    assert embed_generated(document, {"table1": table, "claims": table}) == ["table1"]
    expected = "# Results\n<!-- generated: table1 -->\n| new | table |\n<!-- end: table1 -->\nprose stays\n"
    assert document.read_text() == expected
    assert embed_generated(tmp_path / "absent.md", {"table1": table}) == []
