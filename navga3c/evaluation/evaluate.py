"""``navga3c eval``: drive episodes with a trained checkpoint (:func:`evaluate`) or a scripted baseline
(:func:`evaluate_baseline`) and write what the paper reports (reward and distance per episode, collisions),
the navigation metrics (path, largest displacement, coverage, collisions per km, success; PointNav's success,
SPL and soft SPL) and how well the auxiliary heads predict, as ``eval.json``, with every pose in the
trajectories CSV beside it. Either may drive behind the lidar safety shield (``shield``,
:mod:`navga3c.envs.shield`).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch

from navga3c.envs.baselines import GOAL_BASELINES, baseline
from navga3c.envs.pointnav import PointNavConfig
from navga3c.envs.shield import ShieldSettings
from navga3c.envs.signals import RewardConfig
from navga3c.envs.tasks import task_shape
from navga3c.evaluation.episodes import EpisodeRecorder, measure
from navga3c.evaluation.policies import FleetPolicy, NetworkPolicy, ScriptedPolicy, ShieldedPolicy, StepObserver
from navga3c.evaluation.trajectories import trajectories_path, write_trajectories
from navga3c.ga3c.run_folder import EVAL_FILE, RANDOM_POLICY_EVAL_FILE
from navga3c.ga3c.trained import load_trained
from navga3c.sim.maps import Map
from navga3c.sim.randomization import RandomizationConfig

EVAL_ROBOTS = 10  # episodes driven at once, as one fleet
BASELINE_IMAGE_SIZE = 32  # the baselines do not look at the camera: a small image is rendered for speed


def _shield_header(shield: ShieldSettings | None) -> dict[str, Any] | None:
    """How the episodes were shielded, for the metrics (None: not at all)."""
    return None if shield is None else asdict(shield)


def _write(path: Path, metrics: dict[str, Any], results: list[dict[str, Any]]) -> None:
    """The metrics as JSON at ``path`` and the episodes' poses in the trajectories CSV beside it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_trajectories(trajectories_path(path), results)
    path.write_text(json.dumps(metrics, indent=2))


def evaluate(
    run_dir: Path,
    episodes: int = 20,
    greedy: bool = False,
    random_policy: bool = False,
    random_start: bool | None = None,
    seed: int = 12345,
    on_step: StepObserver | None = None,
    device: str = "cpu",
    write: bool = True,
    out_name: str | None = None,
    robots: int = EVAL_ROBOTS,
    map: str | Map | None = None,
    max_steps: int | None = None,
    reward: RewardConfig | None = None,
    backend: str = "embedded",
    recorder: EpisodeRecorder | None = None,
    checkpoint: Path | None = None,
    temperature: float = 1.0,
    shield: ShieldSettings | None = None,
) -> dict[str, Any]:
    """Drive ``episodes`` with a run's network and return its metrics (written, with the trajectories CSV
    beside them, when ``write``).

    Up to ``robots`` episodes are driven at once as one fleet with one batched forward pass per step;
    episode ``i`` starts from ``reset(seed=seed + i)`` and samples from its own generator, so its result
    does not depend on how many are driven together. The world is evaluated as it is (no randomization).

    :param run_dir: a run folder written by ``navga3c train``
    :param episodes: episodes to drive
    :param greedy: take the most likely action instead of sampling
    :param random_policy: drive uniformly random actions on the run's task instead (the baseline)
    :param random_start: random start poses; default as in training
    :param seed: seed of the first episode's start and sampling
    :param on_step: receives a :class:`~navga3c.evaluation.policies.StepView` of every step of episode 0
    :param device: torch device
    :param write: write ``run_dir/eval.json`` (``eval-random.json`` for the random policy, or ``out_name``)
    :param out_name: the JSON's file name in ``run_dir``
    :param robots: episodes driven at once
    :param map: a map name, file, ``procedural`` (episode i on test map i) or ``validation``; default the run's
    :param max_steps: episode step limit; default the run's
    :param reward: the reward to score by; default the run's
    :param backend: the simulator backend (``navga3c.envs.fleets.backends()``)
    :param recorder: watches every step of every episode (e.g. :class:`navga3c.ros2.bag.EpisodeBags`)
    :param checkpoint: the checkpoint to drive (default: the latest, else the run's ``model.pt``)
    :param temperature: sample from softmax(logits / temperature) (1: the policy as trained)
    :param shield: drive behind the lidar safety shield with these settings (None: without it; see
        :class:`~navga3c.evaluation.policies.ShieldedPolicy`)
    """
    net, config = load_trained(run_dir, checkpoint, device=device)
    torch.set_num_threads(config.torch_threads)  # more threads than free cores make small batches crawl
    policy: FleetPolicy
    if random_policy:
        policy, name = ScriptedPolicy(baseline("random")), "random"
    else:
        policy = NetworkPolicy(net, greedy, on_step, device, temperature)
        name = "greedy" if greedy else "sampled" if temperature == 1 else f"sampled at temperature {temperature:g}"
    if shield is not None:
        policy = ShieldedPolicy(policy, shield)
    metrics, results = measure(
        policy,
        episodes,
        robots,
        seed,
        {"policy": name, "model": config.model, "shield": _shield_header(shield)},
        map=map or config.map,
        backend=backend,
        recorder=recorder,
        sim=config.sim.model_copy(update={"randomize": RandomizationConfig()}),  # evaluated as the world is
        max_steps=max_steps or config.max_steps,
        random_start=config.random_start if random_start is None else random_start,
        reward=reward or config.reward,
        task=config.task,
        pointnav=config.pointnav,
        spin_in_place=config.spin_in_place,
    )
    if write:
        _write(run_dir / (out_name or (RANDOM_POLICY_EVAL_FILE if random_policy else EVAL_FILE)), metrics, results)
    return metrics


