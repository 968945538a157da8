"""The benchmark: run methods over problem suites and tabulate them beside the paper's Table I."""
