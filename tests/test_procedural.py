"""Procedural maps: deterministic, valid map files, every free cell reachable, different for each seed."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.evaluation.episodes import map_blocks
from navga3c.experiments.runs import read_episodes
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C
from navga3c.sim.map_sources import FIRST_TRAINING_SEED, MapSource, procedural_families
from navga3c.sim.maps import MapError, load_map, parse_map
from navga3c.sim.procedural import (
    ALL_FAMILIES,
    CELL_SIZE,
    FAMILIES,
    GeneratorConfig,
    generate,
    generate_text,
    reachable,
    start_cell,
)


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


def _one_cell_wide_mask(free: np.ndarray) -> np.ndarray:
    """Free cells with walls on both sides along a row or a column (gaps 0.4 m wide), over the inner cells."""
    inner = free[1:-1, 1:-1]
    across = inner & ~free[1:-1, :-2] & ~free[1:-1, 2:]
    along = inner & ~free[:-2, 1:-1] & ~free[2:, 1:-1]
    return across | along


def _one_cell_wide(free: np.ndarray) -> int:
    return int(_one_cell_wide_mask(free).sum())


def _widths(free: np.ndarray) -> set[int]:
    """Lengths of the runs of free cells along every row and column."""
    runs: set[int] = set()
    for line in [*free, *free.T]:
        edges = np.flatnonzero(np.diff(np.concatenate([[0], line.astype(np.int8), [0]])))
        runs.update((edges[1::2] - edges[::2]).tolist())
    return runs


FEW_SLOTS = {95, 168}  # test seeds whose corridors leave too few walls three cells deep (docs/maps.md)


def test_two_hundred_seeds_of_every_family_load_are_reachable_and_of_their_own_kind():
    few_slots = set()
    for seed in range(200):
        texts = {family: generate_text(seed, GeneratorConfig(family=family)) for family in FAMILIES}
        maps = {family: parse_map(text, source=f"{family} seed {seed}") for family, text in texts.items()}
        assert maps["corridors"].name == f"procedural-{seed}" and maps["halls"].name == f"procedural-halls-{seed}"
        free = {family: world.free_mask() for family, world in maps.items()}
        for family, world in maps.items():
            assert reachable(free[family], world.start_cell)[free[family]].all(), f"{family} seed {seed}: cut off"
        assert _one_cell_wide(free["corridors"]) == 0, "slots only where the family says"
        if _one_cell_wide(free["slots"]) < 3:
            few_slots.add(seed)
        assert all(_one_cell_wide(free[f]) == 0 for f in ("halls", "mixed")), "no gap is too narrow"
        inside = _one_cell_wide_mask(free["rooms"])[1:-1, 1:-1]  # but a room cut to a sliver by the map's edge
        assert not inside.any(), f"rooms seed {seed}: a gap too narrow inside the building"
        hall = free["halls"][1:-1, 1:-1]
        assert 0.8 < hall.mean() < 1.0, "a hall: open, with pillars and blocks in it"
        assert 2 in _widths(free["mixed"]) and max(_widths(free["mixed"])) >= 5, "narrow and wide corridors"
        assert re.search(r"\d+ rooms, \d+ doorways 0\.8 m wide", texts["rooms"]), texts["rooms"].splitlines()[0]
        assert _one_cell_wide(free["mazes"]) == 0 and max(_widths(free["mazes"])) >= 7, "1.2 m passages, joined"
    assert few_slots == FEW_SLOTS, "every other slots map has at least three slots"
    assert generate_text(3, GeneratorConfig(family="halls")) == generate_text(3, GeneratorConfig(family="halls"))


def test_two_hundred_mazes_of_each_seed_range_are_mazes_of_the_shipped_kind():
    """Passages three cells (1.2 m) wide between one-cell walls on a pitch of four cells, as the shipped maze;
    a spanning tree of the maze's cells, so with no loops every pair of cells has one way between them."""
    for seed in [*range(100), *range(1000, 1100)]:  # test and validation seeds
        world = generate(seed, GeneratorConfig(family="mazes"))  # checks that every free cell is reachable
        free = world.free_mask()
        assert 8.4 <= world.width <= 20 and 8.4 <= world.height <= 20
        assert _widths(free) <= {3, *range(7, 80, 4)}, f"seed {seed}: runs of whole passages only"

    def walls_all_joined(free: np.ndarray) -> bool:
        """Whether every wall cell is joined to the outer wall: the free space has no island of wall in it,
        so it has no loop."""
        walls = np.pad(np.pad(~free, 1, constant_values=True), 1, constant_values=False)
        return bool(reachable(walls, (1, 1))[walls].all())

    for seed in range(10):
        perfect = GeneratorConfig(family="mazes", maze_loop_chance=0.0)
        assert walls_all_joined(generate(seed, perfect).free_mask()), f"seed {seed}: a perfect maze, no loop"
        assert ", 0 loops." in generate_text(seed, perfect).splitlines()[0]
    loops = GeneratorConfig(family="mazes", maze_loop_chance=1.0)
    assert not walls_all_joined(generate(5, loops).free_mask()), "every wall opened: posts stand alone"
    assert generate(5, GeneratorConfig(family="mazes")).name == "procedural-mazes-5"


