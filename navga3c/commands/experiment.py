"""``navga3c experiment`` and ``navga3c plot``: the paper's experiments (Table I, Fig. 4, Fig. 5), the reward
check and the generalization study, trained here one run after another or in parallel on a Ray cluster."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from navga3c.commands.common import MapOption, fail, parse_sets

if TYPE_CHECKING:
    from navga3c.experiments.studies import Study

experiment_app = typer.Typer(help="The paper's experiments: Table I models, Fig. 4 pictures.", no_args_is_help=True)
RootOption = Annotated[Path, typer.Option(help="folder of the experiment's run folders")]
SeedsOption = Annotated[int, typer.Option(help="seeds per preset")]
MaxRunsOption = Annotated[int | None, typer.Option(help="train at most this many runs now (one sitting)")]
SetOption = Annotated[list[str] | None, typer.Option("--set", help="config field for every run, KEY=VALUE")]
RayOption = Annotated[
    str | None, typer.Option(help="train the runs in parallel on the Ray cluster at HOST:PORT, auto, or local")
]
CpusPerRunOption = Annotated[
    float | None, typer.Option(help="CPUs each run reserves on its node with --ray [agents + 1]")
]
KeepOption = Annotated[
    Path | None,
    typer.Option(
        help="instead: keep this run (trained with --minutes): its checkpoint chosen on validation maps, "
        "copied into --root, judged once on the held-out set"
    ),
]
CheckpointsOption = Annotated[
    Path | None, typer.Option(help="with --keep: folder of the checkpoints to choose from [RUN/checkpoints]")
]
KeptNameOption = Annotated[
    str | None, typer.Option(help="with --keep: the kept folder's name under --root (default: PRESET-sSEED)")
]
FromMinuteOption = Annotated[
    float, typer.Option(help="with --keep: choose only among the checkpoints written from this minute of training on")
]
ValidationEpisodesOption = Annotated[
    int | None,
    typer.Option(min=1, help="with --keep: validation episodes per map family for the choice [the study's]"),
]
KeepShieldOption = Annotated[
    bool,
    typer.Option(
        "--shield",
        help="with --keep: choose and judge the run behind the lidar safety shield, as it is deployed (a run "
        "trained with --set shield.enabled=true)",
    ),
]


@experiment_app.command("table1")
def experiment_table1(
    root: RootOption = Path("experiments/table1"),
    seeds: SeedsOption = 3,
    frames: Annotated[int, typer.Option(help="frame budget of every run (docs/results.md)")] = 750_000,
    max_runs: MaxRunsOption = None,
    presets: Annotated[
        list[str] | None, typer.Option("--preset", help="train only these presets now (repeatable) [all eight]")
    ] = None,
    eval_episodes: Annotated[
        int, typer.Option(help="evaluation episodes per finished run, from the start pose and from random poses")
    ] = 10,
    summary_only: Annotated[bool, typer.Option(help="only write docs/runs.csv, table1.md and claims.md")] = False,
    out: Annotated[
        Path, typer.Option(help="folder for runs.csv, table1.md and claims.md (put into its results.md if it has one)")
    ] = Path("docs"),
    set_: SetOption = None,
    settings: Annotated[
        str, typer.Option(help="named learning settings of every run: paper (GA3C's RMSProp, summed losses) or default")
    ] = "paper",
    ray: RayOption = None,
    cpus_per_run: CpusPerRunOption = None,
) -> None:
    """Train all eight Table I presets × seeds (resuming unfinished runs, skipping finished ones), then
    write docs/runs.csv, the summary table docs/table1.md and the paper's statements checked, docs/claims.md."""
    from navga3c.experiments.report import embed_generated
    from navga3c.experiments.table1 import summarize, train_all
    from navga3c.model.presets import PRESETS

    if not summary_only:
        chosen = _chosen_presets(presets, tuple(PRESETS), table1=True)
        from navga3c.ga3c.config import merged
        from navga3c.ga3c.config import settings as named_settings

        try:
            overrides = merged(named_settings(settings), parse_sets(set_))
        except ValueError as err:
            raise fail(f"--settings: {err}", 2) from None
        with _executor(ray, cpus_per_run) as executor:
            train_all(root, seeds, frames, eval_episodes, overrides, chosen, max_runs, executor)
    out.mkdir(parents=True, exist_ok=True)
    table, claims = out / "table1.md", out / "claims.md"
    rows = summarize(root, seeds, frames, out / "runs.csv", table, claims)
    typer.echo(f"{len(rows)} runs summarised in {out / 'runs.csv'}, {table} and {claims}")
    embedded = embed_generated(out / "results.md", {"table1": table, "claims": claims})  # [] where there is none
    if embedded:
        typer.echo(f"tables put into {out / 'results.md'}: {embedded}")


