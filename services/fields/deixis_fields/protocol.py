"""The old path of the protocol file's types, kept for one release: they live in spec/protocol.py now.

tests/fields/test_golden.py imports them from here (it pins the golden trials and stays unchanged); new code
imports them from deixis_fields.spec.
"""

from .spec.protocol import Condition, ProtocolSpec, Saccade, Scoring, Stimulus

__all__ = ["Condition", "ProtocolSpec", "Saccade", "Scoring", "Stimulus"]
