"""Experiments: many runs (a matrix, sweeps over a parameter, executors that run them in processes
or on Dask), the speed measurement, the accuracy measurements and the cross-engine validation."""
