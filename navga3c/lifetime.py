"""No orphans: a child process asks Linux to SIGKILL it when its parent dies (``PR_SET_PDEATHSIG``).

Used by GA3C's agent processes and by the ROS masters and simulator nodes they start
(:class:`ChildProcess`), so that a server killed outright (SIGKILL) takes all of them with it.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
from pathlib import Path

PR_SET_PDEATHSIG = 1
STOP_TIMEOUT = 5.0
_prctl = ctypes.CDLL(None, use_errno=True).prctl  # resolved at import, never in a freshly forked child


def die_with_parent(parent: int) -> None:
    """Be SIGKILLed when the process ``parent`` dies; exit at once if it already has (it may die first)."""
    _prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)


class ChildProcess:
    """A child process in its own session, killed with its parent, stopped by its process group."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log_path: Path) -> None:
        self.name, self.log_path = name, log_path
        parent = os.getpid()
        with log_path.open("ab") as out:
            self.popen = subprocess.Popen(
                argv,
                env={**os.environ, **env},
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=lambda: die_with_parent(parent),
            )
        self.pid = self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def exit_report(self) -> str:
        """How the process ended and the end of its log."""
        code = self.popen.poll()
        how = "is still running" if code is None else f"exited with code {code}"
        report = f"the {self.name} (pid {self.pid}) {how}"
        tail = self.log_path.read_text(errors="replace").strip().splitlines()[-5:] if self.log_path.exists() else []
        return report + (f"; its log {self.log_path} ends: {' | '.join(tail)}" if tail else "")

    def stop(self) -> None:
        """SIGTERM to its process group, SIGKILL after ``STOP_TIMEOUT``; only while the leader is unreaped."""
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if self.popen.poll() is not None:
                return
            os.killpg(self.pid, sig)
            try:
                self.popen.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                continue
