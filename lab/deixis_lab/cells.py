"""A results table's "median [lo, hi]" cell: one figure with its 95 % confidence interval, the same way in every
results file.

Why one helper: the cueing study's, the paired reproduction's and the 2-D experiment's generators each wrote this
cell themselves, with the same parts in three spellings (the "–" of a figure that is not there, the "+" of a
median or an upper bound that lies on censored trials, the scale of a share shown in percent). One function says
what a cell shows; the generators differ only in what they pass it.

A summary (`summary_cell`) is a dict as the studies write it: `median`, its interval under `median_ci95` or
`ci95` (the keys tried in the order given), `median_censored` and `ci_upper_censored` where trials without an
event were counted at the window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

MISSING = "–"  # a figure that is not there (no trials, no event, not measured)


def _number(x: Any) -> bool:
    return x is not None and not (isinstance(x, float) and not math.isfinite(x))


def ci_cell(median: Any, ci: Sequence[Any] | None = None, fmt: str = "{:.0f}", scale: float = 1.0,
            median_censored: bool = False, upper_censored: bool = False) -> str:
    """`median [lo, hi]`, each `fmt` of the value times `scale`; "+" after a censored median and inside the
    bracket after a censored upper bound; the median alone where the interval is missing; "–" where the median
    is (None, NaN or infinite)."""
    if not _number(median):
        return MISSING

    def show(x: Any) -> str:
        return fmt.format(x if scale == 1.0 else x * scale)  # an int stays an int for `fmt`

    text = show(median) + ("+" if median_censored else "")
    if ci and _number(ci[0]) and ci[1] is not None:
        text += f" [{show(ci[0])}, {show(ci[1])}{'+' if upper_censored else ''}]"
    return text


def summary_cell(d: dict[str, Any] | None, fmt: str = "{:.0f}", keys: Sequence[str] = ("median_ci95", "ci95"),
                 scale: float = 1.0) -> str:
    """`ci_cell` of a summary dict (the module docstring's keys); "–" for None or an empty dict."""
    if not d:
        return MISSING
    ci = next((d[k] for k in keys if d.get(k)), None)
    return ci_cell(d.get("median"), ci, fmt, scale, bool(d.get("median_censored")), bool(d.get("ci_upper_censored")))
