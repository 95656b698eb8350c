"""The ``navga3c`` command line."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

import navga3c  # noqa: F401  (rendering defaults and Gymnasium ids)
from navga3c.ros import DEFAULT_BASE_PORT

if TYPE_CHECKING:
    from navga3c.ga3c.config import TrainConfig

app = typer.Typer(help="Mobile robot navigation with GA3C and supervised auxiliary tasks.", no_args_is_help=True)
bench_app = typer.Typer(help="Benchmarks: print a table and write JSON with --json.", no_args_is_help=True)
app.add_typer(bench_app, name="bench")

MapOption = Annotated[str, typer.Option(help="shipped map name or path of a map .yaml file")]
JsonOption = Annotated[Path | None, typer.Option("--json", help="write the results to this JSON file")]


@app.command()
def show(
    map: MapOption = "corridor",
    out: Annotated[Path, typer.Option(help="folder for the PNGs")] = Path("show"),
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
    randomized: Annotated[int, typer.Option(help="also this many start-pose views under domain randomization")] = 0,
) -> None:
    """Write PNGs of a map's top-down view and of the camera, depth and depth label at the start pose."""
    from navga3c.show import show as write_pictures
    from navga3c.show import show_randomized
    from navga3c.sim.maps import MapError

    try:
        paths = write_pictures(map, out, image_size)
        if randomized:
            paths.append(show_randomized(map, out / "randomized.png", randomized, image_size))
    except MapError as err:
        raise _fail(str(err)) from None
    for path in paths:
        typer.echo(f"wrote {path}")


@bench_app.command("env")
def bench_env(
    env_id: Annotated[str, typer.Option(help="Gymnasium id")] = "navga3c/Corridor-v0",
    steps: Annotated[int, typer.Option(help="steps timed one by one in one process")] = 2000,
    seconds: Annotated[float, typer.Option(help="duration of the one-process-per-core run")] = 10.0,
    processes: Annotated[int | None, typer.Option(help="processes of the parallel run (default: cores)")] = None,
    json_path: JsonOption = None,
) -> None:
    """Environment steps/s at 64×64 and 84×84: one process, and one process per core."""
    from navga3c.bench.env_bench import main

    main(json_path, env_id=env_id, steps=steps, seconds=seconds, processes=processes)


@bench_app.command("train")
def bench_train(
    model: Annotated[str, typer.Option(help="Table I preset")] = "d2p",
    image_size: Annotated[int, typer.Option(help="square camera image side")] = 84,
    agents: Annotated[int, typer.Option(help="agent processes")] = 2,
    predictors: Annotated[int, typer.Option(help="predictor threads")] = 1,
    trainers: Annotated[int, typer.Option(help="trainer threads")] = 1,
    robots: Annotated[int, typer.Option(help="robots per agent process")] = 12,
    seconds: Annotated[float, typer.Option(help="measured seconds of each training run")] = 60.0,
    warmup: Annotated[float, typer.Option(help="seconds of each training run before measuring")] = 20.0,
    try_counts: Annotated[
        list[str] | None,
        typer.Option("--try", help="more counts to run, AGENTS,PREDICTORS,TRAINERS or A,P,T,ROBOTS (repeatable)"),
    ] = None,
    compare: Annotated[
        str | None, typer.Option(help="first benchmark this commit of the project (its default counts) for a ratio")
    ] = None,
    json_path: JsonOption = None,
) -> None:
    """Training frames/s against the bound cores / (env + prediction + training ms per frame)."""
    from pydantic import ValidationError

    from navga3c.bench.train_bench import COUNT_FIELDS, main
    from navga3c.ga3c.config import TrainConfig

    config = TrainConfig(
        model=model, image_size=image_size, agents=agents, predictors=predictors, trainers=trainers,
        robots_per_agent=robots,
    )  # fmt: skip
    extra = []
    for item in try_counts or []:
        try:
            values = [int(v) for v in item.split(",")]
            if len(values) not in (3, 4):
                raise ValueError
            extra.append(TrainConfig(**{**config.model_dump(), **dict(zip(COUNT_FIELDS, values, strict=False))}))
        except (ValueError, ValidationError):
            expected = "AGENTS,PREDICTORS,TRAINERS[,ROBOTS] such as 4,1,1 or 2,1,1,4"
            raise _fail(f"--try {item!r}: expected {expected}", 2) from None
    try:
        main(json_path, config, compare, seconds=seconds, warmup=warmup, extra_configs=extra)
    except ValueError as err:
        raise _fail(str(err), 2) from None


