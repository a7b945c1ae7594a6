"""Fault drills on a whole `deixis up` judged from a separate plain Zenoh client (`deixis bench faults`): fuzz
of every subscribed key, SIGKILL of each service and of the router, SIGSTOP/SIGCONT, a soak, Ctrl-C."""
