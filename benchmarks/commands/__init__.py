"""One module per CLI sub-command; each defines NAME, HELP, add_arguments(parser) and run(args).

NAME and HELP are plain string literals: ``cdpr-bench --help`` reads them from the sources
without importing the modules (:func:`benchmarks.cli.command_summary`). A command module imports
at its top only what its options need (argparse, constants of light modules); the libraries its
work needs are imported inside ``run``, so that the quick commands start at once
(tests/test_startup.py checks which libraries they load). Modules named ``_*`` are helpers.
"""
