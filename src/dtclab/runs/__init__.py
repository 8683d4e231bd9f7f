"""Many simulations: sweeps on local cores or Dask, their resumable store and schedule, tuning.

Modules: ``sweep`` (execution), ``store`` (SQLite, loss-free, resumable), ``schedule`` (which
points a worker gets next), ``tuning`` (one key's value for a metric's target), ``compare``
(controllers on trade-off curves, in rounds of sweeps), ``sampling`` (where a knob is run next),
``tradeoff`` (fronts, readings, rankings), ``comparison`` (a comparison's result files). Imports
:mod:`dtclab.engine` and below.
"""
