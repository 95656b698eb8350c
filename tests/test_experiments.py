"""The experiment pipeline on real (tiny) runs: train, resume-skip, summarise, plot, Fig. 4 pictures."""

import csv
import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from navga3c.evaluation.episodes import VALIDATION
from navga3c.experiments.fig4 import fig4
from navga3c.experiments.plots import finished_runs, plot_figures
from navga3c.experiments.runs import read_episodes, trained_frames
from navga3c.experiments.table1 import _mean_and_spread, run_folder, summarize, train_all
from navga3c.ga3c.config import TrainConfig

TINY = {"image_size": 32, "agents": 2, "robots_per_agent": 2, "predictors": 1, "trainers": 1, "unroll": 10,
        "max_steps": 60}  # fmt: skip


def test_table1_pipeline_trains_skips_summarises_and_plots(tmp_path: Path):
    root = tmp_path / "table1"
    presets = ("none", "d2p")
    assert train_all(root, seeds=2, frames=400, eval_episodes=2, overrides=TINY, presets=presets, max_runs=1) == 1
    folders = [run_folder(root, p, s) for p in presets for s in range(2)]
    assert trained_frames(folders[0]) >= 400 and not folders[1].exists(), "one run in this sitting"
    # A run cut short elsewhere, kept without its checkpoint, starts again with fresh logs.
    folders[1].mkdir(parents=True)
    (folders[1] / "episodes.csv").write_text("episode,frames\n1,999999\n")
    assert train_all(root, seeds=2, frames=400, eval_episodes=2, overrides=TINY, presets=presets) == 3
    assert all(trained_frames(f) >= 400 for f in folders)
    assert read_episodes(folders[1]).frames.max() < 999999, "the leftover log was replaced"
    # A finished run kept without checkpoints (as in git) still counts, evaluates and draws from model.pt.
    for checkpoint in (folders[2] / "checkpoints").iterdir():
        checkpoint.unlink()
    assert trained_frames(folders[2]) >= 400 and (folders[2] / "model.pt").is_file()
    assert all((f / "eval.json").is_file() and (f / "eval-random-start.json").is_file() for f in folders)
    stamps = [f.joinpath("eval.json").stat().st_mtime_ns for f in folders]
    train_all(root, seeds=2, frames=400, eval_episodes=2, overrides=TINY, presets=presets)  # all finished
    assert [f.joinpath("eval.json").stat().st_mtime_ns for f in folders] == stamps, "finished runs are skipped"
    (folders[0] / "trained.json").unlink()  # as after `navga3c train --resume` to the budget
    assert train_all(root, seeds=2, frames=400, eval_episodes=2, overrides=TINY, presets=presets) == 0
    assert trained_frames(folders[0]) >= 400 and (folders[0] / "trained.json").is_file(), "marked finished"

    rows = summarize(root, 2, 400, tmp_path / "runs.csv", tmp_path / "table1.md", tmp_path / "claims.md")
    assert [(r["preset"], r["seed"]) for r in rows] == [("none", 0), ("none", 1), ("d2p", 0), ("d2p", 1)]
    with (tmp_path / "runs.csv").open() as f:
        table = list(csv.DictReader(f))
    assert {"preset", "seed", "frames", "final_reward", "auc_reward", "final_distance", "auc_distance"} <= set(table[0])
    markdown = (tmp_path / "table1.md").read_text()
    assert "| NavGA3C | 2 |" in markdown and "| NavGA3C+D2P | 2 |" in markdown and "±" in markdown
    assert "| baseline: wall-follower | – | – |" in markdown and "| baseline: spin |" in markdown
    assert "| NavGA3C+D2P > NavGA3C+D1D2, reward AUC | – |" in (tmp_path / "claims.md").read_text(), "not yet run"
    d2p = [r for r in rows if r["preset"] == "d2p"]
    assert all(0 <= r["eval_d2_depth_accuracy"] <= 1 and 0 <= r["eval_position_accuracy"] <= 1 for r in d2p)

    pictures = plot_figures([root], 2, tmp_path / "figures", window=3)
    assert {p.name for p in pictures} == {"fig5a.png", "fig5b.png", "all.png"}
    assert Image.open(pictures[0]).size[0] > 800
    assert len(read_episodes(folders[0])) > 3
    # A later folder with one longer d2p run is drawn for d2p; the other models come from the table.
    longer = tmp_path / "longer"
    shutil.copytree(folders[3], run_folder(longer, "d2p", 0))
    runs = finished_runs([longer, root], 2, window=3)
    assert len(runs["d2p"]) == 1 and len(runs["none"]) == 2 and runs["d1"] == []

    written = fig4(folders[2], tmp_path / "fig4", steps=(5, 20))
    assert [p.name for p in written] == ["d2p-s0-step5.png", "d2p-s0-step20.png", "d2p-s0.mp4"]
    assert written[-1].stat().st_size > 1000


