"""deixis_gesture_lab: the offline training lab behind the gesture nets, apart from the live service.

Why its own package: the service (deixis_gesture_nets) needs only the two nets, their read-out and the shipped
weights; rendering clips, training, evaluating and reporting need MuJoCo, the features and tqdm and run only
behind `deixis gestures make-dataset | train | evaluate` and `deixis bench gestures`. The lab imports the live
package (networks, tuning, pointer), never the other way round. See ../README.md.
"""
