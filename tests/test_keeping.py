"""Keeping a run trained by minutes for a study (PointNav, safe driving): its checkpoints judged on validation
maps only, the best one its ``model.pt``, the kept folder judged once on the held-out set; the tables, the
safe-driving bar per family, the curves and the episode pictures."""

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION
from navga3c.experiments.generalization import (
    BUILDINGS,
    COLUMNS,
    SAFE_DRIVING,
    SAFE_DRIVING_MAZES,
    SAFE_DRIVING_SHIELD,
    SAFE_DRIVING_SPIN,
    bar_lines,
    over_seeds,
    safe_driving_summary,
)
from navga3c.experiments.keeping import keep_run, written_from
from navga3c.experiments.pointnav import POINTNAV, kept_summary, pooled
from navga3c.experiments.studies import CHECKPOINT_CURVE, HeldOut, baseline_results, validation_for
from navga3c.ga3c.checkpoint import CheckpointError, load_checkpoint, save_atomically
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.server import GA3C


def test_keep_run_chooses_on_validation_and_judges_the_kept_run_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    run = tmp_path / "run"
    config = TrainConfig(model="d2", task="pointnav", map="procedural", random_start=True, frames=400,
                         image_size=32, agents=1, robots_per_agent=4, max_steps=60, checkpoint_every=0.5,
                         keep_checkpoints=2)  # fmt: skip
    GA3C(config, run).run()
    checkpoints = sorted((run / "checkpoints").glob("ckpt-*.pt"))
    assert len(checkpoints) >= 2
    second = (load_checkpoint(checkpoints[1])["seconds"] - 1e-6) / 60  # minute of the second one
    assert written_from(checkpoints, 0) == checkpoints and written_from(checkpoints, second) == checkpoints[1:]
    assert written_from(checkpoints, 60 * 24) == [], "none from a day on"
    save_atomically({"frames": 0}, tmp_path / "ckpt-old.pt")
    with pytest.raises(CheckpointError, match="holds no training time"):
        written_from([tmp_path / "ckpt-old.pt"], 1)
    small = replace(POINTNAV, validation=HeldOut({VALIDATION: 2}, 60, file="val.json"),
                    held_out=HeldOut({PROCEDURAL: 2}, 60, file="test.json"))  # fmt: skip
    kept = keep_run(run, checkpoints, tmp_path / "kept", small)
    assert kept == tmp_path / "kept" / "d2-s0"
    progress = capsys.readouterr().err
    assert f"evaluated 1 of {len(checkpoints)}: {checkpoints[0].name} validation" in progress, progress
    assert f"evaluated {len(checkpoints)} of {len(checkpoints)}: {checkpoints[-1].name} validation" in progress
    curve = json.loads((kept / CHECKPOINT_CURVE).read_text())
    assert [row["checkpoint"] for row in curve] == [c.name for c in checkpoints], "every checkpoint, by frames"
    best = max(curve, key=lambda row: (row["spl"], -row["collisions_per_km"]))
    chosen = load_checkpoint(run / "checkpoints" / best["checkpoint"])
    kept_weights = load_checkpoint(kept / "model.pt")["model"]
    assert all((kept_weights[k] == v).all() for k, v in chosen["model"].items()), "the best one's weights"
    assert json.loads((kept / "trained.json").read_text())["frames"] == chosen["frames"]
    choice = json.loads((kept / "kept.json").read_text())
    assert choice["checkpoint"] == best["checkpoint"] and set(choice["validation_spl"]) == {"sampled", "greedy"}
    assert choice["validation"] == {VALIDATION: 2}, "a corridor run is chosen on the study's validation maps"
    judged = "test-greedy.json" if choice["greedy"] else "test.json"
    assert set(json.loads((kept / judged).read_text())) == {PROCEDURAL}, "judged once, as chosen on validation"
    assert not (kept / ("test.json" if choice["greedy"] else "test-greedy.json")).exists()
    assert not (kept / "checkpoints").exists()
    assert (kept / "episodes.csv.xz").is_file() and not (kept / "episodes.csv").exists(), "kept compressed"
    docs = tmp_path / "docs"
    small = replace(small, baselines=("straight-to-goal",))
    table = kept_summary(kept, tmp_path / "kept", docs, small)
    assert "| d2-s0" in table and "| baseline: straight-to-goal |" in table and (docs / "pointnav-run.md").is_file()
    assert (docs / "figures" / "pointnav-curve.png").stat().st_size > 10_000
    sheet = np.asarray(Image.open(docs / "figures" / "pointnav-episodes-d2-s0.png"))
    assert sheet.shape[1] > 600 and (sheet[40:300, 20:300] != 255).any(), "top-down views drawn"
    with pytest.raises(ValueError, match="no checkpoints to choose from"):
        keep_run(run, [], tmp_path / "kept", small)
    # the run went on to the rooms (a curriculum): chosen again, on the rooms' validation maps too
    TrainConfig(**{**config.model_dump(), "map": "procedural:rooms"}).save(run / "config.yaml")
    again = keep_run(run, checkpoints, tmp_path / "kept-again", small)
    families = {VALIDATION: 2, f"{VALIDATION}:rooms": 2}
    curve = json.loads((again / CHECKPOINT_CURVE).read_text())
    assert len(curve) == len(checkpoints) and all(row["validation"] == families for row in curve), "measured anew"
    assert json.loads((again / "kept.json").read_text())["validation"] == families
    assert set(json.loads((again / "val-families.json").read_text())) == set(families)
    # kept behind the shield: chosen and judged behind it, in files of their own, and so summarised
    shielded = keep_run(run, checkpoints, tmp_path / "kept-shield", small, shield=True)
    curve = json.loads((shielded / CHECKPOINT_CURVE).read_text())
    assert len(curve) == len(checkpoints) and all(row["shield"] for row in curve), "measured anew, behind it"
    choice = json.loads((shielded / "kept.json").read_text())
    assert choice["shield"] and not json.loads((again / "kept.json").read_text())["shield"]
    judged = json.loads(
        (shielded / ("test-shield-greedy.json" if choice["greedy"] else "test-shield.json")).read_text()
    )
    assert "shield_override_rate" in judged[PROCEDURAL], "driven behind the shield"
    assert not (shielded / "test.json").exists() and not (shielded / "test-greedy.json").exists()
    assert "shield)" in kept_summary(shielded, tmp_path / "kept-shield", docs, small), "its row says so"


