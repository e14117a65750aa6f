"""One module per CLI sub-command; each defines NAME, HELP, add_arguments(parser) and run(args).

A command module imports at its top only what its options need (argparse, constants of light
modules); the libraries its work needs are imported inside ``run``, so that ``--help`` and the
quick commands start at once (tests/test_startup.py checks which libraries they load).
"""
