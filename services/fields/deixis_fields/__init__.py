"""deixis_fields: the dynamic field engine (model and protocol files, the IOWA and paper models) and its service.

spec.py / protocol.py read the files, engine.py integrates a batch, trial.py runs protocols and live trials,
driver.py holds the service's frame rules, service.py is the bus shell. See ../README.md.
"""