def test_a_sliver_room_at_the_map_edge_gets_a_doorway():
    """Seeds whose last row or column of rooms is too short for a doorway (test, validation, training)."""
    for seed in (62, 1037, 2203):
        world = generate(seed, GeneratorConfig(family="rooms"))  # checks that every free cell is reachable
        assert _one_cell_wide(world.free_mask()) > 0, "the sliver is there, joined to the rest"


def test_family_map_arguments_train_on_training_seeds_and_evaluate_on_held_out_ones():
    rng = np.random.default_rng(0)
    halls = MapSource("procedural:halls")
    drawn = [halls.draw(rng).name for _ in range(5)]
    assert all(n.startswith("procedural-halls-") and int(n.rsplit("-", 1)[1]) >= FIRST_TRAINING_SEED for n in drawn)
    mixture = {MapSource("procedural:all").draw(rng).name.split("-")[1] for _ in range(40)}
    assert {"slots", "halls", "rooms", "mixed"} <= mixture, "procedural:all draws every family"
    assert "mazes" not in mixture, "but the mazes: runs trained on procedural:all before them mean what they meant"
    assert procedural_families("procedural:all+mazes") == (*ALL_FAMILIES, "mazes") == FAMILIES
    assert procedural_families("procedural:corridors+mazes+corridors") == ("corridors", "mazes")
    joined = {MapSource("procedural:corridors+mazes").draw(rng).name.split("-")[1] for _ in range(20)}
    assert "mazes" in joined and joined - {"mazes"} and all(n.isdigit() for n in joined - {"mazes"}), joined
    blocks = map_blocks("validation:slots", 3)
    assert [world.name for world, _ in blocks] == [f"procedural-slots-{s}" for s in (1000, 1001, 1002)]
    mazes = [world.name for world, _ in map_blocks("validation:mazes", 2)]
    assert mazes == ["procedural-mazes-1000", "procedural-mazes-1001"]
    assert [world.name for world, _ in map_blocks("procedural:rooms", 2)] == [
        "procedural-rooms-0",
        "procedural-rooms-1",
    ]
    with pytest.raises(MapError, match="no procedural family 'caves': choose corridors, slots, halls, rooms, mixed, m"):
        MapSource("procedural:caves")
    with pytest.raises(MapError, match="no procedural family 'caves'"):
        MapSource("procedural:all+caves")
    with pytest.raises(ValueError, match="evaluate one family at a time"):
        map_blocks("procedural:all", 2)


def test_a_map_of_corridors_two_cells_wide_still_gets_a_start():
    """No cell of a corridor two cells wide has eight free neighbours: the start is one of the most open cells."""
    free = np.zeros((12, 12), dtype=bool)
    free[2:4, 2:10] = True  # a corridor along a row, two cells wide
    free[2:10, 8:10] = True  # and one down a column
    r, c, arrow = start_cell(free, np.random.default_rng(0))
    assert free[r, c] and free[r - 1 : r + 2, c - 1 : c + 2].sum() == 8, "a corner cell: 8 of its 9 are free"
    assert arrow in "^>v<"
