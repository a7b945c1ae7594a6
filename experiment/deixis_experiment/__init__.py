"""deixis_experiment: the paper's three scenarios through the whole pipeline, and `deixis bench pipeline`.

runner.py runs a scenario over the bus, observer.py sorts what crosses it into trials, launcher.py starts the
services as processes or threads, paper.py holds the paper's numbers.
"""
