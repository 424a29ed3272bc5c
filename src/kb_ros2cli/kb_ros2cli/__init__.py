"""The ros2 command line's verbs for this suite (the ros2 CLI is not on PyPI), in ros2cli's layout.

api/: what the verbs call (the graph, parameter and lifecycle services, messages as text, bags);
verb/: one package per command (kb_node, kb_topic, ...), one module per verb. Imports run down:
this package uses kb_common (and kb_bringup's bag writer, kb_analysis for `kb_bag analyze`);
kb_bringup imports only kb_ros2cli.api (its runner's parameter and lifecycle clients).
"""