@experiment_app.command("reward-check")
def experiment_reward_check(
    run_dirs: Annotated[list[Path] | None, typer.Argument(help="trained runs to put beside the baselines")] = None,
    episodes: Annotated[int, typer.Option(help="episodes per policy and reward")] = 20,
    map: MapOption = "corridor",
    out: Annotated[Path, typer.Option(help="Markdown table to write")] = Path("docs/reward-check.md"),
) -> None:
    """What every baseline (and the given runs) earn under each reward, beside path, displacement, coverage,
    collisions per km and success, and what the scripted exploits earn: the tables of docs/training.md."""
    from navga3c.experiments.report import embed_generated
    from navga3c.experiments.reward_check import markdown, reward_check

    try:
        rows, exploits = reward_check(run_dirs or [], episodes, map)
    except (FileNotFoundError, ValueError) as err:
        raise fail(str(err)) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(rows, exploits, episodes, map))
    typer.echo(out.read_text())
    if embed_generated(out.parent / "training.md", {"reward-check": out}):
        typer.echo(f"table put into {out.parent / 'training.md'}")


@experiment_app.command("generalization")
def experiment_generalization(
    run_dirs: Annotated[list[Path] | None, typer.Argument(help="trained run folders to evaluate")] = None,
    out: Annotated[Path, typer.Option(help="Markdown table of the given runs")] = Path("docs/generalization.md"),
    greedy: Annotated[bool, typer.Option(help="runs take their most likely action instead of sampling")] = False,
    train: Annotated[
        bool, typer.Option(help="first train the study: presets × seeds on procedural maps with randomization")
    ] = False,
    summary_only: Annotated[
        bool,
        typer.Option(
            help="only summarise the study's finished runs (runs.csv, table, figure); for the safe-driving "
            "studies, the kept runs (their table, figures and episode pictures)"
        ),
    ] = False,
    summary: Annotated[
        Path, typer.Option(help="folder for the study's runs.csv rows, generalization-study.md and figure")
    ] = Path("docs"),
    study: Annotated[
        str,
        typer.Option(
            help="generalization (trained on corridors, judged on maze, office, corridor test maps), safe-driving "
            "(trained on every map family, judged on all of them, 50 episodes each), safe-driving-spin (the "
            "same with the spins in place), safe-driving-shield (those trained behind the lidar safety shield, "
            "kept behind it) or safe-driving-mazes (those trained on the mazes too, judged on test mazes too)"
        ),
    ] = "generalization",
    root: Annotated[
        Path | None,
        typer.Option(help="folder of the study's runs [experiments/generalization-study, experiments/generalization]"),
    ] = None,
    seeds: SeedsOption = 3,
    frames: Annotated[int, typer.Option(help="frame budget of every study run (docs/results.md)")] = 1_500_000,
    presets: Annotated[
        list[str] | None, typer.Option("--preset", help="study presets (repeatable) [none d2 d1d2 d1d2p; d1d2n]")
    ] = None,
    max_runs: MaxRunsOption = None,
    set_: SetOption = None,
    ray: RayOption = None,
    cpus_per_run: CpusPerRunOption = None,
    keep: KeepOption = None,
    checkpoints: CheckpointsOption = None,
    from_minute: FromMinuteOption = 0.0,
    kept_name: KeptNameOption = None,
    validation_episodes: ValidationEpisodesOption = None,
    shield: KeepShieldOption = False,
) -> None:
    """Evaluate runs on maps they never trained on (maze, office and the test maps of every procedural family,
    50 episodes each), from random starts, beside the dynamic-window planner, the wall-follower and random:
    success, the collision-free rate, coverage, collisions/km, displacement, with 95% intervals. With --train,
    first train (or resume) a study's runs into --root, evaluate its finished ones and summarise the study
    (mean ± s.d. per preset and map family, each preset against NavGA3C, a figure). With --study safe-driving
    --keep RUN, keep a run trained by the clock instead and summarise every kept one (docs/safe-driving.md;
    --study safe-driving-spin: runs trained with --set spin_in_place=true, docs/safe-driving-spin.md; --study
    safe-driving-shield: those trained behind the shield too, chosen and judged behind it,
    docs/safe-driving-shield.md; --study safe-driving-mazes: those trained on procedural:all+mazes, judged on
    the test mazes too, docs/safe-driving-mazes.md); with
    --summary-only, summarise the kept ones again without keeping another."""
    from dataclasses import replace

    from navga3c.experiments.generalization import (
        BUILDINGS,
        GENERALIZATION,
        SAFE_DRIVING,
        SAFE_DRIVING_MAZES,
        SAFE_DRIVING_SHIELD,
        SAFE_DRIVING_SPIN,
        generalization,
        safe_driving_summary,
    )
    from navga3c.experiments.report import embed_generated
    from navga3c.ga3c.checkpoint import CheckpointError

    studies = {"generalization": (GENERALIZATION, "experiments/generalization-study"),
               "safe-driving": (SAFE_DRIVING, "experiments/generalization"),
               "safe-driving-spin": (SAFE_DRIVING_SPIN, "experiments/safe-driving-spin"),
               "safe-driving-shield": (SAFE_DRIVING_SHIELD, "experiments/safe-driving-shield"),
               "safe-driving-mazes": (SAFE_DRIVING_MAZES, "experiments/safe-driving-mazes")}  # fmt: skip
    if study not in studies:
        raise fail(f"--study {study}: choose one of {', '.join(studies)}", 2)
    chosen_study, default_root = studies[study]
    chosen = _chosen_presets(presets, chosen_study.presets)
    try:
        kept_study = chosen_study is not GENERALIZATION  # the safe-driving studies keep runs trained by the clock
        if keep is not None and not kept_study:
            raise fail("--keep keeps a run for one of the safe-driving studies", 2)
        _shield_needs_keep(shield, keep)
        if keep is not None or (summary_only and kept_study):
            kept_root = root or Path(default_root)
            if keep is not None:
                _keep(keep, checkpoints, from_minute, kept_root, chosen_study, kept_name, validation_episodes, shield)
            typer.echo(safe_driving_summary(kept_root, summary, chosen_study))
            return
        if train or summary_only:
            _study(chosen_study, train and not summary_only, summary, root or Path(default_root), seeds, frames,
                   chosen, max_runs, set_, ray, cpus_per_run)  # fmt: skip
        if run_dirs:
            held_out = replace(BUILDINGS, greedy=True, file="buildings-greedy.json") if greedy else BUILDINGS
            typer.echo(generalization(list(run_dirs), out, held_out))
            typer.echo(f"wrote {out}")
            section = "generalization-greedy" if greedy else "generalization"
            if embed_generated(out.parent / "results.md", {section: out}):  # [] where there is none
                typer.echo(f"table put into {out.parent / 'results.md'}")
        elif not (train or summary_only):
            raise fail("no runs to evaluate: give run folders, --train or --summary-only", 2)
    except (CheckpointError, FileNotFoundError, ValueError) as err:
        raise fail(str(err)) from None