def test_a_kept_run_short_of_the_budget_without_checkpoints_is_refused_before_anything_trains(tmp_path: Path):
    from navga3c.experiments.sweep import plan_runs, run_folder

    kept = run_folder(tmp_path, "d2", 1)
    kept.mkdir(parents=True)
    (kept / "trained.json").write_text(json.dumps({"frames": 300, "updates": 5, "episodes": 2, "seconds": 9.0}))
    refused = r"d2-s1: holds a run of 300 frames without checkpoints, short of the budget of 400,"
    with pytest.raises(ValueError, match=refused):
        plan_runs(tmp_path, 2, 400, TINY, ("none", "d2"), lambda folder, seed: None)
    planned = plan_runs(tmp_path, 2, 300, TINY, ("none", "d2"), lambda folder, seed: None)
    assert [run.folder.name for run in planned] == ["none-s0", "d2-s0", "none-s1"], "at its own budget it is finished"


def test_table_cells_round_the_mean_to_the_place_of_the_spread():
    assert _mean_and_spread(np.array([171.0, 183.6])) == "177 ± 9"
    assert _mean_and_spread(np.array([0.0, 0.1])) == "0.050 ± 0.071"
    assert _mean_and_spread(np.array([40.0, 40.0002])) == "40.0 ± 0.0"
    assert _mean_and_spread(np.array([0.9281])) == "0.928"


def test_generalization_study_trains_on_procedural_maps_evaluates_held_out_and_summarises(tmp_path: Path):
    from navga3c.experiments.generalization import GENERALIZATION, RESULT_FILE, generalization
    from navga3c.experiments.studies import HeldOut, summarize_study, train_study

    root, held_out = tmp_path / "generalization", HeldOut({"maze": 1, "procedural": 1}, max_steps=30)
    validation = replace(GENERALIZATION.validation, families={VALIDATION: 1}, max_steps=30)  # small, same file
    study = replace(GENERALIZATION, validation=validation)
    trained, finished = train_study(study, root, 2, 300, TINY, ("none", "d2"), held_out=held_out)
    assert trained == 4 and [f.name for f in finished] == ["none-s0", "d2-s0", "none-s1", "d2-s1"]
    config = TrainConfig.load(root / "d2-s0" / "config.yaml")
    assert config.map == "procedural" and config.random_start and config.sim.randomize.enabled
    results = json.loads((root / "d2-s0" / RESULT_FILE).read_text())
    assert set(results) == {"maze", "procedural"} and results["procedural"]["episodes"] == 1
    assert json.loads((root / "d2-s0" / validation.result_file).read_text())[VALIDATION]["episodes"] == 1
    again = train_study(study, root, 2, 300, TINY, ("none", "d2"), held_out=held_out)
    assert again[0] == 0, "finished runs are skipped"
    table = generalization(finished, tmp_path / "table.md", held_out)
    assert "| d2-s0 | procedural (1 test maps) |" in table and "baseline: wall-follower" in table

    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "results.md").write_text("<!-- generated: generalization-study -->\n<!-- end: generalization-study -->\n")
    rows = summarize_study(study, root, 2, 300, ("none", "d2"), docs, held_out)
    assert [(r["preset"], r["seed"]) for r in rows] == [("none", 0), ("d2", 0), ("none", 1), ("d2", 1)]
    assert all(0 <= r["maze_success_rate"] <= 1 and r["procedural_collisions_per_km"] >= 0 for r in rows)
    table = (docs / "generalization-study.md").read_text()
    assert "| NavGA3C | 2 |" in table and "| NavGA3C+D2 | 2 |" in table and "| baseline: wall-follower | – |" in table
    assert "| NavGA3C+D2 better than NavGA3C, collisions/km | procedural |" in table
    assert table in (docs / "results.md").read_text()
    assert Image.open(docs / "figures" / "generalization.png").size[0] > 800
    with (docs / "runs.csv").open() as f:
        assert {r["study"] for r in csv.DictReader(f)} == {"generalization"}
    # A study whose baselines live in another study's folder reads them there and evaluates none anew.
    shared = tmp_path / "shared"
    shutil.move(root / "baselines", shared / "baselines")
    summarize_study(replace(study, baselines_root=shared), root, 2, 300, ("none", "d2"), docs, held_out)
    assert not (root / "baselines").exists() and (docs / "generalization-study.md").read_text() == table


