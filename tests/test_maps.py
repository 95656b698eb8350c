from pathlib import Path

import pytest

from navga3c.envs.topdown import map_image
from navga3c.sim.maps import MapError, load_map, parse_map, shipped_maps

GOOD = """name: tiny
cell_size: 0.5
wall_height: 1.0
legend:
  A: [1, 0, 0]
  B: [0, 0, 1]
grid: |
  AAAAA
  A.>.B
  A...B
  BBBBB
"""


def test_shipped_maps_load_and_draw():
    assert {"corridor", "maze", "office"} <= set(shipped_maps())
    for name in shipped_maps():
        world = load_map(name)
        assert world.is_free(*world.start_cell)
        assert world.wall_boxes()
        picture = map_image(world)
        assert picture.shape == (world.rows * 12, world.cols * 12, 3)


def test_corridor_matches_paper_scale():
    world = load_map("corridor")
    assert world.width == pytest.approx(10.0) and world.height == pytest.approx(10.0)
    assert len(set(world.legend.values())) >= 6, "walls of distinct colours"


def test_wall_boxes_cover_exactly_the_wall_cells():
    world = parse_map(GOOD)
    area = sum((b.x1 - b.x0) * (b.y1 - b.y0) for b in world.wall_boxes())
    walls = sum(not world.is_free(r, c) for r in range(world.rows) for c in range(world.cols))
    assert area == pytest.approx(walls * world.cell_size**2)
    assert world.start_pose == (pytest.approx(1.25), pytest.approx(1.25), 0.0)


def test_load_by_path(tmp_path: Path):
    path = tmp_path / "tiny.yaml"
    path.write_text(GOOD)
    assert load_map(path).name == "tiny"
    assert load_map(str(path)).cols == 5


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (GOOD.replace("  A...B\n", "  A..B\n"), "line 10: row 2 has 4 cells, row 0 has 5"),
        (GOOD.replace("  A...B\n", "  A.Q.B\n"), "line 10: column 2: character 'Q' is not in the legend"),
        (GOOD.replace(">", "."), "no start cell"),
        (GOOD.replace("A...B", "A..<B"), "line 10: second start cell"),
        (GOOD.replace("  A...B\n", "  ....B\n"), "line 10: column 0: free cell on the map's edge"),
        (GOOD.replace("cell_size: 0.5", "cell_size: -1"), "line 2: cell_size must be a positive number"),
        (GOOD.replace("  B: [0, 0, 1]", "  B: [0, 0, 2]"), "line 6: colour of 'B'"),
        (GOOD.replace("name: tiny\n", ""), "missing key 'name'"),
        (GOOD + "colour: red\n", "line 12: unknown key 'colour'"),
        ("name: [unclosed\n", "not valid YAML"),
    ],
)
def test_bad_map_files_name_file_line_and_problem(tmp_path: Path, text: str, message: str):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(MapError) as err:
        load_map(path)
    assert str(path) in str(err.value)
    assert message in str(err.value)


def test_unknown_map_name_lists_shipped_maps():
    with pytest.raises(MapError, match="unknown map 'nowhere': shipped maps are corridor"):
        load_map("nowhere")
    with pytest.raises(MapError, match="no such map file"):
        load_map("missing/file.yaml")