def test_a_run_is_chosen_on_the_validation_maps_of_every_family_it_trained_on():
    assert validation_for(POINTNAV, "procedural") == POINTNAV.validation
    assert validation_for(POINTNAV, "corridor") == POINTNAV.validation, "a fixed map adds no family"
    every = validation_for(POINTNAV, "procedural:all")
    assert every.families == {VALIDATION: 20, **{f"{VALIDATION}:{f}": 20 for f in ("slots", "halls", "rooms", "mixed")}}
    assert every.file == "pointnav-validation-families.json" and every.max_steps == POINTNAV.validation.max_steps
    assert validation_for(SAFE_DRIVING, "procedural:all") == SAFE_DRIVING.validation, "it has every family already"
    with_mazes = validation_for(SAFE_DRIVING, "procedural:all+mazes")
    assert with_mazes.families == {**SAFE_DRIVING.validation.families, "validation:mazes": 20}, "and the mazes'"
    assert with_mazes.file == "buildings-validation-families.json"


def test_a_choice_can_be_made_on_more_validation_episodes_per_family_in_a_file_of_their_own():
    every = validation_for(POINTNAV, "procedural:all", 60)
    assert every.families == {VALIDATION: 60, **{f"{VALIDATION}:{f}": 60 for f in ("slots", "halls", "rooms", "mixed")}}
    assert every.file == "pointnav-validation-families-60.json"
    corridors = validation_for(POINTNAV, "procedural", 60)
    assert corridors.families == {VALIDATION: 60} and corridors.file == "pointnav-validation-60.json"
    assert validation_for(POINTNAV, "procedural", 20) == POINTNAV.validation, "the study's own count"
    assert set(validation_for(SAFE_DRIVING, "corridor", 100).families.values()) == {100}


def test_pooled_metrics_weigh_families_by_episodes_and_collisions_by_kilometres():
    a = {"episodes": 50, "success_rate": 1.0, "spl": 0.9, "soft_spl": 0.8, "mean_steps": 300, "mean_path_m": 6.0,
         "collision_rate": 0.0}  # fmt: skip
    b = {"episodes": 25, "success_rate": 0.4, "spl": 0.3, "soft_spl": 0.5, "mean_steps": 600, "mean_path_m": 4.0,
         "collision_rate": 0.2}  # fmt: skip
    all_ = pooled({"procedural": a, "maze": b})
    assert all_["episodes"] == 75 and all_["success_rate"] == pytest.approx(0.8) and all_["spl"] == pytest.approx(0.7)
    assert all_["mean_steps"] == pytest.approx(400) and all_["soft_spl"] == pytest.approx(0.7)
    assert all_["collisions_per_km"] == pytest.approx(5 / ((300 + 100) / 1000)), "5 collisions over 0.4 km"


