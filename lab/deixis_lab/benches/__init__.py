"""`deixis bench NAME`'s benches of the bus, the simulator, the features, the pipeline and the live system:
speed and live figures are measured here, never asserted in the default test tier."""