def _fail(message: str, code: int = 1) -> typer.Exit:
    typer.secho(f"error: {message}", fg="red", err=True)
    return typer.Exit(code)


def _parse_sets(items: list[str] | None) -> dict[str, Any]:
    """``--set KEY=VALUE`` options as config fields (values parsed as YAML: numbers, booleans, strings)."""
    import yaml

    from navga3c.ga3c.config import merged

    fields: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep:
            raise _fail(f"--set {item!r}: expected KEY=VALUE (KEY may be nested: reward.kind=path)", 2)
        *parents, name = key.replace("-", "_").split(".")
        field: dict[str, Any] = {name: yaml.safe_load(value)}
        for parent in reversed(parents):
            field = {parent: field}
        fields = merged(fields, field)
    return fields


def _field_help(name: str) -> str:
    """A ``train`` option's help: the config field's description and default."""
    from navga3c.ga3c.config import TrainConfig

    field = TrainConfig.model_fields[name]
    return f"{field.description} (default: {field.default})"


@app.command()
def train(
    model: Annotated[str | None, typer.Option(help=_field_help("model"))] = None,
    map: Annotated[str | None, typer.Option(help=_field_help("map"))] = None,
    random_start: Annotated[bool | None, typer.Option(help=_field_help("random_start"))] = None,
    frames: Annotated[int | None, typer.Option(help=_field_help("frames"))] = None,
    minutes: Annotated[float | None, typer.Option(help="wall-clock limit in minutes")] = None,
    agents: Annotated[int | None, typer.Option(help=_field_help("agents"))] = None,
    predictors: Annotated[int | None, typer.Option(help=_field_help("predictors"))] = None,
    trainers: Annotated[int | None, typer.Option(help=_field_help("trainers"))] = None,
    robots: Annotated[int | None, typer.Option(help=_field_help("robots_per_agent"))] = None,
    dynamic: Annotated[bool | None, typer.Option(help=_field_help("dynamic"))] = None,
    image_size: Annotated[int | None, typer.Option(help=_field_help("image_size"))] = None,
    seed: Annotated[int | None, typer.Option(help=_field_help("seed"))] = None,
    device: Annotated[str | None, typer.Option(help=_field_help("device"))] = None,
    backend: Annotated[str | None, typer.Option(help=_field_help("backend"))] = None,
    run_dir: Annotated[Path | None, typer.Option(help="run folder (default: runs/MODEL-MAP-sSEED-TIME)")] = None,
    resume: Annotated[Path | None, typer.Option(help="continue the run in this folder")] = None,
    settings: Annotated[
        str | None, typer.Option(help="named learning settings: default, or paper (GA3C's RMSProp, summed losses)")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="any other config field, KEY=VALUE (see docs/training.md)")
    ] = None,
    ray: Annotated[
        str | None,
        typer.Option(help="run the agents as actors on the Ray cluster at HOST:PORT, auto, or local (docs/cluster.md)"),
    ] = None,
    ray_agent_cpus: Annotated[float, typer.Option(help="CPUs each agent actor reserves on its node")] = 1.0,
) -> None:
    """Train NavGA3C with GA3C (default: the paper's best model d2p; 2 agents of 12 robots, 1 predictor, 1 trainer).

    Every field of the config (docs/training.md) can be set with --set KEY=VALUE, nested ones as
    --set reward.kind=path or --set loss.entropy_beta=0.01."""
    import time

    from pydantic import ValidationError

    from navga3c.ga3c.checkpoint import CheckpointError
    from navga3c.ga3c.config import TrainConfig, merged
    from navga3c.ga3c.config import settings as named_settings
    from navga3c.ga3c.run_folder import RunFolder
    from navga3c.ga3c.server import GA3C, TrainingError

    given = {
        "model": model, "map": map, "random_start": random_start, "frames": frames, "agents": agents,
        "predictors": predictors, "trainers": trainers, "robots_per_agent": robots, "dynamic": dynamic,
        "image_size": image_size,
        "seed": seed, "device": device, "backend": backend, "time_limit": None if minutes is None else minutes * 60,
    }  # fmt: skip
    try:
        overrides = merged(
            named_settings(settings) if settings else {},
            {k: v for k, v in given.items() if v is not None},
            _parse_sets(set_),
        )
        if resume is not None:
            folder = resume
            config = TrainConfig(**merged(TrainConfig.load(RunFolder(folder).config).model_dump(), overrides))
        else:
            config = TrainConfig(**overrides)
            stamp = time.strftime("%Y%m%d-%H%M%S")
            folder = run_dir or Path("runs") / f"{config.model}-{Path(config.map).stem}-s{config.seed}-{stamp}"
        typer.echo(f"run folder {folder}")
        if ray is None:
            reason = GA3C(config, folder, resume=resume is not None).run()
        else:
            reason = _train_on_ray(config, folder, resume is not None, ray, ray_agent_cpus)
    except ValidationError as err:
        raise _fail(f"invalid training config:\n{err}", 2) from None
    except (CheckpointError, TrainingError, FileNotFoundError, ValueError, RuntimeError) as err:
        raise _fail(str(err)) from None
    typer.echo(reason)


