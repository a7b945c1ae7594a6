"""The attacks an outside tester ran on a live system, rerun as drills on a whole `deixis up` (`deixis bench
attacks`): from a plain Zenoh + msgpack client, as an attacker would be."""