def test_runs_csv_keeps_each_study_s_rows(tmp_path: Path):
    from navga3c.experiments.runs import write_study_rows

    path = tmp_path / "runs.csv"
    path.write_text("preset,seed,auc_reward\nnone,0,1.5\n")  # written before the study column: Table I's
    write_study_rows(path, "generalization", [{"preset": "d2", "seed": 0, "maze_success_rate": 0.5}], ())
    write_study_rows(path, "generalization", [{"preset": "d2", "seed": 1, "maze_success_rate": 0.7}], ())
    with path.open() as f:
        rows = list(csv.DictReader(f))
    studies = [(r["study"], r["preset"], r["seed"]) for r in rows]
    assert studies == [("table1", "none", "0"), ("generalization", "d2", "1")]
    assert rows[0]["maze_success_rate"] == "" and rows[1]["auc_reward"] == "" and rows[0]["auc_reward"] == "1.5"
    write_study_rows(path, "table1", [], ("preset", "seed", "auc_reward"))
    with path.open() as f:
        assert [r["study"] for r in csv.DictReader(f)] == ["generalization"]


def test_study_compares_each_preset_with_navga3c_and_with_the_preset_before_it():
    from navga3c.experiments.generalization import GENERALIZATION, STUDY_PRESETS
    from navga3c.experiments.studies import HeldOut, comparison_pairs, study_markdown

    assert comparison_pairs(STUDY_PRESETS) == [
        ("d2", "none"), ("d1d2", "none"), ("d1d2p", "none"), ("d1d2", "d2"), ("d1d2p", "d1d2"),
    ]  # fmt: skip
    success = {"none": 0.0, "d2": 0.3, "d1d2": 0.6, "d1d2p": 0.2}  # d1d2p below d1d2 by far more than the spread
    rows = [
        {"preset": preset, "seed": seed, "hours": 0.5, "maze_success_rate": rate + 0.01 * seed,
         "maze_collisions_per_km": 20.0 + seed, "maze_mean_coverage_cells": 25.0}
        for seed in range(3) for preset, rate in success.items()
    ]  # fmt: skip
    table = study_markdown(GENERALIZATION, rows, STUDY_PRESETS, {}, HeldOut({"maze": 1}), 1000)
    verdicts = {line.split(" | ")[0][2:]: line.split(" | ")[-1][:-2] for line in table.splitlines() if "better" in line}
    assert verdicts["NavGA3C+D1D2 better than NavGA3C+D2, success"] == "agrees"
    assert verdicts["NavGA3C+D1D2P better than NavGA3C+D1D2, success"] == "contradicts"
    assert verdicts["NavGA3C+D1D2P better than NavGA3C+D1D2, collisions/km"] == "within the spread"
    assert "NavGA3C+D1D2P better than NavGA3C+D2, success" not in verdicts
    assert "the run of each preset to use: none (no run has validation results)" in table


def test_the_kept_run_of_each_preset_is_chosen_on_validation_maps_alone():
    from navga3c.experiments.generalization import GENERALIZATION
    from navga3c.experiments.studies import chosen_runs

    def row(preset, seed, validation, test):
        return {"preset": preset, "seed": seed, "validation_success_rate": validation,
                "validation_collisions_per_km": 10.0 - seed, "validation_mean_coverage_cells": 30.0,
                "procedural_success_rate": test}  # fmt: skip

    rows = [row("d2", 0, 0.4, 0.9), row("d2", 1, 0.6, 0.1), row("d2", 2, 0.6, 0.2), row("none", 0, None, 1.0)]
    assert chosen_runs(GENERALIZATION, rows, ("none", "d2")) == {"d2": "d2-s2"}, "validation success, then fewer /km"