def test_a_safe_driving_run_kept_and_summarised_with_the_bar_per_family(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    run = tmp_path / "run"
    config = TrainConfig(model="d1d2n", map="procedural:all", random_start=True, frames=300, image_size=32,
                         agents=1, robots_per_agent=4, max_steps=60, checkpoint_every=0.5)  # fmt: skip
    GA3C(config, run).run()
    small = replace(SAFE_DRIVING, baselines=("dwa",),
                    validation=HeldOut({"validation:slots": 1, VALIDATION: 1}, 60, file="val.json"),
                    held_out=HeldOut({"procedural:slots": 1, "maze": 1}, 60, file="test.json"))  # fmt: skip
    with pytest.raises(ValueError, match="a wander run, not one of the pointnav study"):
        keep_run(run, sorted((run / "checkpoints").glob("ckpt-*.pt")), tmp_path / "kept", POINTNAV)
    with pytest.raises(ValueError, match="a run that has no spins in place, not one of the safe-driving-spin study"):
        keep_run(run, sorted((run / "checkpoints").glob("ckpt-*.pt")), tmp_path / "kept", SAFE_DRIVING_SPIN)
    spin_run = tmp_path / "spin-run"  # the run's folder with the spins in its config: what keep_run reads first
    shutil.copytree(run, spin_run)
    TrainConfig(**{**config.model_dump(), "spin_in_place": True}).save(RunFolder(spin_run).config)
    with pytest.raises(ValueError, match="a run that has spins in place, not one of the safe-driving study"):
        keep_run(spin_run, sorted((spin_run / "checkpoints").glob("ckpt-*.pt")), tmp_path / "kept", SAFE_DRIVING)
    kept = keep_run(run, sorted((run / "checkpoints").glob("ckpt-*.pt")), tmp_path / "kept", small, "d1d2n-long-s0")
    assert kept.name == "d1d2n-long-s0" and (kept / "model.pt").is_file(), "kept under the name given"
    assert [s["sitting"] for s in json.loads((kept / "sittings.json").read_text())] == [1], "its one sitting"
    docs = tmp_path / "docs"
    table = safe_driving_summary(tmp_path / "kept", docs, small)
    assert "| d1d2n-long-s0" in table and "| baseline: dwa | maze |" in table and "held-out families:" in table
    assert (docs / "safe-driving.md").read_text() == table
    for figure in ("safe-driving.png", "safe-driving-curve.png", "safe-driving-episodes.png"):
        assert (docs / "figures" / figure).stat().st_size > 10_000, figure
    # a kept run whose weights are not in its folder (as in the repository) is in the table, not in the pictures
    shutil.copytree(kept, tmp_path / "kept" / "d1d2n-a-s1")
    (tmp_path / "kept" / "d1d2n-a-s1" / "model.pt").unlink()
    pictures = docs / "figures" / "safe-driving-episodes.png"
    pictures.unlink()
    assert "| d1d2n-a-s1" in safe_driving_summary(tmp_path / "kept", docs, small) and pictures.is_file()
    before = pictures.read_bytes()
    (kept / "model.pt").unlink()
    assert "| d1d2n-long-s0" in safe_driving_summary(tmp_path / "kept", docs, small)
    assert (
        "has no weights here to drive (its model.pt or a checkpoint)" in capsys.readouterr().err
        and pictures.read_bytes() == before
    )
    # the shield study keeps only runs trained behind the shield, chooses and judges them behind it, and
    # compares them with the baselines of the spin study's folder
    shielded = replace(small, name="safe-driving-shield", shield=True, baselines_root=tmp_path / "spin-study",
                       settings=SAFE_DRIVING_SHIELD.settings)  # fmt: skip
    with pytest.raises(ValueError, match="trained without the lidar safety shield, not one of the safe-driving-shield"):
        keep_run(spin_run, sorted((spin_run / "checkpoints").glob("ckpt-*.pt")), tmp_path / "kept-shield", shielded)
    shield_run = tmp_path / "shield-run"
    GA3C(TrainConfig(**{**config.model_dump(), "spin_in_place": True, "shield": {"enabled": True}}), shield_run).run()
    checkpoints = sorted((shield_run / "checkpoints").glob("ckpt-*.pt"))
    kept = keep_run(shield_run, checkpoints, tmp_path / "kept-shield", shielded)
    assert json.loads((kept / "kept.json").read_text())["shield"], "behind the shield without being told"
    assert all(row["shield"] for row in json.loads((kept / CHECKPOINT_CURVE).read_text()))
    table = safe_driving_summary(tmp_path / "kept-shield", docs, shielded)
    assert "shield)" in table and (docs / "safe-driving-shield.md").is_file()
    assert [path.name for path in (tmp_path / "spin-study" / "baselines").iterdir()] == ["dwa-test-spin.json"]
    assert not (tmp_path / "kept-shield" / "baselines").exists(), "the spin study's baselines, not its own"


def test_the_mazes_study_chooses_on_the_validation_mazes_and_judges_on_the_test_mazes_too():
    study = SAFE_DRIVING_MAZES
    assert study.held_out.families == {**BUILDINGS.families, "procedural:mazes": 50}, "the buildings and 50 mazes"
    assert study.held_out.file == "buildings-mazes.json" != BUILDINGS.file, "results of their own"
    validation = validation_for(study, study.settings["map"])
    assert validation.families == {**SAFE_DRIVING.validation.families, "validation:mazes": 20}
    assert study.shield and study.spin_in_place and study.baselines_root is None, "baselines of its own set"


def test_a_checkpoint_is_chosen_by_the_study_metrics_in_order_a_tie_decided_by_the_next():
    safe = {"collision_free_rate": 1.0, "collisions_per_km": 0.0}
    curve = [{**safe, "mean_coverage_cells": 30.0}, {**safe, "mean_coverage_cells": 41.0},
             {"collision_free_rate": 0.95, "collisions_per_km": 2.0, "mean_coverage_cells": 60.0}]  # fmt: skip
    assert max(curve, key=SAFE_DRIVING_SHIELD.rank) is curve[1], "behind the shield every one is safe: coverage"
    assert SAFE_DRIVING.rank(curve[0]) == (1.0, -0.0, 30.0), "fewer collisions per km rank higher"


def test_the_safe_driving_bar_is_judged_per_family_on_the_mean_over_seeds():
    def family(free: float, per_km: float, cells: float) -> dict[str, float]:
        return {"episodes": 50, "success_rate": free, "collision_free_rate": free, "mean_coverage_cells": cells,
                "collisions_per_km": per_km, "mean_max_displacement_m": 3.0}  # fmt: skip

    seeds = [{"halls": family(1.0, 0.0, 30), "slots": family(0.96, 1.0, 20)},
             {"halls": family(0.94, 1.0, 30), "slots": family(0.90, 6.0, 20)}]  # fmt: skip
    mean = over_seeds(seeds)
    assert mean["halls"]["collision_free_rate"] == pytest.approx(0.97) and mean["slots"]["collisions_per_km"] == 3.5
    assert mean["halls"]["episodes"] == 50, "the same 50 episodes for every run"
    assert mean["halls"]["collision_free_rate_sd"] == pytest.approx(np.std([1.0, 0.94], ddof=1))
    lines = bar_lines(mean, {"halls": family(1.0, 0.0, 25), "slots": family(1.0, 0.0, 25)}, runs=2)
    assert "is met on 1 of 2 held-out families" in lines[0]
    assert lines[2] == "- halls: met"
    assert lines[3] == "- slots: not met (93% without a collision; 3.5 collisions/km; 20.0 cells, the planner 25.0)"


def test_the_mean_over_seeds_keeps_the_coverage_grid_the_runs_were_scored_on():
    """Two kept runs' table: the mean row carries the runs' coverage grid, so it shares a table with them."""
    run = {"maze": {"episodes": 50, "coverage_cell_m": 0.5, **{key: 1.0 for key, _ in COLUMNS.values()}}}
    mean = over_seeds([run, run])["maze"]
    assert (mean["coverage_cell_m"], mean["episodes"], mean["collisions_per_km_sd"]) == (0.5, 50, 0.0)


def test_the_spin_study_drives_its_baselines_with_the_spins_and_keeps_them_apart(tmp_path: Path):
    held_out = HeldOut({"maze": 1}, 60, file="test.json")
    assert SAFE_DRIVING_SPIN.spin_in_place and not SAFE_DRIVING.spin_in_place
    with_spins = baseline_results("dwa", tmp_path, held_out, spin_in_place=SAFE_DRIVING_SPIN.spin_in_place)
    without = baseline_results("dwa", tmp_path, held_out, spin_in_place=SAFE_DRIVING.spin_in_place)
    assert with_spins["maze"]["spin_in_place"] and not without["maze"]["spin_in_place"]
    assert sorted(path.name for path in (tmp_path / "baselines").iterdir()) == ["dwa-test-spin.json", "dwa-test.json"]
