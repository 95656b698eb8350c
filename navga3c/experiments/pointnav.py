"""``navga3c experiment pointnav``: does depth (D1, D2) or position (P) help a camera-only robot find its way
to a goal on maps it never trained on? The paper's question on the PointNav task (docs/pointnav.md).

The study (:data:`POINTNAV`, run by :mod:`navga3c.experiments.studies`): NavGA3C, +D2, +D1D2 and +D1D2P ×
seeds, one frame budget for all (a run that has not trained it after three hours, as one stuck in a collapse,
stops there and is judged as it stands), trained on procedural training maps with domain randomization and
random starts into ``experiments/pointnav-study/<preset>-s<seed>/`` (:data:`STUDY_ROOT`); each run is judged
on the 20 procedural validation maps (every choice) and, once, on the held-out set: 50 procedural test maps,
25 episodes on ``maze`` and 25 on ``office``, all of at most 1,000 steps; the shortest-path oracle, the
dynamic-window planner, straight-to-goal and random as reference rows. Success, SPL and collisions per km,
mean ± s.d. over seeds. The runs trained by the clock and kept with ``--keep`` (:func:`kept_summary`) are in
``experiments/pointnav/`` (:data:`KEPT_ROOT`), beside the baselines both share.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navga3c.envs.pointnav import PointNavConfig
from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION
from navga3c.experiments.keeping import acting_mark, episode_pictures, kept_curve, kept_held_out, kept_runs
from navga3c.experiments.plots import GOAL_PANELS, plot_checkpoint_curves, plot_runs
from navga3c.experiments.report import embed_generated
from navga3c.experiments.studies import HeldOut, Study, baseline_results, chosen_runs, run_results
from navga3c.experiments.sweep import run_folder
from navga3c.ga3c.config import TASK_SETTINGS, merged

GREEDY_MARK = "most likely action"  # beside a run that acts so on the held-out set
POINTNAV_STEPS = TASK_SETTINGS["pointnav"]["max_steps"]
STUDY_ROOT = Path("experiments/pointnav-study")  # the study's runs, <preset>-s<seed>
KEPT_ROOT = Path("experiments/pointnav")  # runs trained by the clock and kept (--keep), and the baselines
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
    baselines_root=KEPT_ROOT,
    hours=3.0,  # the bar's training time: a run stuck in a collapse is judged where it stands after it
)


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


def pointnav_markdown(rows: dict[str, dict[str, dict[str, Any]]], max_steps: int) -> str:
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
    lines += ["", f"Held-out episodes of at most {max_steps} steps from random starts to goals 2–10 m away "
              "(geodesic); each run acts as chosen on the validation maps: by its most likely action where marked "
              f"so, else by sampled actions; in brackets the 95% interval of the success rate; "
              f"{_success_note([])}"]  # fmt: skip
    return "\n".join(lines) + "\n"


def study_figures(rows: list[dict[str, Any]], root: Path, presets: tuple[str, ...], figures: Path) -> list[Path]:
    """Beside the study's table (``rows``, :func:`navga3c.experiments.studies.summarize_study`): the learning
    curves of the runs in its rows (reward, success, SPL and the crash rate of their training episodes against
    frames and minutes, ``pointnav-study-curves.png``) and, for the run of each preset chosen on the validation
    maps, pictures of its first eight procedural test-map episodes (``pointnav-study-episodes-<preset>.png``,
    left as they were where that run's weights are not here); nothing while no row is in."""
    runs = [run_folder(root, row["preset"], row["seed"]) for row in rows]
    if not runs:
        return []
    written = [plot_runs(runs, figures / "pointnav-study-curves.png", window=200)]
    for preset, run in chosen_runs(POINTNAV, rows, presets).items():
        out = figures / f"pointnav-study-episodes-{preset}.png"
        if (pictures := episode_pictures(root / run, POINTNAV.held_out, PROCEDURAL, 8, out, _caption)) is not None:
            written.append(pictures)
    return written


def _caption(episode: dict[str, Any]) -> str:
    if episode["success"] or episode["collided"]:
        outcome = "success" if episode["success"] else "collision"
    else:
        outcome = f"{'stopped' if episode['stopped'] else 'time-out'} {episode['goal_distance_m']:.1f} m short"
    return f"{episode['map']}: {outcome}, SPL {episode['spl']:.2f}, {episode['path_m']:.1f} m"


def kept_summary(kept: Path, root: Path, docs: Path, study: Study = POINTNAV) -> str:
    """Every run kept under ``root`` on the held-out set beside the baselines (``docs/pointnav-run.md``, put into
    ``results.md`` where it has the section), their checkpoints on the validation maps against minutes
    (``docs/figures/pointnav-curve.png``) and pictures of the first eight procedural test-map episodes of
    ``kept``, the run kept last (``docs/figures/pointnav-episodes-<run>.png``); the table."""
    runs = kept_runs(root)
    rows = {}
    for run in runs:
        held_out = kept_held_out(run, study)
        rows[run.name + acting_mark(held_out, GREEDY_MARK)] = run_results(run, held_out)
    rows |= {
        f"baseline: {name}": baseline_results(name, root, study.held_out, task="pointnav") for name in study.baselines
    }
    table = pointnav_markdown(rows, study.held_out.max_steps)
    docs.mkdir(parents=True, exist_ok=True)
    (docs / "pointnav-run.md").write_text(table)
    plot_checkpoint_curves([(run, *kept_curve(run)) for run in runs], GOAL_PANELS,
                           "PointNav on procedural training maps, checkpoints judged on validation maps",
                           docs / "figures" / "pointnav-curve.png")  # fmt: skip
    embed_generated(docs / "results.md", {"pointnav-run": docs / "pointnav-run.md"})
    pictures = docs / "figures" / f"pointnav-episodes-{kept.name}.png"
    episode_pictures(kept, kept_held_out(kept, study), PROCEDURAL, 8, pictures, _caption)
    return table