def test_the_pointnav_study_judges_by_spl_and_keeps_the_run_best_on_validation_spl():
    from navga3c.experiments.pointnav import POINTNAV
    from navga3c.experiments.studies import chosen_runs, study_markdown

    assert POINTNAV.settings["task"] == "pointnav" and POINTNAV.settings["max_steps"] == 1000
    assert TrainConfig(**POINTNAV.settings).random_start and sum(POINTNAV.held_out.families.values()) >= 50
    rows = [
        {"preset": preset, "seed": seed, "hours": 3.0, "validation_spl": spl, "validation_collisions_per_km": 2.0,
         "validation_success_rate": 0.9,
         "procedural_spl": spl, "procedural_collisions_per_km": 1.0, "procedural_success_rate": 0.9}
        for preset, seed, spl in (("d2", 0, 0.5), ("d2", 1, 0.7), ("d2", 2, 0.6), ("none", 0, 0.4))
    ]  # fmt: skip
    assert chosen_runs(POINTNAV, rows, ("none", "d2")) == {"none": "none-s0", "d2": "d2-s1"}
    table = study_markdown(POINTNAV, rows, ("none", "d2"), {}, POINTNAV.held_out.__class__({"procedural": 50}), 10)
    assert "| NavGA3C+D2 | 3 | 0.60 ± 0.10 | 1.0 ± 0.0 | 0.90 ± 0.00 |" in table
    assert "| NavGA3C+D2 better than NavGA3C, SPL | procedural |" in table and "stopping within 0.3 m" in table


def test_a_study_run_that_reaches_the_cap_of_hours_before_its_frames_is_finished_there(tmp_path: Path):
    from navga3c.experiments.pointnav import POINTNAV
    from navga3c.experiments.runs import trained_progress
    from navga3c.experiments.studies import HeldOut, study_markdown, study_rows, train_study
    from navga3c.experiments.sweep import plan_runs

    assert POINTNAV.hours == 3.0
    root, tiny = tmp_path / "study", HeldOut({VALIDATION: 1}, max_steps=30, file="pointnav-validation.json")
    held_out, cap, budget = replace(tiny, file="p.json"), 20 / 3600, 10**9
    study = replace(POINTNAV, validation=tiny, hours=cap)
    trained, finished = train_study(study, root, 1, budget, TINY, ("none",), held_out=held_out)
    frames, seconds = trained_progress(root / "none-s0")
    assert trained == 1 and [f.name for f in finished] == ["none-s0"], "stopped by the clock, then judged"
    assert 0 < frames < budget and seconds >= 20 and (root / "none-s0" / "model.pt").is_file()
    assert train_study(study, root, 1, budget, TINY, ("none",), held_out=held_out)[0] == 0, "finished at the cap"
    rows = study_rows(study, root, 1, budget, ("none",), held_out)
    assert [(row["preset"], row["frames"]) for row in rows] == [("none", frames)]
    table = study_markdown(study, rows, ("none",), {}, held_out, budget)
    assert f"(or {cap:g} hours of training, whichever came first); stopped by the clock: none-s0 ({frames:,})" in table
    # under a longer cap the run resumes with what is left of it as this sitting's time limit
    (resumed,) = plan_runs(root, 1, budget, TINY, ("none",), lambda folder, seed: None, hours=60 / 3600)
    assert resumed.done == frames and resumed.config.time_limit == pytest.approx(60 - seconds)
    assert plan_runs(root, 1, budget, TINY, ("none",), lambda folder, seed: None) != [], "no cap: not finished"


