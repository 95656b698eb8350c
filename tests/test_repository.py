"""What the repository carries (docs/architecture.md, "What the repository keeps"): a size budget, weights only
where weights.json lists them, no per-step trajectories, kept episode logs compressed, and every picture the docs
show."""

import hashlib
import json
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREE_BUDGET_BYTES = 60 * 10**6  # 60 MB, as `git ls-files -z | xargs -0 du -cb` counts
FILE_LIMIT_BYTES = 7 * 10**6


def tracked() -> list[Path]:
    try:
        listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in listing.decode().split("\0") if name and (ROOT / name).is_file()]


def test_the_tracked_tree_fits_its_budget_and_no_file_is_large():
    sizes = {path.relative_to(ROOT).as_posix(): path.stat().st_size for path in tracked()}
    largest = sorted(sizes.items(), key=lambda item: -item[1])[:5]
    assert sum(sizes.values()) <= TREE_BUDGET_BYTES, f"{sum(sizes.values()) / 1e6:.1f} MB tracked; largest {largest}"
    assert max(sizes.values()) <= FILE_LIMIT_BYTES, f"over 7 MB: {largest[0]}"


def test_weights_are_kept_exactly_where_the_manifest_lists_them():
    manifest = json.loads((ROOT / "weights.json").read_text())["weights"]
    kept = {path.relative_to(ROOT).as_posix() for path in tracked() if path.name == "model.pt"}
    assert kept == {entry["file"] for entry in manifest}
    for entry in manifest:
        data = (ROOT / entry["file"]).read_bytes()
        assert len(data) == entry["bytes"] and hashlib.sha256(data).hexdigest() == entry["sha256"], entry["file"]
        assert entry["command"] and entry["result"] and entry["used_by"]


def test_no_per_step_trajectories_are_tracked_and_kept_runs_episode_logs_are_compressed():
    trajectories = [path for path in tracked() if "-trajectories.csv" in path.name]
    assert not trajectories, f"per-step trajectories stay in their run folders: {trajectories[:3]}"
    kept_runs = [path for path in tracked() if path.relative_to(ROOT).parts[0] == "experiments"]
    plain = [path for path in kept_runs if path.name == "episodes.csv"]
    assert not plain, f"compress with navga3c.experiments.runs.compress_logs: {plain[:3]}"


def test_every_picture_and_video_the_docs_link_exists():
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+\.(?:png|gif|mp4|webp))\)", doc.read_text()):
            assert (doc.parent / target).is_file(), f"{doc.relative_to(ROOT)} links {target}"