@experiment_app.command("pointnav")
def experiment_pointnav(
    summary_only: Annotated[
        bool, typer.Option(help="only summarise the study's finished runs (runs.csv, table, figure)")
    ] = False,
    summary: Annotated[
        Path, typer.Option(help="folder for the study's runs.csv rows, pointnav-study.md and figure")
    ] = Path("docs"),
    root: Annotated[
        Path | None,
        typer.Option(help="folder of the runs [the study's: experiments/pointnav-study; --keep: experiments/pointnav]"),
    ] = None,
    seeds: SeedsOption = 3,
    frames: Annotated[int, typer.Option(help="frame budget of every run (docs/pointnav.md)")] = 4_000_000,
    presets: Annotated[
        list[str] | None, typer.Option("--preset", help="study presets (repeatable) [none d2 d1d2 d1d2p]")
    ] = None,
    max_runs: MaxRunsOption = None,
    set_: SetOption = None,
    ray: RayOption = None,
    cpus_per_run: CpusPerRunOption = None,
    keep: KeepOption = None,
    checkpoints: CheckpointsOption = None,
    from_minute: FromMinuteOption = 0.0,
    kept_name: KeptNameOption = None,
    validation_episodes: ValidationEpisodesOption = None,
    shield: KeepShieldOption = False,
) -> None:
    """Train (or resume) the PointNav study's runs into --root (presets × seeds on procedural maps), evaluate
    each finished one on the validation maps and, once, on held-out test maps, maze and office, and summarise:
    success, SPL, collisions/km, mean ± s.d. per preset beside the oracle and the classical baselines, and the
    finished runs' learning curves (success and SPL of the training episodes against frames and minutes) and
    episodes of each preset's chosen run.
    With --keep RUN, keep a run trained by the clock into experiments/pointnav instead (docs/results.md)."""
    from navga3c.experiments.pointnav import KEPT_ROOT, POINTNAV, STUDY_ROOT, kept_summary, study_figures
    from navga3c.ga3c.checkpoint import CheckpointError

    chosen = _chosen_presets(presets, POINTNAV.presets)
    _shield_needs_keep(shield, keep)
    try:
        if keep is not None:
            kept_root = root or KEPT_ROOT
            kept = _keep(keep, checkpoints, from_minute, kept_root, POINTNAV, kept_name, validation_episodes, shield)
            typer.echo(kept_summary(kept, kept_root, summary))
            return
        runs = root or STUDY_ROOT
        rows = _study(POINTNAV, not summary_only, summary, runs, seeds, frames, chosen, max_runs, set_, ray,
                      cpus_per_run)  # fmt: skip
        for figure in study_figures(rows, runs, chosen, summary / "figures"):
            typer.echo(f"wrote {figure}")
    except (CheckpointError, FileNotFoundError, ValueError) as err:
        raise fail(str(err)) from None


