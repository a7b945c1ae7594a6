"""Leaving a long-running bus process at once, once its session is closed: no interpreter finalization.

Why: a service or router that closed its Zenoh session cleanly still spent 2-4 s (quiet) and far more under load
in interpreter finalization ("Garbage-collecting", no Python frame: dropping Zenoh and torch objects, joining
threads), long enough that `deixis up` took it for a process that ignored SIGTERM and SIGKILLed it (the exit hang
of platform-notes §1.7 in another guise). Everything worth keeping is done by then: the session is closed, the
service's teardown ran; what is left to run is the atexit handlers (e.g. a recording's flush) and the stdio
buffers, which `exit_now` runs itself before `os._exit`.
"""

from __future__ import annotations

import atexit
import logging
import os
import sys


def exit_now(code: int) -> None:
    """Run the atexit handlers, flush the logs and stdio, then end the process with `code` without finalizing."""
    try:
        atexit._run_exitfuncs()
    except Exception:  # a failing handler must not turn a clean stop into a hang or a traceback
        pass
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:
            pass
    os._exit(code)
