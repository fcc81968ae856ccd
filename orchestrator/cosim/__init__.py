"""The generic co-simulation core: units, FMUs, SSP systems, scenarios, the master, results
and campaigns. It knows no kite: nothing here imports :mod:`orchestrator.kite`,
:mod:`orchestrator.dive` or :mod:`orchestrator.cli` (``tests/integration/test_architecture.py``).
"""
