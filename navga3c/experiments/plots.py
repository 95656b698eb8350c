"""``navga3c plot``: the paper's Fig. 5 from run folders — (a) single-task models against NavGA3C,
(b) two-task models against NavGA3C, and all eight — reward and grid cells covered per episode (distance
for runs logged before the navigation metrics) against episodes and against frames, smoothed, the mean
over seeds with a band of one standard deviation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from navga3c.envs.metrics import SUCCESS_CELLS  # noqa: E402
from navga3c.experiments.runs import Episodes, read_column, read_episodes, read_seconds, read_trained  # noqa: E402
from navga3c.experiments.table1 import run_folder  # noqa: E402
from navga3c.model.presets import PRESETS, model_name  # noqa: E402

FIGURES = {
    "fig5a": ["none", "d1", "d2", "p"],
    "fig5b": ["none", "d1d2", "d1p", "d2p"],
    "all": list(PRESETS),
}
METRICS = {
    "reward": "reward per episode",
    "coverage": "grid cells covered per episode",
    "distance": "distance per episode (m)",
}


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` episodes."""
    if len(values) == 0:
        return values
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    starts = np.maximum(np.arange(1, len(values) + 1) - window, 0)
    return (cumulative[1:] - cumulative[starts]) / (np.arange(1, len(values) + 1) - starts)


def _on_grid(xs: Sequence[np.ndarray], curves: Sequence[np.ndarray], grid: np.ndarray) -> np.ndarray:
    """Each run's curve (values at its increasing ``x``) as a step function read at ``grid``; NaN before its
    first point and after its last."""
    out = []
    for x, values in zip(xs, curves, strict=True):
        index = np.searchsorted(x, grid, side="right") - 1
        curve = np.where(index >= 0, values[np.clip(index, 0, None)], np.nan)
        curve[grid > x[-1]] = np.nan
        out.append(curve)
    return np.array(out)


def _by_frames(runs: list[Episodes], metric: str, grid: np.ndarray, window: int) -> np.ndarray:
    return _on_grid([run.frames for run in runs], [smooth(getattr(run, metric), window) for run in runs], grid)


def _by_episodes(runs: list[Episodes], metric: str, window: int) -> np.ndarray:
    count = min(len(r) for r in runs)
    return np.array([smooth(getattr(r, metric), window)[:count] for r in runs])


def _band(ax: plt.Axes, x: np.ndarray, curves: np.ndarray, label: str) -> None:
    seen = ~np.isnan(curves).all(axis=0)  # frames no seed has reached yet stay blank
    x, curves = x[seen], curves[:, seen]
    mean = np.nanmean(curves, axis=0)
    count = np.sum(~np.isnan(curves), axis=0)  # sample s.d. where two or more seeds have reached, else 0
    std = np.sqrt(np.nansum((curves - mean) ** 2, axis=0) / np.maximum(count - 1, 1))
    line = ax.plot(x, mean, label=f"{label} (n={len(curves)})", lw=1.5)[0]
    ax.fill_between(x, mean - std, mean + std, color=line.get_color(), alpha=0.2, lw=0)


def finished_runs(roots: Sequence[Path], seeds: int, window: int) -> dict[str, list[Episodes]]:
    """Per preset, the episode logs of its finished runs (those with ``trained.json`` and more than ``window``
    episodes) in the first of ``roots`` that has any: a later experiment folder (longer runs of some models)
    can be drawn against the table's runs of the others."""
    runs: dict[str, list[Episodes]] = {}
    for preset in PRESETS:
        for root in roots:
            folders = [run_folder(root, preset, seed) for seed in range(seeds)]
            runs[preset] = [e for f in folders if read_trained(f) and len(e := read_episodes(f)) > window]
            if runs[preset]:
                break
    return runs


