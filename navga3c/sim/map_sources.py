"""Where a robot's maps come from: one map, or a distribution it moves through every few episodes.

:class:`MapSource` reads a map argument (``--map``, ``TrainConfig.map``):

- a shipped map name or a map file: that map, always;
- ``procedural``: procedural corridor maps (:mod:`navga3c.sim.procedural`) of training seeds, 2000 and
  up, drawn at random (the test seeds 0–999 and the validation seeds 1000–1999 never are);
  ``procedural:FAMILY`` the same in another family (``slots``, ``halls``, ``rooms``, ``mixed``, ``mazes``),
  ``procedural:all`` a family drawn at random for each map (every one but ``mazes``), and families joined
  by ``+`` (``procedural:all+mazes``, ``procedural:corridors+mazes``) a family drawn among those;
- a folder of ``.yaml`` maps, or a comma-separated list of maps: one of them at random;
- a list of :class:`~navga3c.sim.maps.Map`: one of them at random (an evaluation names each episode's).

Every map of a folder or list is loaded when the source is made, so a bad file is one clear error before
anything starts.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from navga3c.sim.maps import Map, MapError, load_map
from navga3c.sim.procedural import ALL_FAMILIES, FAMILIES, VALIDATION_SEEDS, Family, GeneratorConfig, generate

PROCEDURAL = "procedural"
EVERY_FAMILY = "all"
FIRST_TRAINING_SEED = VALIDATION_SEEDS.stop  # 2000: after the test and the validation seeds
TRAINING_SEEDS = 10**9  # training draws seeds from FIRST_TRAINING_SEED to FIRST_TRAINING_SEED + TRAINING_SEEDS


class MapSource:
    """One map (``fixed``) or several to draw from."""

    def __init__(self, spec: str | Path | Map | Sequence[Map]) -> None:
        self._maps: list[Map] = []
        self._first: Map | None = None
        self._families: tuple[Family, ...] = ()
        if isinstance(spec, Map):
            self._maps = [spec]
        elif isinstance(spec, Sequence) and not isinstance(spec, str):
            if not spec:
                raise MapError("an empty list of maps")
            self._maps = list(spec)
        elif (families := procedural_families(str(spec))) is not None:
            self._families = families
        else:
            self._maps = [load_map(name) for name in _names(str(spec))]

    @property
    def fixed(self) -> bool:
        return len(self._maps) == 1

    def first(self) -> Map:
        """The map before anything is drawn."""
        if self._first is None:
            family = GeneratorConfig(family=self._families[0]) if self._families else None
            self._first = self._maps[0] if self._maps else generate(FIRST_TRAINING_SEED, family)
        return self._first

    def draw(self, rng: np.random.Generator) -> Map:
        if not self._maps:
            families = self._families  # one family draws nothing for it: corridor streams stay as they were
            family = families[int(rng.integers(len(families)))] if len(families) > 1 else families[0]
            seed = FIRST_TRAINING_SEED + int(rng.integers(TRAINING_SEEDS))
            return generate(seed, GeneratorConfig(family=family))
        return self._maps[int(rng.integers(len(self._maps)))]


def procedural_families(spec: str) -> tuple[Family, ...] | None:
    """The families a ``procedural[:FAMILY|:all][+FAMILY...]`` argument names (in order, each once), or None
    for any other argument.

    :raises MapError: an unknown family
    """
    name, sep, names = spec.partition(":")
    if name != PROCEDURAL:
        return None
    if not sep:
        return ("corridors",)
    families: list[Family] = []
    for family in names.split("+"):
        if family == EVERY_FAMILY:
            families += ALL_FAMILIES
            continue
        known = [f for f in FAMILIES if f == family]
        if not known:
            raise MapError(
                f"{spec!r}: no procedural family {family!r}: choose {', '.join(FAMILIES)} or {EVERY_FAMILY} "
                "(several joined by '+')"
            )
        families += known
    return tuple(dict.fromkeys(families))


def _names(spec: str) -> list[str | Path]:
    if "," in spec:
        return [name.strip() for name in spec.split(",") if name.strip()]
    folder = Path(spec)
    if folder.is_dir():
        files = sorted(folder.glob("*.yaml"))
        if not files:
            raise MapError(f"{folder}: a map folder with no .yaml map in it")
        return list(files)
    return [spec]
