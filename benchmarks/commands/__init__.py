"""One module per CLI sub-command; each defines NAME, HELP, add_arguments(parser) and run(args)."""
