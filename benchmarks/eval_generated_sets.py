"""Evaluating a run on a generated set (``validation``, ``procedural``, ``:FAMILY``): its maps as one fleet, a
map per episode and the network's steps batched over the robots, against a fleet of one robot per map (how
such a set was driven before), rounds alternating, in one process; and whether every episode came out the
same both ways.

    .venv/bin/python benchmarks/eval_generated_sets.py RUN_DIR [--episodes 10] [--max-steps 200] [--rounds 3]
        [--map validation] [--json benchmarks/results/eval-generated-sets.json]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

from navga3c.bench.report import report
from navga3c.evaluation.episodes import map_blocks
from navga3c.evaluation.evaluate import evaluate

SEED = 30_000


def one_fleet(run: Path, map: str, episodes: int, max_steps: int) -> list[dict[str, Any]]:
    metrics = evaluate(run, episodes=episodes, random_start=True, seed=SEED, map=map, max_steps=max_steps, write=False)
    return list(metrics["per_episode"])


def fleet_per_map(run: Path, map: str, episodes: int, max_steps: int) -> list[dict[str, Any]]:
    return [
        evaluate(run, episodes=1, random_start=True, seed=SEED + i, map=world, max_steps=max_steps, write=False)[
            "per_episode"
        ][0]
        for i, (world, _) in enumerate(map_blocks(map, episodes))
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path)
    parser.add_argument("--map", default="validation")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--max-steps", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/eval-generated-sets.json"))
    args = parser.parse_args()
    rows, ratios, identical = [], [], True
    for round_ in range(args.rounds):
        seconds: dict[str, float] = {}
        results: dict[str, list[dict[str, Any]]] = {}
        for name, way in (("one fleet", one_fleet), ("a fleet per map", fleet_per_map)):
            start = time.perf_counter()
            episodes = way(args.run, args.map, args.episodes, args.max_steps)
            seconds[name] = time.perf_counter() - start
            steps = sum(e["steps"] for e in episodes)
            results[name] = episodes
        same = sum(a == b for a, b in zip(results["one fleet"], results["a fleet per map"], strict=True))
        identical &= same == args.episodes
        ratios.append(seconds["a fleet per map"] / seconds["one fleet"])
        rows.append({"round": round_, "steps": steps, "one fleet s": seconds["one fleet"],
                     "a fleet per map s": seconds["a fleet per map"], "ratio": ratios[-1],
                     "identical episodes": f"{same}/{args.episodes}"})  # fmt: skip
    summary = {"run": str(args.run), "map": args.map, "episodes": args.episodes, "max_steps": args.max_steps,
               "median_ratio": statistics.median(ratios), "every_episode_identical": identical}  # fmt: skip
    report("evaluation on a generated set: one fleet against a fleet per map", rows, summary, args.json)


if __name__ == "__main__":
    main()
