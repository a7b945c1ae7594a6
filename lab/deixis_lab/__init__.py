"""deixis's lab: what is run on the product rather than what the product runs.

The benches (`deixis bench NAME`), the fault and attack drills they run on a whole `deixis up`, the viewer's soak
and the headless browser the viewer's tests and the soak drive, and the field model's studies and fits
(`deixis fields sweep | infer`, the calibrations, the cueing fit). It is its own distribution (lab/pyproject.toml,
`deixis-lab`), installed beside deixis by scripts/setup.sh and never into the containers: a container carries
only what the services run. It reaches the product only through its public modules and the bus.
"""
