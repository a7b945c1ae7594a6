"""The noise blocks every method shares: per-trial random numbers drawn in blocks of steps ahead of the dynamics.

Why blocks: a trial-step needs fresh noise for every field unit and node, from one `default_rng([seed, trial])`
per trial (the model's noise convention). *When* it is drawn is free: a generator's standard_normal fills its
output sequentially, so one (C, Z) draw gives exactly the numbers of C successive (1, Z) draws. So a block of
steps is drawn and turned into noise at once (vectorized over steps and trials, the per-step work only adds
it), and trial k of a batch still sees exactly the noise of trial k run alone, whatever the block lengths.

Drawn ahead, off the critical path: `refill(horizon)` draws the steps of the current `Simulator.step(n)` request in
blocks, the next block on a thread while the engine integrates this one; and when the request ends inside the
current block, one more block of LOOKAHEAD_STEPS steps (fewer for a big batch) is drawn ahead on the thread,
for the next request. Why: run_condition steps a trial 25 steps at a time and the live service 33 a frame, so
with draws only within a request every request's first block was drawn on the integrating thread (at batch 1
all of them: the prefetch thread idled). The stream is the same: a block is the next rows of each trial's own
generator, whatever the blocks' lengths, so a trial's noise does not depend on the lookahead (tested bit for
bit against an engine without it). The price is draws left unused when a trial stops (at most the rest of the
current block and one block ahead: `drawn_steps`), on the thread. A live change that changes how many numbers a
step draws (a spectral field's σ_q) rewinds the generators to the first unused step (their states are kept
before each block drawn ahead), so it too gives what an engine that never drew ahead would. Where no core is
free (a drawn-ahead block not ready and the wait as long as its drawing), blocks are drawn when needed for a
while (SERIAL_BLOCKS), as the hand-over costs CPU that only a free core repays (BlockNoise._wait_timed).

A method is a subclass (`Z`, `raw_dtype`, `_derive`); the methods and their registry: __init__.py.
"""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

import numpy as np

DERIVE_TRIAL_STEPS = 128  # trial-steps drawn and derived together (cache-sized)
BLOCK_TRIAL_STEPS = 4096  # trial-steps per block: the block (B × C × D numbers) stays a few tens of MB
MAX_BLOCK_STEPS = 256
MIN_BLOCK_STEPS = 8  # a big batch's blocks: at least this many steps, unless a raw block would pass MAX_BLOCK_BYTES
MAX_BLOCK_BYTES = 1 << 30  # one raw block of a huge batch (100,000 trials: 1 GB a step), there are four
LOOKAHEAD_STEPS = 64  # steps drawn ahead past a request (a batch: at most a block); 0: only within the request
PARALLEL_TRIALS = 256  # a fill of more trials than this is split over the pool's threads (all but one)
SERIAL_BLOCKS = 16  # blocks drawn when needed after drawing ahead was found to run serially; then it is tried again
SERIAL_WAIT_SHARE = 0.5  # ... found so: the block was not ready and the wait took this share of its drawing time
_POOL: ThreadPoolExecutor | None = None

Smoothed = list[tuple[slice, np.ndarray]]  # (field slice, its sum-normalized σ_q kernel) per smoothed field


def _workers() -> int:
    return max(1, min(8, os.cpu_count() or 1))


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(_workers(), thread_name_prefix="deixis-noise")
    return _POOL


