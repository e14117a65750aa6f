"""cdpr-bench's harness: suites, runner, results store, reports and the command line."""
