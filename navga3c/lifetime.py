"""No orphans: a child process asks Linux to SIGKILL it when its parent dies (``PR_SET_PDEATHSIG``).

Used by GA3C's agent processes and by the ROS masters and simulator nodes they start, so that a server
killed outright (SIGKILL) takes all of them with it.
"""

from __future__ import annotations

import ctypes
import os
import signal

PR_SET_PDEATHSIG = 1
_prctl = ctypes.CDLL(None, use_errno=True).prctl  # resolved at import, never in a freshly forked child


def die_with_parent(parent: int) -> None:
    """Be SIGKILLed when the process ``parent`` dies; exit at once if it already has (it may die first)."""
    _prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)
