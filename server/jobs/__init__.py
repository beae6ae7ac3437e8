"""``server.jobs``: queued work: the runner's state machine, executors, worker tasks."""