def _train_on_ray(config: TrainConfig, folder: Path, resume: bool, address: str, agent_cpus: float) -> str:
    """A training run whose agents are Ray actors on the cluster at ``address``."""
    from navga3c.cluster.agents import ray_agents
    from navga3c.cluster.connect import on_cluster
    from navga3c.ga3c.server import GA3C

    with on_cluster(address):
        transport, launcher = ray_agents(config.rollout_credits, agent_cpus)
        return GA3C(config, folder, resume=resume, transport=transport, launcher=launcher).run()


@app.command("eval")
def eval_(
    run_dir: Annotated[Path | None, typer.Argument(help="run folder written by navga3c train")] = None,
    episodes: Annotated[int, typer.Option(help="episodes to drive")] = 20,
    baseline: Annotated[
        str | None, typer.Option(help="drive a scripted baseline instead: random, spin, straight, wall-follower")
    ] = None,
    map: Annotated[
        str | None,
        typer.Option(
            help="map name or .yaml path, procedural (episode i on test map i) or validation (on validation map i); "
            "default: the run's, or corridor"
        ),
    ] = None,
    max_steps: Annotated[int | None, typer.Option(help="episode step limit (default: the run's, or 2000)")] = None,
    random_start: Annotated[bool | None, typer.Option(help="random start poses (default: as in training)")] = None,
    out: Annotated[Path | None, typer.Option(help="folder for a baseline's eval.json and trajectories")] = None,
    greedy: Annotated[bool, typer.Option(help="take the most likely action instead of sampling")] = False,
    random_policy: Annotated[bool, typer.Option(help="random actions on the run's task (eval-random.json)")] = False,
    seed: Annotated[int, typer.Option(help="seed of starts and sampling")] = 12345,
    video: Annotated[Path | None, typer.Option(help="video of the first episode (.mp4 or .gif)")] = None,
    device: Annotated[str, typer.Option(help="torch device")] = "cpu",
) -> None:
    """Drive episodes with a run's latest checkpoint (or a scripted --baseline); print and write eval.json
    (reward, path, displacement, coverage, collisions per km, success rate, depth and position accuracy)
    and eval-trajectories.csv (every pose)."""
    from navga3c.ga3c.checkpoint import CheckpointError
    from navga3c.ga3c.evaluate import VideoSink, evaluate, evaluate_baseline
    from navga3c.ga3c.run_folder import EVAL_FILE, RANDOM_POLICY_EVAL_FILE, RunFolder

    if (run_dir is None) == (baseline is None):
        raise _fail("give a run folder or --baseline NAME (not both)", 2)
    try:
        if baseline is not None:
            if out is None:
                raise _fail("--baseline needs --out DIR for its eval.json", 2)
            metrics = evaluate_baseline(
                baseline, out, map or "corridor", episodes, bool(random_start), seed, max_steps or 2000
            )
            written = out / EVAL_FILE
        else:
            assert run_dir is not None
            if video is None and not random_policy:
                video = RunFolder(run_dir).video
            sink = None if video is None else VideoSink(video)
            try:
                metrics = evaluate(
                    run_dir, episodes, greedy, random_policy, random_start, seed, sink, device,
                    map=map, max_steps=max_steps,
                )  # fmt: skip
            finally:
                if sink is not None:
                    sink.close()
            written = run_dir / (RANDOM_POLICY_EVAL_FILE if random_policy else EVAL_FILE)
    except (CheckpointError, FileNotFoundError, ValueError) as err:
        raise _fail(str(err)) from None
    for key, value in metrics.items():
        if key != "per_episode":
            typer.echo(f"{key}: {value:.4f}" if isinstance(value, float) else f"{key}: {value}")
    typer.echo(f"wrote {written} and {written.with_name(written.stem + '-trajectories.csv')}")
    if video is not None:
        typer.echo(f"video: {video}")


