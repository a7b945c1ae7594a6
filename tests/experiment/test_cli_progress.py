"""`deixis experiment` as a user runs it: progress on stderr per scenario and trial, and Ctrl-C keeps what finished.

A real process with its real services (a short run: two scenarios of one one-second trial); SIGINT is sent
once the second scenario runs, as a Ctrl-C would come, and the finished scenario must be in summary.json.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time


def _lines(stream, out: queue.Queue) -> None:
    for line in stream:
        out.put(line)
    out.put(None)


def _next_line(lines: queue.Queue, deadline: float) -> str | None:
    try:
        return lines.get(timeout=max(0.0, deadline - time.monotonic()))
    except queue.Empty:
        raise AssertionError("no progress line before the deadline") from None


def test_ctrl_c_writes_the_finished_scenarios_as_a_partial_summary_and_exits_130_with_one_line(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "deixis_runtime.cli", "experiment", "--scenarios", "object,congruent", "--trials",
         "1", "--duration-s", "1", "--viewer", "off", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(proc.stderr, lines), daemon=True).start()
    seen: list[str] = []
    try:
        deadline = time.monotonic() + 300
        while not seen or "congruent: running" not in seen[-1]:
            line = _next_line(lines, deadline)
            assert line is not None, "".join(seen)
            seen.append(line)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(120) == 130
        rest = []
        while (line := _next_line(lines, time.monotonic() + 10)) is not None:
            rest.append(line)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = "".join(seen)
    assert "scenario object (1 of 2)" in text and "object: trial 1/1: " in text and "object: done" in text, text
    assert not any("Traceback" in ln for ln in rest), rest
    assert [ln for ln in rest if ln.strip()][-1] == (
        f"deixis experiment: interrupted during congruent; 1 of 2 scenario(s) finished: object; "
        f"{out / 'summary.json'} (partial)\n"), rest
    summary = json.loads((out / "summary.json").read_text())
    assert summary["partial"] is True and summary["interrupted_in"] == "congruent"
    assert [r["scenario"] for r in summary["scenarios"]] == ["object"]
    assert summary["scenarios"][0]["trials"] == 1
