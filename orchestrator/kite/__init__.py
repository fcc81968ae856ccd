"""The kite's physics on the co-simulation core: the casadi model of the planar kite, its
parameters, the polar and its interpolant, the plant FMUs' build, and the equilibria.
Imports :mod:`orchestrator.cosim` at most; nothing of :mod:`orchestrator.dive` or
:mod:`orchestrator.cli`.
"""