maps_app = typer.Typer(help="Procedural maps: corridors, loops, dead ends, junctions, rooms.", no_args_is_help=True)
app.add_typer(maps_app, name="maps")


@maps_app.command("generate")
def maps_generate(
    seed: Annotated[int, typer.Option(help="map seed (0-999: the test maps, 1000-1999: the validation maps)")],
    out: Annotated[Path | None, typer.Option(help="map file to write (default: print it)")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="generator setting KEY=VALUE (docs/maps.md), e.g. max_size_m=12")
    ] = None,
) -> None:
    """Write the procedural map of a seed in the map format; `navga3c show --map FILE` draws it."""
    from pydantic import ValidationError

    from navga3c.sim.maps import MapError
    from navga3c.sim.procedural import GeneratorConfig, generate, generate_text

    try:
        config = GeneratorConfig(**_parse_sets(set_))
        world = generate(seed, config)
    except ValidationError as err:
        raise _fail(f"invalid generator setting:\n{err}", 2) from None
    except MapError as err:
        raise _fail(str(err)) from None
    text = generate_text(seed, config)
    if out is None:
        typer.echo(text, nl=False)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    typer.echo(f"wrote {out}: {world.width:.1f} x {world.height:.1f} m, {int(world.free_mask().sum())} free cells")


experiment_app = typer.Typer(help="The paper's experiments: Table I models, Fig. 4 pictures.", no_args_is_help=True)
app.add_typer(experiment_app, name="experiment")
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
        chosen = _chosen_presets(presets, tuple(PRESETS))
        from navga3c.ga3c.config import merged
        from navga3c.ga3c.config import settings as named_settings

        try:
            overrides = merged(named_settings(settings), _parse_sets(set_))
        except ValueError as err:
            raise _fail(f"--settings: {err}", 2) from None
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
        raise _fail(str(err)) from None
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
        bool, typer.Option(help="only summarise the study's finished runs (runs.csv, table, figure)")
    ] = False,
    summary: Annotated[
        Path, typer.Option(help="folder for the study's runs.csv rows, generalization-study.md and figure")
    ] = Path("docs"),
    root: RootOption = Path("experiments/generalization-study"),
    seeds: SeedsOption = 3,
    frames: Annotated[int, typer.Option(help="frame budget of every study run (docs/results.md)")] = 1_500_000,
    presets: Annotated[
        list[str] | None, typer.Option("--preset", help="study presets (repeatable) [none d2 d1d2 d1d2p]")
    ] = None,
    max_runs: MaxRunsOption = None,
    set_: SetOption = None,
    ray: RayOption = None,
    cpus_per_run: CpusPerRunOption = None,
) -> None:
    """Evaluate runs on maps they never trained on (maze, office, 20 procedural test maps), from random
    starts, beside the wall-follower and random baselines: success, coverage, collisions/km, displacement.
    With --train, first train (or resume) the study's runs into --root, evaluate its finished ones and
    summarise the study (mean ± s.d. per preset and map family, each preset against NavGA3C, a figure)."""
    from navga3c.experiments.generalization import STUDY_PRESETS, HeldOut, generalization, summarize_study, train_study
    from navga3c.experiments.report import embed_generated
    from navga3c.ga3c.checkpoint import CheckpointError

    chosen = _chosen_presets(presets, STUDY_PRESETS)
    try:
        if train and not summary_only:
            with _executor(ray, cpus_per_run) as executor:
                train_study(root, seeds, frames, _parse_sets(set_), chosen, max_runs, executor)
        if train or summary_only:
            rows = summarize_study(root, seeds, frames, chosen, summary)
            typer.echo(f"{len(rows)} study runs summarised in {summary}: runs.csv, generalization-study.md, figures")
        if run_dirs:
            typer.echo(generalization(list(run_dirs), out, HeldOut(greedy=greedy)))
            typer.echo(f"wrote {out}")
            section = "generalization-greedy" if greedy else "generalization"
            if embed_generated(out.parent / "results.md", {section: out}):  # [] where there is none
                typer.echo(f"table put into {out.parent / 'results.md'}")
        elif not (train or summary_only):
            raise _fail("no runs to evaluate: give run folders, --train or --summary-only", 2)
    except (CheckpointError, FileNotFoundError, ValueError) as err:
        raise _fail(str(err)) from None