def test_the_pointnav_study_draws_its_runs_learning_curves_and_episodes_of_each_preset_s_chosen_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    from navga3c.experiments.pointnav import POINTNAV, study_figures
    from navga3c.experiments.studies import HeldOut, train_study

    root, tiny = tmp_path / "pointnav-study", HeldOut({VALIDATION: 1}, max_steps=30, file="pointnav-validation.json")
    study = replace(POINTNAV, validation=tiny)
    trained, finished = train_study(study, root, 1, 300, TINY, ("none", "d2"), held_out=replace(tiny, file="p.json"))
    assert trained == 2 and [f.name for f in finished] == ["none-s0", "d2-s0"]
    rows = [{"preset": preset, "seed": 0, "validation_spl": 0.1, "validation_collisions_per_km": 9.0,
             "validation_success_rate": 0.0} for preset in ("none", "d2")]  # fmt: skip
    figures = study_figures(rows, root, ("none", "d2"), tmp_path / "figures")
    names = ["pointnav-study-curves.png", "pointnav-study-episodes-none.png", "pointnav-study-episodes-d2.png"]
    assert [figure.name for figure in figures] == names
    assert all(Image.open(figure).size[0] > 300 for figure in figures)
    assert study_figures([], root, ("none", "d2"), tmp_path / "later") == [], "no run is in the table yet"
    # a clone keeps the study's results, not its runs' weights: that run's pictures stay as they were
    shutil.rmtree(root / "d2-s0" / "checkpoints")
    (root / "d2-s0" / "model.pt").unlink()
    before = figures[2].read_bytes()
    assert [figure.name for figure in study_figures(rows, root, ("none", "d2"), tmp_path / "figures")] == names[:2]
    assert "d2-s0 has no weights here to drive" in capsys.readouterr().err and figures[2].read_bytes() == before


def test_a_pointnav_episode_picture_says_how_the_episode_ended():
    from navga3c.experiments.pointnav import _caption

    episode = {"map": "procedural-6", "spl": 0.0, "path_m": 10.0, "success": 0.0, "collided": False,
               "stopped": True, "goal_distance_m": 1.24}  # fmt: skip
    assert _caption(episode) == "procedural-6: stopped 1.2 m short, SPL 0.00, 10.0 m"
    assert _caption({**episode, "stopped": False}).startswith("procedural-6: time-out 1.2 m short")
    assert _caption({**episode, "collided": True}).startswith("procedural-6: collision,")
    assert _caption({**episode, "success": 1.0, "spl": 0.9}).startswith("procedural-6: success, SPL 0.90")


def test_a_study_figure_draws_any_number_of_baselines(tmp_path: Path):
    from navga3c.experiments.plots import plot_study

    rows = [{"preset": "none", "seed": seed, "maze_spl": 0.5 + seed / 10} for seed in range(3)]
    baselines = {name: {"maze": {"spl": value}} for name, value in (("a", 0.9), ("b", 0.5), ("c", 0.2), ("d", 0.0))}
    out = plot_study(rows, ("none", "d2"), ["maze"], baselines, tmp_path / "study.png", {"spl": "SPL"})
    assert Image.open(out).size[0] > 800


def test_learning_curves_of_pointnav_runs_add_success_and_spl(tmp_path: Path):
    from navga3c.experiments.plots import plot_runs

    rng = np.random.default_rng(0)

    def run(name: str, goal: bool) -> Path:
        folder = tmp_path / name
        folder.mkdir()
        with (folder / "episodes.csv").open("w", newline="") as f:
            out = csv.writer(f)
            out.writerow(["episode", "frames", "seconds", "robot", "reward", "path_m", "max_displacement_m",
                          "coverage_cells", "collided", "steps"] + (["success", "spl"] if goal else []))  # fmt: skip
            for i in range(300):
                reached = int(rng.random() < i / 300)
                row = [i + 1, 100 * i, i / 2, 0, rng.normal(), 3.0, 2.0, 5, 1 - reached, 300]
                out.writerow(row + ([reached, 0.8 * reached] if goal else []))
        return folder

    goal = Image.open(plot_runs([run("a", True), run("b", True)], tmp_path / "goal.png", window=20))
    wander = Image.open(plot_runs([run("c", False)], tmp_path / "wander.png", window=20))
    mixed = Image.open(plot_runs([tmp_path / "a", tmp_path / "c"], tmp_path / "mixed.png", window=20))
    assert goal.height == round(wander.height * 4 / 3), "a row each for success and SPL instead of coverage"
    assert mixed.height == wander.height, "runs of both tasks share the wander rows"
