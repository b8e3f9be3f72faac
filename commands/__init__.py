"""The `wbos-bench` command line: the top layer, which nothing imports."""
