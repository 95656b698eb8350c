"""Procedural maps: deterministic, valid map files, every free cell reachable, different for each seed."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.experiments.runs import read_episodes
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C
from navga3c.sim.map_sources import MapSource
from navga3c.sim.maps import load_map, parse_map
from navga3c.sim.procedural import CELL_SIZE, GeneratorConfig, generate, generate_text, reachable


def test_two_hundred_seeds_generate_load_are_reachable_and_differ():
    grids = set()
    for seed in range(200):
        world = parse_map(generate_text(seed), source=f"seed {seed}")  # the map format, as a file holds it
        free = world.free_mask()
        assert reachable(free, world.start_cell)[free].all(), f"seed {seed}: a free cell cut off from the start"
        assert 8 <= world.width <= 20 and 8 <= world.height <= 20
        grids.add(world.grid)
    assert len(grids) == 200
    assert generate_text(17) == generate_text(17), "the same seed gives the same map"


def test_corridors_have_the_documented_widths():
    config = GeneratorConfig(min_corridor_m=1.2, max_corridor_m=1.2, room_chance=0.0)
    world = generate(5, config)
    free = world.free_mask()
    widths = []  # lengths of free runs across horizontal corridors, read down each column
    for c in range(world.cols):
        run = 0
        for r in range(world.rows):
            run = run + 1 if free[r, c] else 0
            if run and (r + 1 == world.rows or not free[r + 1, c]):
                widths.append(run)
    narrowest = min(widths)
    assert narrowest * CELL_SIZE == pytest.approx(1.2), "no corridor narrower than the setting"
    assert np.median(widths) * CELL_SIZE <= 1.6


def test_bad_settings_are_clear_errors(tmp_path: Path):
    with pytest.raises(ValidationError, match="min_size_m 15.0 is above max_size_m 10.0"):
        GeneratorConfig(min_size_m=15, max_size_m=10)
    with pytest.raises(ValidationError, match="cannot hold two"):
        GeneratorConfig(min_size_m=4, max_size_m=4, max_corridor_m=2.0)
    result = subprocess.run([sys.executable, "-m", "navga3c", "maps", "generate", "--seed", "1", "--set", "loops=2"],
                            capture_output=True, text=True)  # fmt: skip
    assert result.returncode == 2 and "loops" in result.stderr and "Traceback" not in result.stderr


def test_a_generated_map_file_is_driven_like_any_other(tmp_path: Path):
    path = tmp_path / "p.yaml"
    result = subprocess.run([sys.executable, "-m", "navga3c", "maps", "generate", "--seed", "42", "--out", str(path)],
                            capture_output=True, text=True)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert load_map(path).grid == generate(42).grid
    env = MujocoNavEnv(path, image_size=16)
    obs, info = env.reset(seed=0)
    assert not info["collision"] and obs["rgb"].std() > 5
    env.close()


def test_training_over_procedural_maps(tmp_path: Path):
    run = tmp_path / "run"
    config = TrainConfig(map="procedural", map_every=1, frames=400, image_size=24, agents=1, robots_per_agent=2,
                         unroll=10, max_steps=30, random_start=True)  # fmt: skip
    assert "frame budget" in GA3C(config, run).run()
    assert len(read_episodes(run)) >= 4


def test_a_map_list_with_a_bad_file_is_one_clear_error_before_anything_starts(tmp_path: Path):
    good = tmp_path / "maps"
    good.mkdir()
    (good / "a.yaml").write_text(generate_text(1001))
    (good / "b.yaml").write_text("name: b\n")
    for spec in (f"corridor,{tmp_path / 'missing.yaml'}", str(good)):
        command = [sys.executable, "-m", "navga3c", "train", "--map", spec, "--run-dir", str(tmp_path / "run")]
        result = subprocess.run(command, capture_output=True, text=True, timeout=60)
        lines = (result.stdout + result.stderr).strip().splitlines()
        assert result.returncode != 0 and len(lines) <= 5, lines
        assert "missing.yaml: no such map file" in lines[-1] or "b.yaml: missing key" in lines[-1], lines[-1]
        assert not (tmp_path / "run").exists()
    drawn = MapSource(f"corridor, {good / 'a.yaml'}").draw(np.random.default_rng(0))
    assert drawn.name in ("corridor", "procedural-1001")


def test_training_validation_and_test_maps_are_disjoint_and_validation_maps_are_evaluated_one_each():
    from navga3c.evaluation.evaluate import evaluate_baseline
    from navga3c.sim.map_sources import FIRST_TRAINING_SEED
    from navga3c.sim.procedural import TEST_SEEDS, VALIDATION_SEEDS

    assert TEST_SEEDS.stop <= VALIDATION_SEEDS.start and VALIDATION_SEEDS.stop <= FIRST_TRAINING_SEED
    source = MapSource("procedural")
    drawn = {int(source.draw(np.random.default_rng(i)).name.split("-")[1]) for i in range(50)}
    assert min(drawn) >= FIRST_TRAINING_SEED, "training never draws a test or validation map"
    metrics = evaluate_baseline("spin", None, map="validation", episodes=2, random_start=True, max_steps=5)
    assert [e["map"] for e in metrics["per_episode"]] == ["procedural-1000", "procedural-1001"]
    with pytest.raises(ValueError, match="1000 validation maps"):
        evaluate_baseline("spin", None, map="validation", episodes=1001)
