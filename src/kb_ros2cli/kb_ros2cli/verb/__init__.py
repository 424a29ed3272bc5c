"""One package per command (kb_node, kb_topic, kb_service, kb_param, kb_lifecycle, kb_bag), one
module per verb: HELP, add_arguments(parser), optionally check(args), run(args) -> exit status."""
