"""The master's algorithms: Gauss-Seidel (point solve, the default) and Jacobi.

Each is an :class:`~orchestrator.cosim.algorithms.base.Algorithm`; its
:meth:`~orchestrator.cosim.algorithms.base.Algorithm.native` gives the same
algorithm on a C kernel where one applies (:mod:`orchestrator.cosim.algorithms.native`).
"""

from __future__ import annotations

from orchestrator.cosim.algorithms.base import Algorithm, SteppedAlgorithm
from orchestrator.cosim.algorithms.gauss_seidel import GaussSeidel
from orchestrator.cosim.algorithms.jacobi import Jacobi
from orchestrator.cosim.scenario import RunSettings
from orchestrator.cosim.state import SystemState

#: the Python implementation of each ``run.algorithm``
ALGORITHMS: dict[str, type[SteppedAlgorithm]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


def python_algorithm(state: SystemState, settings: RunSettings) -> SteppedAlgorithm:
    """The Python implementation of ``settings.algorithm`` bound to ``state``."""
    return ALGORITHMS[settings.algorithm](state, settings)


__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "GaussSeidel",
    "Jacobi",
    "SteppedAlgorithm",
    "python_algorithm",
]
