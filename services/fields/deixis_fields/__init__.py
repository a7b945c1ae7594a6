"""deixis_fields: dynamic neural fields (the IOWA model, the paper's model) as spec -> build -> simulator.

The user's names, in the order a run uses them::

    from deixis_fields import ModelSpec, ProtocolSpec, Simulator, Stimulus, build

    spec = ModelSpec.load("paper")                        # a model file (shipped name or path), checked
    model = build(spec, saccade=ProtocolSpec.load("paper").saccade())   # frozen arrays (builder/)
    sim = Simulator(model, seeds=[1] * 8, backend="numba")   # a batch; "numpy", "numba" or "torch" (+ device)
    sim.set_stimuli([Stimulus("object", -2.1)])
    events = sim.step(500)                               # SaccadeEvents

    from deixis_fields import TrialSetup, run_condition   # a protocol's condition over many trials
    result = run_condition(TrialSetup(spec, ProtocolSpec.load("paper"), seed=1), "incongruent", trials=300)

Layout: spec/ (the model and protocol files), noise/ (the noise methods), builder/ (build: spec -> compiled
model), simulator/ (the batch state and its back ends), trial.py (protocols over batches, live trials),
executor.py (chunks of trials on Ray or a stream), summary.py, figure.py, cli.py; service/ is the Zenoh service
on top. The 2-D retinotopic model's files (retina*.py) are not in this layout yet. See ../README.md.
"""

from .builder import STEP_MS, CompiledModel, build
from .simulator import BACKENDS, SaccadeEvent, Simulator
from .spec import ModelSpec, ProtocolSpec, Saccade, SpecError, Stimulus
from .trial import BatchResult, LiveTrial, TrialSetup, run_condition

__all__ = ["BACKENDS", "STEP_MS", "BatchResult", "CompiledModel", "LiveTrial", "ModelSpec", "ProtocolSpec",
           "Saccade", "SaccadeEvent", "Simulator", "SpecError", "Stimulus", "TrialSetup", "build", "run_condition"]
