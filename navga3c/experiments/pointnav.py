"""``navga3c experiment pointnav``: does depth (D1, D2) or position (P) help a camera-only robot find its way
to a goal on maps it never trained on? The paper's question on the PointNav task (docs/pointnav.md).

The study (:data:`POINTNAV`, run by :mod:`navga3c.experiments.studies`): NavGA3C, +D2, +D1D2 and +D1D2P ×
seeds, one frame budget for all, trained on procedural training maps with domain randomization and random
starts into ``experiments/pointnav/<preset>-s<seed>/``; each run is judged on the 20 procedural
validation maps (every choice) and, once, on the held-out set: 50 procedural test maps, 25 episodes on
``maze`` and 25 on ``office``, all of at most 1,000 steps; the shortest-path oracle, the dynamic-window
planner, straight-to-goal and random as reference rows. Success, SPL and collisions per km, mean ± s.d.
over seeds.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from navga3c.envs.pointnav import PointNavConfig
from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION
from navga3c.evaluation.evaluate import evaluate
from navga3c.evaluation.pictures import LastViews, tiled
from navga3c.experiments.plots import plot_goal_curve
from navga3c.experiments.report import embed_generated
from navga3c.experiments.studies import (
    CHECKPOINT_CURVE,
    SEED,
    HeldOut,
    Study,
    baseline_results,
    checkpoint_curve,
    keep_checkpoint,
    run_results,
)
from navga3c.ga3c.checkpoint import FINAL_WEIGHTS
from navga3c.ga3c.config import TASK_SETTINGS, TrainConfig, merged
from navga3c.ga3c.run_folder import RunFolder

POINTNAV_STEPS = TASK_SETTINGS["pointnav"]["max_steps"]
SETTINGS: dict[str, Any] = merged(
    TASK_SETTINGS["pointnav"],
    {"task": "pointnav", "map": PROCEDURAL, "sim": {"randomize": {"enabled": True}}},
)


def _success_note(rows: list[dict[str, Any]]) -> str:
    return (
        f"success: stopping within {PointNavConfig().success_radius} m of the goal (geodesic); SPL: success × "
        "shortest / max(path, shortest)."
    )


POINTNAV = Study(
    name="pointnav",
    settings=SETTINGS,
    presets=("none", "d2", "d1d2", "d1d2p"),
    held_out=HeldOut({PROCEDURAL: 50, "maze": 25, "office": 25}, POINTNAV_STEPS, file="pointnav.json"),
    validation=HeldOut({VALIDATION: 20}, POINTNAV_STEPS, file="pointnav-validation.json"),
    metrics={
        "spl": ("SPL", True, 2),
        "collisions_per_km": ("collisions/km", False, 1),
        "success_rate": ("success", True, 2),
    },  # fmt: skip
    baselines=("oracle", "dwa", "straight-to-goal", "random"),
    task="pointnav",
    footnote=_success_note,
)


KEPT_FILE = "kept.json"  # what keep_run chose, on the validation maps


def greedy_set(held_out: HeldOut) -> HeldOut:
    """The same maps, the policy taking its most likely action, results in their own file."""
    return replace(held_out, greedy=True, file=f"{Path(held_out.result_file).stem}-greedy.json")


def keep_run(run_dir: Path, checkpoints: list[Path], root: Path, figure: Path, study: Study = POINTNAV) -> Path:
    """Keep a PointNav run trained outside the study's frame budget (one sitting, ``--minutes``), every choice
    made on the validation maps: each of ``checkpoints`` judged there, the best (SPL, then collisions/km)
    made its ``model.pt``; then sampled against most likely actions, the better by SPL. The run is copied
    without checkpoints into ``root/<preset>-s<seed>`` and judged there once on the held-out set in the
    chosen way; ``KEPT_FILE`` records the choices; ``figure``: SPL and success against minutes of training.
    The kept folder."""
    config = TrainConfig.load(RunFolder(run_dir).config)
    if config.task != "pointnav":
        raise ValueError(f"{run_dir}: a {config.task} run, not a PointNav one")
    if not checkpoints:
        raise ValueError(f"{run_dir}: no checkpoints to choose from")
    curve = checkpoint_curve(run_dir, study, checkpoints)
    chosen = keep_checkpoint(run_dir, study, curve, {c.name: c for c in checkpoints})
    kept = root / f"{config.model}-s{config.seed}"
    kept.mkdir(parents=True, exist_ok=True)
    for name in ("config.yaml", "episodes.csv", "trained.json", FINAL_WEIGHTS, CHECKPOINT_CURVE):
        shutil.copy2(run_dir / name, kept / name)
    key = next(iter(study.metrics))
    validation = {
        mode: float(np.mean([m[key] for m in run_results(kept, held_out).values()]))
        for mode, held_out in (("sampled", study.validation), ("greedy", greedy_set(study.validation)))
    }
    greedy = validation["greedy"] > validation["sampled"]
    run_results(kept, greedy_set(study.held_out) if greedy else study.held_out)
    choice = {"checkpoint": chosen, "greedy": greedy, f"validation_{key}": validation}
    (kept / KEPT_FILE).write_text(json.dumps(choice, indent=2))
    plot_goal_curve(kept, curve, chosen, figure)
    return kept


def pooled(families: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The metrics over all of a held-out set's episodes: success, SPL, soft SPL and steps weighted by each
    family's episodes, collisions per km as all collisions over all kilometres driven."""
    n = {family: metrics["episodes"] for family, metrics in families.items()}
    total = sum(n.values())

    def mean(key: str) -> float:
        return sum(metrics[key] * n[family] for family, metrics in families.items()) / total

    km = sum(metrics["mean_path_m"] * n[family] for family, metrics in families.items()) / 1000
    collisions = sum(metrics["collision_rate"] * n[family] for family, metrics in families.items())
    return {"episodes": total, **{key: mean(key) for key in ("success_rate", "spl", "soft_spl", "mean_steps")},
            "collisions_per_km": collisions / km if km else 0.0}  # fmt: skip


