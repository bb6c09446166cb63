"""Parametric studies of the interaction model: grids, execution on Dask, refits."""
