"""`deixis record --out DIR` and `deixis replay DIR`: a run's messages into an MCAP file and back onto the bus.

Replay has two clocks. `timed` (the default) keeps the recorded gaps (scaled by `--speed`). `--fast` goes as
fast as the pipeline acknowledges: after each camera frame it waits for the fields service's StepAck of that
frame's (trial, seq), as robot_sim's lock-step clock does, so every frame is integrated and a replay into
perception, features, gesture_nets and fields gives the same saccades as the run that was recorded.
Replayed payloads are the recorded bytes, unchanged; the publisher blocks rather than drops.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

import zenoh

from deixis_proto import ACK, CAMERA, CameraFrame, StepAck, current_key, decode

from ..bus import matching
from . import bag
from .join import joined, key_expr, raw_subscriber


def cmd_record(args: argparse.Namespace) -> int:
    out = Path(args.out)
    lock = threading.Lock()
    done = threading.Event()
    with joined(args, "record") as bus:
        writer = bag.BagWriter(out, bus.prefix)

        def on_sample(sample: zenoh.Sample) -> None:
            stamp = sample.timestamp
            pub_ns = int(stamp.get_time().timestamp() * 1e9) if stamp is not None else None
            with lock:
                if done.is_set():
                    return
                writer.add(str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes(), None, pub_ns)
                if args.count and writer.count >= args.count:
                    done.set()

        exprs = [key_expr(bus.prefix, k) for k in args.keys.split(",") if k] or [f"{bus.prefix}/**"]
        subs = [bus.session.declare_subscriber(e, on_sample) for e in exprs]
        sys.stderr.write(f"deixis record: {', '.join(exprs)} -> {writer.path} (Ctrl-C stops)\n")
        try:
            done.wait(args.seconds if args.seconds > 0 else None)
        except KeyboardInterrupt:
            pass
        finally:
            done.set()
            for s in subs:
                s.undeclare()
            with lock:
                writer.close()
    keys = len(writer._channels)
    print(f"recorded {writer.count} messages on {keys} keys to {writer.path}")
    return 0 if writer.count else 1


class AckWait:
    """The newest (trial, seq) the fields service acknowledged, and a way to wait for one."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.acked: set[tuple[int, int]] = set()

    def on_sample(self, sample: zenoh.Sample) -> None:
        try:
            ack = decode(sample.payload.to_bytes(), StepAck, str(sample.key_expr))
        except ValueError:
            return
        with self.cond:
            self.acked.add((ack.stamp.trial, ack.stamp.seq))
            self.cond.notify_all()

    def wait(self, key: tuple[int, int], timeout_s: float) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: key in self.acked, timeout_s)


def cmd_replay(args: argparse.Namespace) -> int:
    path = bag.bag_path(Path(args.folder))
    if not path.exists():
        sys.stderr.write(f"deixis replay: no recording at {path}\n")
        return 2
    keys = [k for k in args.keys.split(",") if k] or None
    for k in keys or ():
        if current_key(k) != k:  # bag.read maps it, as it maps an old recording's keys
            sys.stderr.write(f"deixis: {k} is deprecated, now {current_key(k)}\n")
    messages = list(bag.read(path, keys))
    if not messages:
        sys.stderr.write(f"deixis replay: {path} holds no messages" + (f" on {args.keys}" if keys else "") + "\n")
        return 1
    acks = AckWait()
    with joined(args, "replay") as bus:
        camera_key = CAMERA.key(bus.prefix)
        pubs = {k: bus.session.declare_publisher(k, encoding=zenoh.Encoding(e),
                                                 congestion_control=zenoh.CongestionControl.BLOCK)
                for k, e in {m.key: m.encoding for m in messages}.items()}
        try:
            with raw_subscriber(bus, ACK.key(bus.prefix), acks.on_sample), \
                    raw_subscriber(bus, ACK.alias_key(bus.prefix), acks.on_sample):
                _await_subscribers(pubs, args.wait_s)
                sent, missed = _play(args, messages, pubs, camera_key, acks)
        except KeyboardInterrupt:
            sent, missed = -1, 0
        finally:
            for p in pubs.values():
                p.undeclare()
    if sent >= 0:
        print(f"replayed {sent} messages from {path}" + (f"; {missed} frames not acknowledged in "
                                                         f"{args.ack_timeout_s:g} s" if missed else ""))
    return 0


SUBSCRIBER_GRACE_S = 1.0


def _await_subscribers(pubs: dict, wait_s: float) -> None:
    """Wait until every replayed key has a subscriber, for at most `wait_s`; once one has, the others get only
    `SUBSCRIBER_GRACE_S` more: a recording holds keys nobody here reads (robot_sim's truth without a viewer),
    and waiting the whole `wait_s` for them only delayed every replay."""
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        matched = [matching(p) for p in pubs.values()]
        if all(matched):
            return
        if any(matched):
            deadline = min(deadline, time.monotonic() + SUBSCRIBER_GRACE_S)
        time.sleep(0.05)  # polling Zenoh's matching status until the subscribers are there
    idle = sorted(k for k, p in pubs.items() if not matching(p))
    if idle:
        sys.stderr.write(f"deixis replay: no subscriber for {', '.join(idle)}; replaying anyway\n")


def _play(args: argparse.Namespace, messages: list[bag.Recorded], pubs: dict, camera_key: str,
          acks: AckWait) -> tuple[int, int]:
    t_rec0, t0 = messages[0].log_time_ns, time.monotonic()
    sent = missed = 0
    pending: tuple[int, int] | None = None  # the last frame sent, not yet known to be acknowledged
    for m in messages:
        if args.fast and m.key == camera_key:
            # the ack of frame N is awaited before frame N+1, not right after frame N: what robot_sim published
            # after frame N (its eye state, its truth) goes out first, as it did in the recorded run
            if pending is not None and not acks.wait(pending, args.ack_timeout_s):
                missed += 1
            stamp = decode(m.payload, CameraFrame, m.key).stamp
            pending = (stamp.trial, stamp.seq)
        elif not args.fast:
            due = t0 + (m.log_time_ns - t_rec0) / 1e9 / args.speed
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # the recorded gap: this is the timed replay's clock
        pubs[m.key].put(m.payload)
        sent += 1
    if pending is not None and not acks.wait(pending, args.ack_timeout_s):
        missed += 1
    return sent, missed