def pointnav_markdown(rows: dict[str, dict[str, dict[str, Any]]], held_out: HeldOut) -> str:
    """One line per policy (a run or a baseline) and map family, and its line over all the held-out episodes."""
    lines = [
        "| policy | maps | success | SPL | soft SPL | collisions/km | steps |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for name, families in rows.items():
        for family, m in [*families.items(), ("all", pooled(families))]:
            success = f"{m['success_rate']:.2f}"
            if "success_rate_ci95" in m:
                low, high = m["success_rate_ci95"]
                success += f" ({low:.2f}–{high:.2f})"
            label = f"**all** ({m['episodes']})" if family == "all" else f"{family} ({m['episodes']})"
            lines.append(f"| {name} | {label} | {success} | {m['spl']:.3f} | {m['soft_spl']:.3f} | "
                         f"{m['collisions_per_km']:.1f} | {m['mean_steps']:.0f} |")  # fmt: skip
    acting = "its most likely action, as chosen on the validation maps" if held_out.greedy else "sampled actions"
    lines += ["", f"Held-out episodes of at most {held_out.max_steps} steps from random starts to goals 2–10 m away "
              f"(geodesic); a run takes {acting}; in brackets the 95% interval of the success rate; "
              f"{_success_note([])}"]  # fmt: skip
    return "\n".join(lines) + "\n"


def episode_pictures(kept: Path, study: Study, family: str, episodes: int, out: Path) -> Path:
    """Top-down pictures of the kept run's first ``episodes`` held-out episodes on ``family`` (the same starts
    and goals it was judged on, the chosen way to act): path, goal, shortest path, a collision marked."""
    greedy = json.loads((kept / KEPT_FILE).read_text())["greedy"]
    recorder = LastViews()
    metrics = evaluate(kept, episodes, greedy=greedy, random_start=True, seed=SEED, map=family,
                       max_steps=study.held_out.max_steps, write=False, recorder=recorder)  # fmt: skip
    views = []
    for index, episode in enumerate(metrics["per_episode"]):
        outcome = "success" if episode["success"] else ("collision" if episode["collided"] else "no success")
        caption = f"{episode['map']}: {outcome}, SPL {episode['spl']:.2f}, {episode['path_m']:.1f} m"
        views.append((caption, recorder.views[index]))
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(tiled(views)).save(out)
    return out


def kept_summary(kept: Path, root: Path, docs: Path, study: Study = POINTNAV) -> str:
    """The kept run's held-out table beside the baselines' (``docs/pointnav-run.md``, put into ``results.md``
    where it has the section) and pictures of its first eight episodes on the procedural test maps
    (``docs/figures/pointnav-episodes.png``); the table."""
    greedy = json.loads((kept / KEPT_FILE).read_text())["greedy"]
    held_out = greedy_set(study.held_out) if greedy else study.held_out
    mode = " (most likely action)" if greedy else ""
    rows = {kept.name + mode: run_results(kept, held_out)}
    rows |= {
        f"baseline: {name}": baseline_results(name, root, study.held_out, task="pointnav") for name in study.baselines
    }
    table = pointnav_markdown(rows, held_out)
    (docs / "pointnav-run.md").write_text(table)
    embed_generated(docs / "results.md", {"pointnav-run": docs / "pointnav-run.md"})
    episode_pictures(kept, study, PROCEDURAL, 8, docs / "figures" / "pointnav-episodes.png")
    return table