def block_steps(trials: int, Z: int, itemsize: int = 8) -> int:
    """Steps per block for `trials` trials of Z draws: BLOCK_TRIAL_STEPS trial-steps, within [8, 256] steps,
    and fewer than 8 only where a raw block of 8 would pass MAX_BLOCK_BYTES (a GPU's batch of 100,000)."""
    lo = max(1, min(MIN_BLOCK_STEPS, MAX_BLOCK_BYTES // max(1, trials * Z * itemsize)))
    return int(max(lo, min(MAX_BLOCK_STEPS, BLOCK_TRIAL_STEPS // max(1, trials))))


class BlockNoise:
    """Blocks of q·√Δt-scaled noise per trial and step, double-buffered, drawn ahead on a thread.

    A subclass says how many numbers a step draws (`Z`, `raw_dtype`) and how they become the (trials, steps,
    D) noise (`_derive`). While the engine integrates one block, the next one is drawn on a background thread
    (numpy's generators and FFTs release the GIL): the rest of the request, else `lookahead` steps past it
    (module docstring). Only that thread touches the generators while it runs; everything that changes them or
    the block waits for it first.
    """

    method = ""

    def __init__(self, rngs: list[np.random.Generator], D: int, dtype: type, prefetch: bool = True,
                 lookahead: int | None = None) -> None:
        self.rngs, self.D, self.dtype, self.prefetch = rngs, D, dtype, prefetch
        self.C = block_steps(len(rngs), D)
        # steps drawn ahead past a request (0: none; prefetch off: none); None: LOOKAHEAD_STEPS as it is now
        self.lookahead = LOOKAHEAD_STEPS if lookahead is None else lookahead
        self.n_block = self.k = 0  # steps in the current block, steps of it used
        self.Z, self.raw_dtype = D, dtype
        self.amp: np.ndarray = np.zeros(D, dtype)
        self._pairs: list[list[np.ndarray]] = []  # [raw, block] current and drawn-ahead
        self._cur = 0
        self._ahead = 0  # steps drawn ahead into the other pair (0: none)
        self._futures: list[Future] = []
        # the generators' states before each pair's block, where it was drawn past a request (None: within
        # one, so it is used up before the request returns): what a rewind goes back to
        self._states: list[list[Mapping[str, Any]] | None] = [None, None]
        self.drawn_steps = 0  # steps drawn so far (every trial): the bench sets it beside the steps used
        self._fill_s = 0.0  # the wall time of the last block drawn ahead (its slowest part)
        self.serial_blocks = 0  # blocks still to draw when needed, not ahead (_wait_timed)
        self.serial_switches = 0  # how often drawing ahead was found not to run beside the step

    @property
    def raw(self) -> np.ndarray:
        """The current block's draws, (trials, C, Z)."""
        return self._pairs[self._cur][0]

    @property
    def block(self) -> np.ndarray:
        """The current block's noise, (trials, C, D); steps k..n_block-1 are still to be used."""
        return self._pairs[self._cur][1]

    def _wait(self) -> None:
        futures, self._futures = self._futures, []
        for fut in futures:
            fut.result()

    def configure(self, amp: np.ndarray, smoothed: Smoothed) -> None:
        """New amplitudes and smoothing kernels (compile / live change): re-derive the unused drawn steps."""
        self._wait()
        self.amp = amp.astype(self.dtype)
        Z = self.Z
        self._layout(smoothed)
        if not self._pairs or self.Z != Z:  # the number of draws per step changed: fresh buffers
            if self.remaining or self._ahead:
                self._rewind(Z)
            self._alloc()
        if self.remaining:
            self._derive(self.raw[:, self.k:self.n_block], self.block[:, self.k:self.n_block])
        if self._ahead:
            raw, block = self._pairs[1 - self._cur]
            self._derive(raw[:, :self._ahead], block[:, :self._ahead])

    def _rewind(self, Z: int) -> None:
        """Put every generator back where an engine that never drew ahead would be: before the first unused
        step (the states kept before a block drawn past a request; the used steps of it drawn again, Z each)."""
        if self.remaining:
            states, used = self._states[self._cur], self.k
        else:
            states, used = self._states[1 - self._cur], 0
        if states is None:
            raise ValueError("a live change of the noise layout needs the drawn block used up first")
        for rng, st in zip(self.rngs, states, strict=True):
            rng.bit_generator.state = st
            if used:
                rng.standard_normal((used, Z), dtype=self.raw_dtype)
        self.drawn_steps -= self.remaining + self._ahead
        self._cur = self.n_block = self.k = self._ahead = 0
        self._states = [None, None]

    def _alloc(self) -> None:
        B = len(self.rngs)
        self._pairs = [[np.zeros((B, self.C, self.Z), self.raw_dtype), np.zeros((B, self.C, self.D), self.dtype)]
                       for _ in range(2 if self.prefetch else 1)]
        self._cur = self.n_block = self.k = self._ahead = 0
        self._states = [None, None]

    def _layout(self, smoothed: Smoothed) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _derive(self, raw: np.ndarray, block: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def restart(self, rngs: list[np.random.Generator]) -> None:
        """Fresh generators on the same buffers (a reseeded engine, as many trials): nothing drawn or ahead.

        Why: a live service reseeds its engine every trial; new blocks would be ~10 MB of fresh pages to
        fault in each time, in the noise thread's first blocks.
        """
        self._wait()
        if len(rngs) != len(self.rngs):
            raise ValueError(f"restart needs {len(self.rngs)} generators, got {len(rngs)}")
        self.rngs = list(rngs)
        self._cur = self.n_block = self.k = self._ahead = self.drawn_steps = 0
        self._states = [None, None]

    def select(self, keep: np.ndarray) -> None:
        self._wait()
        self.rngs = [self.rngs[i] for i in keep]
        self._pairs = [[raw[keep], block[keep]] for raw, block in self._pairs]
        self._states = [None if st is None else [st[i] for i in keep] for st in self._states]

    @property
    def remaining(self) -> int:
        """Steps left in the current block before the next draw."""
        return self.n_block - self.k

    def refill(self, horizon: int | None = None) -> None:
        """Make the next block current: min(C, horizon) steps (drawn ahead when prefetching), then draw ahead.

        `horizon` is how many steps the current request still integrates (None: a whole block). The block
        drawn ahead is the rest of the request, or, where the request ends in this block, `lookahead` steps
        past it (min(C, lookahead)), for the next request.
        """
        self._wait_timed()
        horizon = self.C if horizon is None else max(1, int(horizon))
        if self._ahead:
            self._cur, s, self._ahead = 1 - self._cur, self._ahead, 0
        else:
            s = min(self.C, horizon)
            self._states[self._cur] = None
            self._fill(self.raw, self.block, s)
        self.n_block, self.k = s, 0
        ahead, past = min(self.C, horizon - s), False
        if ahead <= 0 and self.lookahead > 0:
            ahead, past = min(self.C, self.lookahead), True
        if self.prefetch and ahead > 0 and self.serial_blocks > 0:
            self.serial_blocks -= 1  # no core to spare lately: the next block is drawn when it is needed, here
        elif self.prefetch and ahead > 0:
            other = 1 - self._cur
            raw, block = self._pairs[other]
            self._states[other] = [rng.bit_generator.state for rng in self.rngs] if past else None
            self._ahead = ahead
            self.drawn_steps += ahead
            self._fill_s = 0.0
            self._futures = [_pool().submit(self._fill_timed, raw, block, ahead, lo, hi)
                             for lo, hi in self._parts()]

    def _wait_timed(self) -> None:
        """_wait, and if the block drawn ahead was not ready and the wait took most of its drawing time (the
        thread ran while this one waited, not beside it: no core was free), draw the next SERIAL_BLOCKS blocks
        here when they are needed. Why: with no free core, drawing on a thread only adds its hand-over (the
        thread's wake-ups and the block crossing to the other core: 10-20 % more CPU a step, measured under load); with
        one, it takes the draws off the step's critical path. Only when the draws are made changes, not what
        they are (the stream is the same)."""
        if not self._futures:
            return
        ready = all(f.done() for f in self._futures)
        t0 = time.perf_counter()
        self._wait()
        if not ready and time.perf_counter() - t0 >= SERIAL_WAIT_SHARE * self._fill_s:
            self.serial_blocks = SERIAL_BLOCKS
            self.serial_switches += 1

    def _fill_timed(self, raw: np.ndarray, block: np.ndarray, s: int, first: int, stop: int) -> None:
        t0 = time.perf_counter()
        self._fill_trials(raw, block, s, first, stop)
        self._fill_s = max(self._fill_s, time.perf_counter() - t0)

    def _parts(self) -> list[tuple[int, int]]:
        """The trials' ranges drawn by one thread each: all of them, or, for a big batch where the pool has
        threads to spare (a GPU's host), one range per thread but one (the integrating thread's core)."""
        B, parts = len(self.rngs), max(1, _workers() - 1)
        if B <= PARALLEL_TRIALS or parts == 1:
            return [(0, B)]
        edges = np.linspace(0, B, parts + 1).astype(int)
        return [(int(a), int(b)) for a, b in itertools.pairwise(edges) if b > a]

    def _fill(self, raw: np.ndarray, block: np.ndarray, steps: int | None = None) -> None:
        """Draw `steps` steps of every trial from its own generator, here (the pool's threads: _fill_trials)."""
        s = self.C if steps is None else steps
        self._fill_trials(raw, block, s, 0, len(self.rngs))
        self.drawn_steps += s

    def _fill_trials(self, raw: np.ndarray, block: np.ndarray, s: int, first: int, stop: int) -> None:
        """Draw s steps of trials first..stop-1 (in order: the stream is the per-step one), and derive them.

        Trials go in groups of about DERIVE_TRIAL_STEPS trial-steps, drawn and derived at once, so that a
        group's raw and derived noise stay in cache between the draw and the transform.
        """
        g = max(1, DERIVE_TRIAL_STEPS // s)
        for lo in range(first, stop, g):
            hi = min(stop, lo + g)
            for i in range(lo, hi):
                self.rngs[i].standard_normal((s, self.Z), dtype=self.raw_dtype, out=raw[i, :s])
            self._derive(raw[lo:hi, :s], block[lo:hi, :s])
