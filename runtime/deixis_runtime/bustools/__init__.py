"""Bus tools, the `ros2 topic` of deixis: `deixis topics`, `echo`, `hz` look at a live bus; `record` and
`replay` keep a run's messages in an MCAP file and publish them back. They import nothing of the services."""
