"""robot_sim: a MuJoCo robot head with moving eyes, a table, a ball and a person who points.

simulation.Simulation is the pure core (no bus); scenario.py holds scenarios as data; randomize.py samples
actors and gestures for training data; service.py is the thin shell on the Zenoh bus; bench.py is
`deixis bench sim`. See ../README.md.
"""
