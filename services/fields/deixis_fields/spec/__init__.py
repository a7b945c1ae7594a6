"""What a model is, as data: the model file (spec.py), its declarations (model.py, keys.py), its protocols.

The front end of the nengo-shaped split: a ModelSpec is read and checked here and only resolved into numbers
(`ModelSpec.model()`); builder/ turns it into arrays, simulator/ steps them. A ProtocolSpec (protocol.py) is the
protocol file beside a model: the saccade rule, the stop rule, the scoring and the timed stimuli of each
condition.
"""

from .keys import SpecError, evaluate
from .protocol import Condition, ProtocolSpec, Saccade, Scoring, Stimulus
from .spec import MODELS_DIR, ModelSpec, read_table, write_table

__all__ = ["MODELS_DIR", "Condition", "ModelSpec", "ProtocolSpec", "Saccade", "Scoring", "SpecError", "Stimulus",
           "evaluate", "read_table", "write_table"]
