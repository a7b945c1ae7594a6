"""build(spec) -> CompiledModel: a model file resolved into the frozen arrays a Simulator reads (model.py)."""

from .model import MS_PER_S, STEP_MS, CompiledModel, build

__all__ = ["MS_PER_S", "STEP_MS", "CompiledModel", "build"]
