"""The eight models of the paper's Table I: the loss scale β of each supervised auxiliary task they train
(:mod:`navga3c.model.aux_tasks`); a task without a β has no head.

The paper prints D1P's second value under β_d2; a D1P model has no D2 head, so it is β_p.
:data:`MORE_PRESETS` are models beyond the paper (not in Table I): D1D2 with the nearness head.
"""

from __future__ import annotations

from collections.abc import Mapping

from navga3c.model.aux_tasks import tasks_of

AuxWeights = Mapping[str, float]  # auxiliary task name → β

PRESETS: dict[str, AuxWeights] = {
    "none": {},
    "d1": {"d1": 1.0},
    "d2": {"d2": 1.0},
    "p": {"p": 1.0},
    "d1d2": {"d1": 10.0, "d2": 5.0},
    "d1p": {"d1": 10.0, "p": 5.0},
    "d2p": {"d2": 1.0, "p": 1.0},
    "d1d2p": {"d1": 10.0, "d2": 3.33, "p": 3.33},
}
MORE_PRESETS: dict[str, AuxWeights] = {"d1d2n": {"d1": 10.0, "d2": 5.0, "n": 5.0}}


def model_name(name: str) -> str:
    """A preset's name in the paper's form: NavGA3C and the titles of the tasks it trains (``d1d2p`` →
    ``NavGA3C+D1D2P``)."""
    titles = "".join(task.title for task in tasks_of(preset(name)))
    return f"NavGA3C+{titles}" if titles else "NavGA3C"


def preset(name: str) -> AuxWeights:
    """The β weights of a Table I preset or of one of :data:`MORE_PRESETS`."""
    known = PRESETS | MORE_PRESETS
    try:
        return known[name]
    except KeyError:
        raise ValueError(f"unknown model preset {name!r}: choose one of {', '.join(known)}") from None
