"""The eight models of the paper's Table I: which auxiliary heads exist and their loss scales β.

The paper prints D1P's second value under β_d2; a D1P model has no D2 head, so it is β_p.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AuxWeights:
    """β of each supervised auxiliary task; 0 means the head is not built."""

    d1: float = 0.0
    d2: float = 0.0
    p: float = 0.0


PRESETS: dict[str, AuxWeights] = {
    "none": AuxWeights(),
    "d1": AuxWeights(d1=1.0),
    "d2": AuxWeights(d2=1.0),
    "p": AuxWeights(p=1.0),
    "d1d2": AuxWeights(d1=10.0, d2=5.0),
    "d1p": AuxWeights(d1=10.0, p=5.0),
    "d2p": AuxWeights(d2=1.0, p=1.0),
    "d1d2p": AuxWeights(d1=10.0, d2=3.33, p=3.33),
}

PAPER_NAMES = {
    "none": "NavGA3C",
    "d1": "NavGA3C+D1",
    "d2": "NavGA3C+D2",
    "p": "NavGA3C+P",
    "d1d2": "NavGA3C+D1D2",
    "d1p": "NavGA3C+D1P",
    "d2p": "NavGA3C+D2P",
    "d1d2p": "NavGA3C+D1D2P",
}


def preset(name: str) -> AuxWeights:
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown model preset {name!r}: choose one of {', '.join(PRESETS)}") from None
