"""One log format for every process, so `deixis up`'s merged output stays readable."""

from __future__ import annotations

import logging
import sys


def setup_logging(level: str = "INFO", name: str = "deixis") -> None:
    logging.basicConfig(
        level=level.upper(),
        stream=sys.stderr,
        format=f"%(asctime)s %(levelname)-7s {name}: %(message)s",
        datefmt="%H:%M:%S",
        force=True,
    )
