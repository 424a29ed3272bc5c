"""Start, record, stop: the runner (kb_run, kb_composed, ros2run), the recorder and the bag writers, recovery."""
