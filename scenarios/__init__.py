"""The run: scenario definitions, disturbances, one run (its loop, metrics, time series, recording) and its files."""
