"""Studies on Dask: the alpha sweep, the Monte Carlo study, and the tuning of the fuzzy gains."""