def plot_figures(roots: Sequence[Path], seeds: int, out_dir: Path, window: int = 50) -> list[Path]:
    """Write one PNG per figure (2 × 2 panels: reward and coverage, or distance where a run has no coverage,
    against episodes and frames) from the finished runs of each preset in the first of ``roots`` that has them."""
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = finished_runs(roots, seeds, window)
    written = []
    for name, presets in FIGURES.items():
        present = [p for p in presets if runs[p]]
        if not present:
            continue
        fig, axes = plt.subplots(2, 2, figsize=(13, 8))
        top = max(r.frames[-1] for p in present for r in runs[p])
        grid = np.linspace(0, top, 300)
        covered = all(not np.isnan(r.coverage).all() for p in present for r in runs[p])
        for row, metric in enumerate(("reward", "coverage" if covered else "distance")):
            for preset in present:
                label = model_name(preset)
                episodes = _by_episodes(runs[preset], metric, window)
                _band(axes[row, 0], np.arange(1, episodes.shape[1] + 1), episodes, label)
                _band(axes[row, 1], grid, _by_frames(runs[preset], metric, grid, window), label)
            axes[row, 0].set_ylabel(METRICS[metric])
        for col, xlabel in enumerate(("episodes", "frames")):
            axes[1, col].set_xlabel(xlabel)
        for ax in axes.flat:
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"{name}: mean ± s.d. over seeds, trailing mean of {window} episodes")
        fig.tight_layout()
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


RUN_METRICS = {
    "reward": "reward per episode",
    "coverage": "grid cells covered per episode",
    "collision": "share of episodes ending in a wall",
}
GOAL_RUN_METRICS = {  # runs of the PointNav task
    "reward": "reward per episode",
    "success": "share of episodes stopped at the goal",
    "spl": "SPL per episode",
    "collision": "share of episodes ending in a wall",
}


def _is_goal_run(run_dir: Path) -> bool:
    try:
        return bool(np.isfinite(read_column(run_dir, "spl")).any())
    except KeyError:  # logged before the PointNav task
        return False


