"""Scenario definitions, the runner and the `wbos-bench` command line."""
