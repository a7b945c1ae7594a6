"""robot_sim: a MuJoCo robot head with moving eyes, a table, a ball and a person who points.

simulation.Simulation is the pure core (no bus); scenario.py holds scenarios as data; randomize.py samples
actors and gestures for training data; service.py is the thin shell on the Zenoh bus; bench.py is
`deixis bench sim`. See ../README.md.
"""

import os

# Rendering is offscreen only; Mesa's EGL works on a machine with no display (set MUJOCO_GL=glfw or osmesa to
# choose otherwise). This must happen before mujoco is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