def plot_runs(run_dirs: Sequence[Path], out: Path, window: int = 50) -> Path:
    """Learning curves of one or more runs, against frames and against minutes of training: reward, grid
    cells covered and the crash rate per episode, or for PointNav runs reward, success, SPL and the crash
    rate (each run's episodes as dots when there is one run, and the trailing mean of ``window``). Runs
    logged before the navigation metrics have no coverage curve."""
    metrics = GOAL_RUN_METRICS if all(_is_goal_run(run) for run in run_dirs) else RUN_METRICS
    fig, axes = plt.subplots(len(metrics), 2, figsize=(13, 3.3 * len(metrics)), sharex="col")
    for run_dir in run_dirs:
        episodes, minutes = read_episodes(run_dir), read_seconds(run_dir) / 60
        colour = None
        for row, metric in enumerate(metrics):
            values = getattr(episodes, metric) if hasattr(episodes, metric) else read_column(run_dir, metric)
            if np.isnan(values).all():
                continue
            for col, x in enumerate((episodes.frames, minutes)):
                if len(run_dirs) == 1:
                    axes[row, col].plot(x, values, ".", ms=2, alpha=0.25, color="grey")
                line = axes[row, col].plot(x, smooth(values, window), lw=1.8, color=colour, label=run_dir.name)
                colour = line[0].get_color()
    for row, label in enumerate(metrics.values()):
        axes[row, 0].set_ylabel(label)
        for ax in axes[row]:
            ax.grid(alpha=0.3)
    axes[0, 1].legend(fontsize=8)
    axes[-1, 0].set_xlabel("frames")
    axes[-1, 1].set_xlabel("minutes of training")
    names = ", ".join(run.name for run in run_dirs)
    fig.suptitle(f"{names}: trailing mean of {window} episodes")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_groups(groups: dict[str, list[Path]], out: Path, window: int = 50) -> Path:
    """Reward per episode of groups of runs (say, one setting's seeds) against frames and against minutes of
    training: each group's mean ± s.d. over its runs of the trailing mean of ``window`` episodes."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True)
    logs = {name: [(read_episodes(d), read_seconds(d) / 60) for d in dirs] for name, dirs in groups.items()}
    top_frames = max(e.frames[-1] for runs in logs.values() for e, _ in runs)
    top_minutes = max(m[-1] for runs in logs.values() for _, m in runs)
    for name, runs in logs.items():
        rewards = [smooth(e.reward, window) for e, _ in runs]
        frames, minutes = np.linspace(0, top_frames, 300), np.linspace(0, top_minutes, 300)
        _band(axes[0], frames, _on_grid([e.frames for e, _ in runs], rewards, frames), name)
        _band(axes[1], minutes, _on_grid([m for _, m in runs], rewards, minutes), name)
    axes[0].set_ylabel(METRICS["reward"])
    for ax, xlabel in zip(axes, ("frames", "minutes of training"), strict=True):
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"mean ± s.d. over runs, trailing mean of {window} episodes")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_study(
    rows: list[dict[str, Any]],
    presets: Sequence[str],
    families: list[str],
    baselines: dict[str, dict[str, dict[str, Any]]],
    out: Path,
    panels: dict[str, str],
) -> Path:
    """A study (:mod:`navga3c.experiments.studies`): one panel per metric (key → title), a bar per preset and
    map family (mean over seeds, the s.d. as an error bar, each seed a dot) and the baselines' bars in grey.
    Collisions per km are on a log scale; the cells panel marks the wander task's success threshold (few
    collisions with few cells is circling in place)."""
    present = [p for p in presets if any(r["preset"] == p for r in rows)]
    bars = [*present, *baselines]
    width = 0.8 / len(bars)
    fig, axes = plt.subplots(1, len(panels), figsize=(16, 4.5), squeeze=False)
    for ax, (key, title) in zip(axes[0], panels.items(), strict=True):
        for i, bar in enumerate(bars):
            x = np.arange(len(families)) + (i - (len(bars) - 1) / 2) * width
            if bar in baselines:
                heights = [baselines[bar][family][key] for family in families]
                grey = 0.35 + 0.5 * (i - len(present)) / max(len(baselines) - 1, 1)  # dark to light, any number
                ax.bar(x, heights, width, color=str(grey), label=f"baseline: {bar}")
                continue
            seeds = [np.array([r[f"{f}_{key}"] for r in rows if r["preset"] == bar], dtype=float) for f in families]
            spread = [v.std(ddof=1) if len(v) > 1 else 0.0 for v in seeds]
            label = f"{model_name(bar)} (n={len(seeds[0])})"
            ax.bar(x, [v.mean() for v in seeds], width, yerr=spread, capsize=3, label=label)
            for xi, seed_values in zip(x, seeds, strict=True):
                ax.plot(np.full(len(seed_values), xi), seed_values, "k.", ms=4, alpha=0.7)
        crowded = len(families) > 4  # long family names slant so they do not overlap
        slant = {"rotation": 20, "ha": "right"} if crowded else {}
        ax.set_xticks(np.arange(len(families)), families, **slant)
        ax.grid(alpha=0.3, axis="y")
        if key == "collisions_per_km":
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_ylim(bottom=0)
            title += " (log)"
        elif key == "mean_coverage_cells":
            ax.axhline(SUCCESS_CELLS, color="k", ls="--", lw=1)
            ax.set_ylim(0, max(ax.get_ylim()[1], 1.15 * SUCCESS_CELLS))
            title += f" (dashed: the {SUCCESS_CELLS} success needs)"
        else:
            ax.set_ylim(0, 1.05)
        ax.set_ylabel(title)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.suptitle("driving maps never trained on: mean ± s.d. over seeds, dots: seeds")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


Panel = tuple[str, str | None, str, bool]  # checkpoint metric, episodes.csv column or None, title, a rate (0–1)
GOAL_PANELS: tuple[Panel, ...] = (("spl", "spl", "SPL", True), ("success_rate", "success", "success", True))


def plot_checkpoint_curves(
    runs: Sequence[tuple[Path, list[dict[str, Any]], str]],
    panels: Sequence[Panel],
    title: str,
    out: Path,
    window: int = 200,
) -> Path:
    """Runs (folder, its checkpoints on the validation maps, the one kept) against minutes of training, one
    panel per metric: each checkpoint's validation value, the kept one starred, and where the panel names an
    ``episodes.csv`` column the trailing mean (``window``) of the run's training episodes."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.2), sharex=True, squeeze=False)
    for index, (run_dir, curve, chosen) in enumerate(runs):
        colour = f"C{index}"
        minutes = read_seconds(run_dir) / 60
        for ax, (key, column, label, rate) in zip(axes[0], panels, strict=True):
            if column is not None:
                ax.plot(minutes, smooth(read_column(run_dir, column), window), lw=1, alpha=0.6, color=colour,
                        label=f"{run_dir.name}: training episodes ({window})")  # fmt: skip
            ax.plot([r["minutes"] for r in curve], [r[key] for r in curve], "o-", color=colour,
                    label=f"{run_dir.name}: checkpoints on validation maps")  # fmt: skip
            best = next(r for r in curve if r["checkpoint"] == chosen)
            ax.plot([best["minutes"]], [best[key]], "*", color="red", ms=14, label="kept" if index == 0 else None)
            ax.set_xlabel("minutes of training")
            ax.set_ylabel(label)
            if rate:
                ax.set_ylim(0, 1.02)
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    rows = -(-len(labels) // 3)  # below the panels, three to a row, clear of the curves
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=3)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.045 * rows + 0.02, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
