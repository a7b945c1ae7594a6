"""Simulator: a batch of trials of a CompiledModel, stepped by a back end chosen by name (simulator.py, backends/)."""

from .backends import BACKENDS, available, default_backend
from .backends.numpy_backend import ROWS
from .simulator import SaccadeEvent, Simulator

__all__ = ["BACKENDS", "ROWS", "SaccadeEvent", "Simulator", "available", "default_backend"]
