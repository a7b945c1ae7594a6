"""deixis_gesture_nets: the edge-NN (196-49-8) and flow-NN (392-8), their dataset, training, evaluation and service.

pointer.Pointer is the pure core the service uses; dataset.py, training.py and evaluation.py are behind
`deixis gestures`. See ../README.md.
"""