def _shield_needs_keep(shield: bool, keep: Path | None) -> None:
    """Refuse ``--shield`` without ``--keep RUN``: it says how a kept run is chosen and judged."""
    if shield and keep is None:
        raise fail("--shield keeps a run behind the shield: give --keep RUN too", 2)


def _keep(
    run_dir: Path, checkpoints: Path | None, from_minute: float, root: Path, study: Study, name: str | None,
    validation_episodes: int | None, shield: bool,
) -> Path:  # fmt: skip
    """Keep a run trained by the clock for ``study`` (:func:`navga3c.experiments.keeping.keep_run`) as ``root/name``,
    choosing among its checkpoints written from minute ``from_minute`` of training on, on ``validation_episodes``
    per family where given, behind the shield where ``shield``."""
    from navga3c.experiments.keeping import keep_run, written_from

    found = sorted((checkpoints or run_dir / "checkpoints").glob("ckpt-*.pt"))
    if from_minute > 0:
        found = written_from(found, from_minute)
        if not found:
            raise ValueError(f"{run_dir}: no checkpoint was written from minute {from_minute:g} of training on")
    kept = keep_run(run_dir, found, root, study, name, validation_episodes, shield)
    behind = " behind the shield" if shield else ""
    typer.echo(f"kept {kept} ({len(found)} checkpoints judged on the validation maps{behind})")
    return kept


