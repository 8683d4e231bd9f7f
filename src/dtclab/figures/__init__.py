"""Figures (matplotlib, headless) of runs and tunings, shared by the studies and the edge.

Modules: ``plots`` (torque figure of a run, the search of a tuning). Imports :mod:`dtclab.engine`
and below; it sits below :mod:`dtclab.studies` so that the studies can draw with it.
"""
