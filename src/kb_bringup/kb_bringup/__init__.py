"""Runner (kb_run), ros2run, recorder and command-line tools of the suite."""
