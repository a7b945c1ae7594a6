"""The infant pointing-cueing study (Rohlfing et al. 2012, the paper's proposed test) in one place: the task on
the field model alone (study.py, `deixis fields cueing`), through the whole pipeline (pipeline.py, cli.py:
`deixis experiment --task cueing`) and the joint fit of the cueing model (fit.py). The model itself (models/
cueing.toml, its memory trace in deixis_fields/builder/traces.py) and the cue scenes (robot_sim's cue.py) are the
product's: the services run them.
"""
