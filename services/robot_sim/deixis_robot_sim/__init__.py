"""robot_sim: a MuJoCo robot head with moving eyes, a table, a ball and a person who points.

simulation.Simulation is the pure core (no bus); scenario.py reads scenarios as data (scene.py: the type,
knobs.py: the flat settings); randomize.py samples actors and gestures for training data; service.py is the thin
shell on the Zenoh bus; bench.py is `deixis bench sim`. See ../README.md.
"""

import os

# Rendering is offscreen only; Mesa's EGL works on a machine with no display (set MUJOCO_GL=glfw or osmesa to
# choose otherwise). This must happen before mujoco is first imported, and this is the one place that sets it:
# mujoco is imported only inside this package, so every process that renders (services, benches, the gesture
# lab, the tests, the containers) passes through here first.
os.environ.setdefault("MUJOCO_GL", "egl")
