"""``navga3c train`` and ``navga3c eval``: a training run (:class:`~navga3c.ga3c.server.GA3C`, its agents
local processes or Ray actors) and the evaluation of a run or a scripted baseline."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from navga3c.commands.common import fail, parse_sets

if TYPE_CHECKING:
    from navga3c.ga3c.config import TrainConfig


def field_help(name: str) -> str:
    """A ``train`` option's help: the config field's description and default."""
    from navga3c.ga3c.config import TrainConfig

    field = TrainConfig.model_fields[name]
    return f"{field.description} (default: {field.default})"


def train(
    model: Annotated[str | None, typer.Option(help=field_help("model"))] = None,
    task: Annotated[str | None, typer.Option(help=field_help("task") + "; pointnav: 1,000-step episodes")] = None,
    map: Annotated[str | None, typer.Option(help=field_help("map"))] = None,
    random_start: Annotated[bool | None, typer.Option(help=field_help("random_start"))] = None,
    frames: Annotated[int | None, typer.Option(help=field_help("frames"))] = None,
    minutes: Annotated[
        float | None, typer.Option(help="wall-clock limit in minutes; without --frames, the only limit")
    ] = None,
    agents: Annotated[int | None, typer.Option(help=field_help("agents"))] = None,
    predictors: Annotated[int | None, typer.Option(help=field_help("predictors"))] = None,
    trainers: Annotated[int | None, typer.Option(help=field_help("trainers"))] = None,
    robots: Annotated[int | None, typer.Option(help=field_help("robots_per_agent"))] = None,
    dynamic: Annotated[bool | None, typer.Option(help=field_help("dynamic"))] = None,
    image_size: Annotated[int | None, typer.Option(help=field_help("image_size"))] = None,
    seed: Annotated[int | None, typer.Option(help=field_help("seed"))] = None,
    device: Annotated[str | None, typer.Option(help=field_help("device"))] = None,
    backend: Annotated[str | None, typer.Option(help=field_help("backend"))] = None,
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
    """Train NavGA3C with GA3C (default: d1d2n, depth and nearness; 2 agents of 12 robots, 1 predictor, 1 trainer).

    Every field of the config (docs/training.md) can be set with --set KEY=VALUE, nested ones as
    --set reward.kind=path or --set loss.entropy_beta=0.01."""
    from pydantic import ValidationError

    from navga3c.ga3c.checkpoint import CheckpointError
    from navga3c.ga3c.config import TASK_SETTINGS, TrainConfig, merged
    from navga3c.ga3c.config import settings as named_settings
    from navga3c.ga3c.run_folder import RunFolder
    from navga3c.ga3c.server import GA3C, TrainingError

    given = {
        "model": model, "task": task, "map": map, "random_start": random_start, "frames": frames, "agents": agents,
        "predictors": predictors, "trainers": trainers, "robots_per_agent": robots, "dynamic": dynamic,
        "image_size": image_size,
        "seed": seed, "device": device, "backend": backend, "time_limit": None if minutes is None else minutes * 60,
    }  # fmt: skip
    try:
        overrides = merged(
            named_settings(settings) if settings else {},
            {k: v for k, v in given.items() if v is not None},
            {"frames": None} if minutes is not None and frames is None else {},  # by the clock alone
            parse_sets(set_),
        )
        if resume is None:
            overrides = merged(TASK_SETTINGS.get(overrides.get("task", "wander"), {}), overrides)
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
        raise fail(f"invalid training config:\n{err}", 2) from None
    except (CheckpointError, TrainingError, FileNotFoundError, ValueError, RuntimeError) as err:
        raise fail(str(err)) from None
    typer.echo(reason)


def _train_on_ray(config: TrainConfig, folder: Path, resume: bool, address: str, agent_cpus: float) -> str:
    """A training run whose agents are Ray actors on the cluster at ``address``."""
    from navga3c.cluster.connect import on_cluster
    from navga3c.ga3c.launch import make_transport
    from navga3c.ga3c.server import GA3C

    with on_cluster(address):
        return GA3C(config, folder, resume=resume, agents=make_transport("ray", config, agent_cpus=agent_cpus)).run()


def eval_(
    run_dir: Annotated[Path | None, typer.Argument(help="run folder written by navga3c train")] = None,
    episodes: Annotated[int, typer.Option(help="episodes to drive")] = 20,
    baseline: Annotated[
        str | None,
        typer.Option(
            help="drive a scripted baseline instead: random, spin, straight, wall-follower, dwa; with --task "
            "pointnav also oracle, straight-to-goal"
        ),
    ] = None,
    task: Annotated[str, typer.Option(help="a baseline's task: wander (the paper's) or pointnav")] = "wander",
    spin_in_place: Annotated[
        bool, typer.Option(help="a baseline's task with the two spins in place (dwa turns on the spot with them)")
    ] = False,
    map: Annotated[
        str | None,
        typer.Option(
            help="map name or .yaml path, procedural (episode i on test map i) or validation (on validation map i), "
            "either as procedural:FAMILY for the slots, halls, rooms, mixed or mazes maps; default: the run's, or "
            "corridor"
        ),
    ] = None,
    max_steps: Annotated[
        int | None, typer.Option(help="episode step limit (default: the run's, or 2000; pointnav 1000)")
    ] = None,
    random_start: Annotated[bool | None, typer.Option(help="random start poses (default: as in training)")] = None,
    out: Annotated[Path | None, typer.Option(help="folder for a baseline's eval.json and trajectories")] = None,
    greedy: Annotated[bool, typer.Option(help="take the most likely action instead of sampling")] = False,
    temperature: Annotated[
        float, typer.Option(help="sample from softmax(logits / T): 1 as trained, below 1 nearer --greedy")
    ] = 1.0,
    random_policy: Annotated[bool, typer.Option(help="random actions on the run's task (eval-random.json)")] = False,
    shield: Annotated[
        bool,
        typer.Option(
            help="drive behind the lidar safety shield: an action whose arc the scan sees blocked is replaced by "
            "the nearest safe one (docs/results.md, 'The lidar safety shield')"
        ),
    ] = False,
    shield_horizon: Annotated[
        float | None,
        typer.Option(help="seconds ahead the shield judges each arc (default: 0.3 with the spins in place, else 3)"),
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of starts and sampling")] = 12345,
    video: Annotated[Path | None, typer.Option(help="video of the first episode (.mp4 or .gif)")] = None,
    device: Annotated[str, typer.Option(help="torch device")] = "cpu",
    backend: Annotated[
        str, typer.Option(help="simulator backend: embedded, ros, ros2, or one registered")
    ] = "embedded",
    bag: Annotated[
        Path | None,
        typer.Option(
            help="write each episode as a rosbag2 (MCAP) bag in this folder: camera, depth, scan, odom, tf, "
            "cmd_vel, the heads' predictions (docs/ros2.md)"
        ),
    ] = None,  # fmt: skip
) -> None:
    """Drive episodes with a run's latest checkpoint (or a scripted --baseline); print and write eval.json
    (reward, path, displacement, coverage, collisions per km, success rate, depth and position accuracy)
    and eval-trajectories.csv (every pose)."""
    if (run_dir is None) == (baseline is None):  # the usage errors first, before the heavy imports
        raise fail("give a run folder or --baseline NAME (not both)", 2)
    if baseline is not None and out is None:
        raise fail("--baseline needs --out DIR for its eval.json", 2)
    if shield_horizon is not None and not shield:
        raise fail("--shield-horizon sets the shield: give --shield too", 2)
    from navga3c.envs.shield import ShieldSettings
    from navga3c.evaluation.evaluate import evaluate, evaluate_baseline
    from navga3c.evaluation.pictures import PredictionVideo
    from navga3c.ga3c.checkpoint import CheckpointError
    from navga3c.ga3c.config import TASK_SETTINGS, TrainConfig
    from navga3c.ga3c.run_folder import EVAL_FILE, RANDOM_POLICY_EVAL_FILE, RunFolder

    recorder = None
    if bag is not None:
        from navga3c.ros2.bag import EpisodeBags

        if bag.exists() and any(bag.iterdir()):
            raise fail(f"--bag {bag}: the folder is not empty", 2)
        recorder = EpisodeBags(bag)
    try:
        shielding = ShieldSettings(shield_horizon) if shield else None
        if baseline is not None:
            assert out is not None
            limit = max_steps or TASK_SETTINGS.get(task, {}).get("max_steps", 2000)
            start = random_start if random_start is not None else task == "pointnav"
            metrics = evaluate_baseline(
                baseline, out, map or "corridor", episodes, start, seed, limit, backend=backend, task=task,
                recorder=recorder, spin_in_place=spin_in_place, shield=shielding,
            )  # fmt: skip
            written = out / EVAL_FILE
        else:
            assert run_dir is not None
            if video is None and not random_policy:
                video = RunFolder(run_dir).video
            folder = RunFolder(run_dir)
            model = TrainConfig.load(folder.config).model if folder.config.is_file() else ""
            pictures = None if video is None else PredictionVideo(video, model)
            try:
                metrics = evaluate(
                    run_dir, episodes, greedy, random_policy, random_start, seed, pictures, device,
                    map=map, max_steps=max_steps, backend=backend, recorder=recorder, temperature=temperature,
                    shield=shielding,
                )  # fmt: skip
            finally:
                if pictures is not None:
                    pictures.close()
            written = run_dir / (RANDOM_POLICY_EVAL_FILE if random_policy else EVAL_FILE)
    except (CheckpointError, FileNotFoundError, ValueError) as err:
        raise fail(str(err)) from None
    finally:
        if recorder is not None:
            recorder.close()
    for key, value in metrics.items():
        if key != "per_episode":
            typer.echo(f"{key}: {value:.4f}" if isinstance(value, float) else f"{key}: {value}")
    typer.echo(f"wrote {written} and {written.with_name(written.stem + '-trajectories.csv')}")
    if video is not None:
        typer.echo(f"video: {video}")
    if recorder is not None:
        typer.echo(f"rosbag2 bags: {len(recorder.written)} in {bag}")