def evaluate_baseline(
    name: str,
    out: Path | None,
    map: str | Map = "corridor",
    episodes: int = 20,
    random_start: bool = False,
    seed: int = 12345,
    max_steps: int = 2000,
    reward: RewardConfig | None = None,
    robots: int = EVAL_ROBOTS,
    out_name: str = EVAL_FILE,
    backend: str = "embedded",
    task: str = "wander",
    pointnav: PointNavConfig | None = None,
    recorder: EpisodeRecorder | None = None,
    spin_in_place: bool = False,
    shield: ShieldSettings | None = None,
) -> dict[str, Any]:
    """Drive ``episodes`` with a scripted baseline (no run folder needed); the metrics in the form of
    :func:`evaluate`'s.

    :param name: the baseline (:func:`navga3c.envs.baselines.baseline`)
    :param task: ``wander`` or ``pointnav`` (``oracle`` and ``straight-to-goal`` need a goal)
    :param pointnav: the PointNav task's settings (default :class:`~navga3c.envs.pointnav.PointNavConfig`'s)
    :param spin_in_place: with the task's spins in place (the ``dwa`` baseline uses them)
    :param out: folder for ``out_name`` and its trajectories CSV, or None to write nothing
    :param reward: the reward to score by (default :class:`~navga3c.envs.signals.RewardConfig`'s)
    :param out_name: the JSON's file name in ``out``

    Other parameters as :func:`evaluate`'s.
    """
    task_shape(task)
    if name in GOAL_BASELINES and task != "pointnav":
        raise ValueError(f"the {name} baseline drives to a goal: evaluate it on the pointnav task")
    scripted = ScriptedPolicy(baseline(name))
    metrics, results = measure(
        scripted if shield is None else ShieldedPolicy(scripted, shield),
        episodes,
        robots,
        seed,
        {"policy": name, "model": None, "shield": _shield_header(shield)},
        map=map,
        backend=backend,
        recorder=recorder,
        image_size=BASELINE_IMAGE_SIZE,
        max_steps=max_steps,
        random_start=random_start,
        reward=reward or RewardConfig(),
        task=task,
        pointnav=pointnav or PointNavConfig(),
        spin_in_place=spin_in_place,
    )
    if out is not None:
        _write(out / out_name, metrics, results)
    return metrics