def _chosen_presets(presets: list[str] | None, default: tuple[str, ...]) -> tuple[str, ...]:
    """The --preset values (or ``default``), each checked to be a Table I preset."""
    from navga3c.model.presets import PRESETS

    chosen = tuple(presets) if presets else default
    unknown = sorted(set(chosen) - set(PRESETS))
    if unknown:
        raise _fail(f"--preset {', '.join(unknown)}: not a Table I preset ({' '.join(PRESETS)})", 2)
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
        raise _fail(str(err)) from None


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


@app.command()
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


@bench_app.command("ray")
def bench_ray(
    model: Annotated[str, typer.Option(help="Table I preset")] = "d2p",
    seconds: Annotated[float, typer.Option(help="measured seconds of each training run")] = 60.0,
    warmup: Annotated[float, typer.Option(help="seconds of each training run before measuring")] = 20.0,
    rounds: Annotated[int, typer.Option(help="runs without and with Ray, alternating")] = 2,
    minutes: Annotated[
        float | None, typer.Option(help="then train this long on the cluster, losing a worker node halfway")
    ] = None,
    run_dir: Annotated[Path | None, typer.Option(help="folder to keep the long run in")] = None,
    json_path: JsonOption = None,
) -> None:
    """Training frames/s with the agents as Ray actors on a local 3-node cluster against the same counts
    without Ray, back to back; with --minutes, memory, node loss and recovery over a long run."""
    from navga3c.bench.ray_bench import main
    from navga3c.ga3c.config import TrainConfig

    main(json_path, TrainConfig(model=model), seconds=seconds, warmup=warmup, rounds=rounds, minutes=minutes,
         out=run_dir)  # fmt: skip


@bench_app.command("ros")
def bench_ros(
    image_size: Annotated[int, typer.Option(help="camera image side in pixels")] = 84,
    processes: Annotated[int, typer.Option(help="environment processes (ROS: one master each)")] = 3,
    seconds: Annotated[float, typer.Option(help="duration of each run")] = 10.0,
    base_port: Annotated[int, typer.Option(help="first port tried for the masters")] = DEFAULT_BASE_PORT,
    json_path: JsonOption = None,
) -> None:
    """Steps/s over ROS (one master per env) against the embedded env, same processes, in one run."""
    from navga3c.bench.ros_bench import main

    main(json_path, image_size=image_size, processes=processes, seconds=seconds, base_port=base_port)


# ROS 1 commands: defined in navga3c/ros/cli.py, which imports ROS only when a command runs.
from navga3c.ros.cli import ros_drive, ros_sim  # noqa: E402

app.command("ros-sim")(ros_sim)
app.command("ros-drive")(ros_drive)
