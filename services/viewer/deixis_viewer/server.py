"""The Rerun server that serves the page and the data, as a child process bound to one address.

Why a child: Rerun 0.41's in-process web server (`serve_web_viewer`) takes no bind address and listens on every
interface, while its CLI (`rerun --serve-web --bind IP`) puts both the page and the gRPC data port on the address
it is given (the same CLI `deixis view` runs). So the viewer starts the CLI's binary with its ports and memory
limit, waits until both ports listen, and logs into it over gRPC as any SDK would (the server's `/proxy`).

The child dies with the viewer: it is started from a thread that waits on it (the parent-death signal is sent
when the forking thread ends, so that thread lives exactly as long as the child), with a parent-death SIGTERM
(deixis_runtime.lifeline), so a SIGKILLed viewer leaves no server holding the ports; a clean stop terminates it.
If the child ends on its own, `exited()` says so and the viewer's loop fails, to be restarted whole.
"""

from __future__ import annotations

import importlib.util
import logging
import os
import socket
import subprocess
import threading
import time
from pathlib import Path

from deixis_runtime.lifeline import die_with_parent_preexec

log = logging.getLogger("deixis.viewer")


def rerun_binary() -> str:
    """The Rerun CLI's binary itself (not the `rerun` Python wrapper, a second process that would sit between)."""
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return override
    spec = importlib.util.find_spec("rerun_cli")  # the package of the binary, from the same wheel as rerun
    if spec is None or spec.origin is None:
        raise OSError("Rerun's CLI (package rerun_cli, part of rerun-sdk) is not installed")
    return str(Path(spec.origin).with_name("rerun"))


def _listening(host: str, port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex((host, port)) == 0


class RerunServer:
    """`rerun --serve-web` on `bind_ip`: the page on `web_port`, the data (gRPC, with its buffer for late viewers
    of `memory_limit`) on `grpc_port`."""

    def __init__(self, bind_ip: str, grpc_port: int, web_port: int, memory_limit: str) -> None:
        self.bind_ip, self.grpc_port, self.web_port = bind_ip, grpc_port, web_port
        self.host = "127.0.0.1" if bind_ip in ("0.0.0.0", "::", "") else bind_ip  # where this machine dials it
        self.argv = [rerun_binary(), "--serve-web", "--bind", bind_ip, "--port", str(grpc_port), "--web-viewer-port",
                     str(web_port), "--server-memory-limit", memory_limit]
        self.proc: subprocess.Popen[bytes] | None = None
        self.returncode: int | None = None
        self._started = threading.Event()
        self._error: BaseException | None = None
        self._keeper: threading.Thread | None = None

    def start(self, timeout_s: float = 30.0) -> RerunServer:
        """Start the child and wait until both ports listen; OSError if it cannot start or does not serve."""
        self._keeper = threading.Thread(target=self._keep, name="deixis-viewer-rerun", daemon=True)
        self._keeper.start()
        self._started.wait()
        if self._error is not None:
            raise OSError(f"cannot start the Rerun server {self.argv[0]}: {self._error}") from self._error
        deadline = time.monotonic() + timeout_s
        while not (_listening(self.host, self.grpc_port) and _listening(self.host, self.web_port)):
            if self.exited() is not None or time.monotonic() > deadline:
                self.stop()
                raise OSError(f"the Rerun server did not start serving on {self.bind_ip} ports {self.grpc_port} and "
                              f"{self.web_port} (exit status {self.returncode}; {' '.join(self.argv)})")
            time.sleep(0.05)  # polling the two ports the child opens
        log.info("Rerun server (pid %d) serving the page on %s:%d and the data on %s:%d", self.pid, self.bind_ip,
                 self.web_port, self.bind_ip, self.grpc_port)
        return self

    def _keep(self) -> None:
        """The thread that starts the child and waits on it: it lives as long as the child does."""
        env = dict(os.environ, RUST_LOG=os.environ.get("RUST_LOG", "warn"))  # its info lines are not ours to show
        try:
            # its own process group: a terminal's Ctrl-C reaches the viewer, which stops it after its last write,
            # and not the child first (the viewer would see its server gone and fail on the way out)
            self.proc = subprocess.Popen(self.argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, env=env,
                                         preexec_fn=die_with_parent_preexec(), process_group=0)
        except OSError as e:
            self._error = e
            return
        finally:
            self._started.set()
        self.returncode = self.proc.wait()

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    def exited(self) -> int | None:
        """The child's exit status once it has ended, else None."""
        return self.returncode if self.proc is not None and self.returncode is not None else None

    def stop(self, timeout_s: float = 5.0) -> None:
        """SIGTERM, then SIGKILL after `timeout_s`; returns once the child is gone."""
        proc = self.proc
        if proc is None:
            return
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                log.warning("the Rerun server (pid %d) did not stop within %.0f s; killing it", proc.pid, timeout_s)
                proc.kill()
                proc.wait()
        if self._keeper is not None:
            self._keeper.join(timeout_s)
