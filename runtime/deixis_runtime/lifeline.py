"""A child's lifeline to the process that started it: when `deixis up` dies, even by SIGKILL, its children go too.

Why: a supervisor killed with SIGKILL runs no clean-up, and its router and services ran on under PID 1, still
publishing and holding the ports, so the next `deixis up` refused to start. The parent marks each child's
environment with its own pid (`child_env`); the child, first thing (`tie_to_parent`, from the CLI), asks Linux
for SIGTERM when its parent dies (prctl PR_SET_PDEATHSIG) and starts a watchdog on its parent's pid. SIGTERM
lets a service close its session as on any stop; the watchdog covers what the signal cannot: a parent that died
before the prctl (the check right after it), a platform without prctl, and a child that takes SIGTERM but hangs
in its stop (after `grace_s` it ends itself).

Linux sends the parent-death signal when the *thread* that forked the child ends, not the process; the
supervisor starts every child from its main thread, so the two are the same there. A process started without
the mark (compose, a user's shell) is not tied to anything. A child that is not Python (the viewer's Rerun
server) gets the same death signal from `die_with_parent_preexec`, set between fork and exec.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import signal
import threading
from collections.abc import Callable, Mapping

log = logging.getLogger("deixis.lifeline")

ENV = "DEIXIS_PARENT_PID"
PR_SET_PDEATHSIG = 1  # linux/prctl.h
POLL_S = 0.5  # how often the watchdog looks at its parent's pid
GRACE_S = 4.0  # after the parent's death, for a clean stop, before the child ends itself (as up's stop budget)


def child_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for a child that must not outlive this process: `base` (default os.environ) plus our pid."""
    env = dict(os.environ if base is None else base)
    env[ENV] = str(os.getpid())
    return env


def _set_pdeathsig(sig: int) -> bool:
    """Ask the kernel for `sig` when the parent dies; False where prctl is not there (not Linux)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def tie_to_parent(grace_s: float = GRACE_S, poll_s: float = POLL_S) -> bool:
    """In a child started with `child_env`: die with the parent. True if tied (the mark was there).

    The mark is taken out of the environment, so what this process starts in turn is not tied to our parent.
    """
    raw = os.environ.pop(ENV, None)
    if not raw:
        return False
    try:
        parent = int(raw)
    except ValueError:
        return False
    _set_pdeathsig(signal.SIGTERM)
    threading.Thread(target=_watch, args=(parent, grace_s, poll_s), name="deixis-lifeline", daemon=True).start()
    return True


def _watch(parent: int, grace_s: float, poll_s: float) -> None:
    """Poll the parent's pid; once we are another's child (reparented: the parent died), stop, then end."""
    stop = threading.Event()
    while os.getppid() == parent:
        stop.wait(poll_s)
    log.warning("the parent process (pid %d) is gone; stopping", parent)
    try:
        os.kill(os.getpid(), signal.SIGTERM)  # the clean stop, if the death signal has not asked for it already
    except OSError:
        pass
    stop.wait(grace_s)
    log.error("still running %.1f s after the parent died; ending now", grace_s)
    logging.shutdown()
    os._exit(1)


def die_with_parent_preexec(sig: int = signal.SIGTERM) -> Callable[[], None] | None:
    """For `Popen(preexec_fn=...)` of a child that cannot call `tie_to_parent` (a binary, such as Rerun's server):
    in the child, between fork and exec, ask for `sig` when this process dies, and end at once if it is gone
    already. None where prctl is not there.

    Why resolved here, before the fork: beside other threads (a Zenoh session's) the forked child may only make
    the foreign call, no import or lookup that could wait on a lock another thread held. The signal comes when
    the *thread* that forked the child ends, so a caller starts such a child from a thread that lives as long as
    the child does (one that waits on it).
    """
    try:
        prctl = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent, number = os.getpid(), int(sig)

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, number, 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)

    return preexec