def _study(
    study: Study, train: bool, summary: Path, root: Path, seeds: int, frames: int, presets: tuple[str, ...],
    max_runs: int | None, set_: list[str] | None, ray: str | None, cpus_per_run: float | None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Train a study's unfinished runs (with ``train``), then summarise its finished ones into ``summary``;
    their rows."""
    from navga3c.experiments.studies import summarize_study, train_study

    if train:
        with _executor(ray, cpus_per_run) as executor:
            train_study(study, root, seeds, frames, parse_sets(set_), presets, max_runs, executor)
    rows = summarize_study(study, root, seeds, frames, presets, summary)
    typer.echo(f"{len(rows)} study runs summarised in {summary}: runs.csv, {study.name}-study.md, figures")
    return rows


def _chosen_presets(presets: list[str] | None, default: tuple[str, ...], table1: bool = False) -> tuple[str, ...]:
    """The --preset values (or ``default``), each checked to be a Table I preset (or, outside Table I, one of the
    presets beyond the paper)."""
    from navga3c.model.presets import MORE_PRESETS, PRESETS

    known = list(PRESETS) if table1 else [*PRESETS, *MORE_PRESETS]
    chosen = tuple(presets) if presets else default
    unknown = sorted(set(chosen) - set(known))
    if unknown:
        raise fail(f"--preset {', '.join(unknown)}: not a preset here ({' '.join(known)})", 2)
    return chosen


@contextmanager
def _executor(address: str | None, cpus_per_run: float | None) -> Iterator[Any]:
    """Runs of an experiment one after another here (None), or in parallel on the Ray cluster at ``address``."""
    if address is None:
        yield None
        return
    from navga3c.cluster.connect import ClusterError, on_cluster
    from navga3c.cluster.sweep import cluster_executor

    try:
        with on_cluster(address):
            yield cluster_executor(cpus_per_run)
    except ClusterError as err:
        raise fail(str(err)) from None


@experiment_app.command("fig4")
def experiment_fig4(
    run_dirs: Annotated[list[Path], typer.Argument(help="trained run folders (e.g. d2p and d1d2p)")],
    out: Annotated[Path, typer.Option(help="folder for the PNGs and videos")] = Path("docs/figures/fig4"),
) -> None:
    """Pictures of position and depth predictions along an episode (the paper's Fig. 4), PNG and MP4."""
    from navga3c.experiments.fig4 import fig4

    for run_dir in run_dirs:
        for path in fig4(run_dir, out):
            typer.echo(f"wrote {path}")


def plot(
    root: Annotated[
        list[Path] | None,
        typer.Option(
            help="folder of the experiment's run folders; repeat it to draw each model from the first folder "
            "that has it (default: experiments/table1)"
        ),
    ] = None,
    seeds: SeedsOption = 3,
    out: Annotated[Path, typer.Option(help="folder for the PNGs")] = Path("docs/figures"),
    window: Annotated[int, typer.Option(help="episodes in the trailing mean")] = 50,
    run: Annotated[
        list[Path] | None, typer.Option(help="plot these run folders' learning curves instead (repeatable)")
    ] = None,
) -> None:
    """The paper's Fig. 5 (a: single tasks, b: two tasks) and all eight models: reward and distance per
    episode against episodes and frames, mean ± s.d. over seeds; or the learning curves of runs (--run)."""
    from navga3c.experiments.plots import plot_figures, plot_runs

    paths = (
        [plot_runs(run, out / f"{'-vs-'.join(r.name for r in run)}.png", window)]
        if run
        else plot_figures(root or [Path("experiments/table1")], seeds, out, window)
    )
    for path in paths:
        typer.echo(f"wrote {path}")
