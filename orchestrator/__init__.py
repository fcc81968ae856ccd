"""kitecosim: co-simulation of the passive (reel-in) phase of a pumping kite generator.

Reproduces and extends Saraiva, De Lellis, Trofino, *Passive Phase Design of a
Pumping Kite Wind Generator* (IFAC 2014). The kite plant, the winch/motor drive
and the Dryden turbulence generator are FMI 2.0 co-simulation FMUs built from
the C sources in ``models/``; this package builds and drives them.
"""

__version__ = "0.1.0"


def run(scenario, progress=None):  # noqa: ANN001, ANN201 - documented in orchestrator.cosim.master.run
    """Run a scenario (a :class:`~orchestrator.cosim.scenario.Scenario` or a TOML path).

    Returns a :class:`~orchestrator.cosim.results.RunResult`; see
    :func:`orchestrator.cosim.master.run`.
    """
    from orchestrator.cosim.master import run as _run

    return _run(scenario, progress=progress)
