"""The dive's block FMUs: ``fmus/DiveReference.fmu``, ``DiveController.fmu``, ``DiveMonitor.fmu``
and ``DiveEstimator.fmu``.

Each is generated from its :class:`~orchestrator.cosim.function_block.FunctionBlock`
(:mod:`orchestrator.dive.blocks`) by :func:`orchestrator.cosim.block_fmu.write_block_fmu`
into ``build/blocks/<Id>/`` and built with the plant FMUs by
:mod:`orchestrator.kite.fmus` (CMake). Their FMU parameters are the blocks' parameters
and their variables the blocks' inputs and outputs, by name.

The controller's and the estimator's polar is their resource ``polar.csv``, a copy of
the default polar (:data:`~orchestrator.kite.aero.polar.DEFAULT_POLAR`);
``models/dive_controller`` reads it into their tables with the KitePlant's polar reader
(``models/kite_plant/kite_plant_polar.c``).

:func:`ensure_fmus` and :func:`build` (``kitecosim build``) cover all seven FMUs: the
sources are regenerated first (a file is rewritten only when its content changes), so
the FMUs are stale exactly when a block, the glue or a model changed.
"""

from __future__ import annotations

import sys
from pathlib import Path

from orchestrator.cosim.block_fmu import FmuSources, write_block_fmu
from orchestrator.cosim.function_block import FunctionBlock
from orchestrator.dive.blocks import controller_block, monitor_block, reference_block
from orchestrator.dive.estimator import estimator_block
from orchestrator.kite import fmus as kite_fmus
from orchestrator.kite.aero.polar import DEFAULT_POLAR
from orchestrator.kite.fmus import BUILD_DIR, FMU_DIR, MODELS_DIR
from orchestrator.paths import REPO_ROOT

__all__ = [
    "BLOCKS",
    "BLOCKS_DIR",
    "build",
    "ensure_fmus",
    "fmu_paths",
    "generate",
    "main",
]

#: where the generated sources go (a build output)
BLOCKS_DIR = REPO_ROOT / "build" / "blocks"
#: the block FMUs, by model identifier
BLOCKS = ("DiveReference", "DiveController", "DiveMonitor", "DiveEstimator")
#: the hand-written C of the controller's and the estimator's FMUs: their polar loaders
#: and the plant's reader
CONTROLLER_SOURCES = tuple(
    MODELS_DIR / name
    for name in (
        "dive_controller/dive_controller_tables.c",
        "dive_controller/dive_controller_tables.h",
        "kite_plant/kite_plant_polar.c",
        "kite_plant/kite_plant_polar.h",
    )
)
#: the start of a dive that the inputs' start values describe: r = 500 m, a 10 m/s wind
#: along x (the airspeed the monitor starts from), the reference's θ̄ and its references
#: there. A master sets the inputs before it reads an output; the start values only
#: have to be a point where every block evaluates validly
START_TETHER_LENGTH = 500.0  # [m]
START_WIND = 10.0  # [m/s]
START_TENSION = 1000.0  # [N], a taut tether
#: α0 [rad] of the estimator's start: with the start's tension its α lies in attached flow
START_ESTIMATOR_ALPHA0 = -1.0


def _start_values() -> dict[str, dict[str, float]]:
    reference, controller = reference_block(), controller_block()
    theta = next(p.default for p in reference.parameters if p.name == "theta_start")
    refs = dict(zip(reference.outputs, reference.evaluate([theta]).tolist(), strict=True))
    state = {
        "theta": theta,
        "dtheta": refs["dtheta_ref"],
        "tether_length": START_TETHER_LENGTH,
        "reel_speed": refs["dr_ref"],
        "alpha0": 0.0,
        "wind_x": START_WIND,
        "wind_y": 0.0,
        "wind_z": 0.0,
        **refs,
    }
    u = [state[name] for name in controller.inputs]
    y = dict(zip(controller.outputs, controller.evaluate(u).tolist(), strict=True))
    monitor = {
        "alpha": y["alpha_model"],
        "airspeed": START_WIND,
        "tension": START_TENSION,
        "theta": theta,
        "tether_length": START_TETHER_LENGTH,
    }
    # the estimator's inputs at the same point: the plant's tension and θ̈ there
    estimator = {
        "theta": theta,
        "dtheta": refs["dtheta_ref"],
        "ddtheta": 0.0,
        "tether_length": START_TETHER_LENGTH,
        "reel_speed": refs["dr_ref"],
        "reel_acceleration": 0.0,
        "tension": START_TENSION,
        "alpha0": START_ESTIMATOR_ALPHA0,
    }
    return {
        "DiveReference": {"theta": theta},
        "DiveController": state,
        "DiveMonitor": monitor,
        "DiveEstimator": estimator,
    }


def _polar_block_fmu(block: FunctionBlock, out_dir: Path, starts: dict) -> FmuSources:
    """The sources of a block whose table is the default polar, read by
    ``models/dive_controller``."""
    return write_block_fmu(
        block,
        out_dir / block.identifier,
        input_starts=starts[block.identifier],
        resources={block.tables[0].resource: DEFAULT_POLAR},
        sources=CONTROLLER_SOURCES,
    )


def generate(out_dir: Path = BLOCKS_DIR) -> tuple[FmuSources, ...]:
    """Write the sources of the four block FMUs into ``out_dir/<Id>/``.

    Returns
    -------
    tuple of FmuSources
        What :mod:`orchestrator.kite.fmus` builds them from.
    """
    starts = _start_values()
    return (
        write_block_fmu(
            reference_block(),
            out_dir / "DiveReference",
            input_starts=starts["DiveReference"],
        ),
        _polar_block_fmu(controller_block(), out_dir, starts),
        write_block_fmu(
            monitor_block(), out_dir / "DiveMonitor", input_starts=starts["DiveMonitor"]
        ),
        _polar_block_fmu(estimator_block(), out_dir, starts),
    )


def fmu_paths(fmu_dir: Path = FMU_DIR) -> dict[str, Path]:
    """Paths of the plant FMUs and the block FMUs (which may not exist yet)."""
    paths = kite_fmus.fmu_paths(fmu_dir)
    paths.update({name: fmu_dir / f"{name}.fmu" for name in BLOCKS})
    return paths


def ensure_fmus(fmu_dir: Path = FMU_DIR, verbose: bool = False) -> dict[str, Path]:
    """:func:`orchestrator.kite.fmus.ensure_fmus` of the plant and the block FMUs."""
    return kite_fmus.ensure_fmus(fmu_dir, verbose, extra=generate())


def build(
    fmu_dir: Path = FMU_DIR,
    build_dir: Path = BUILD_DIR,
    sanitize: bool = False,
    clean: bool = False,
    verbose: bool = False,
) -> dict[str, Path]:
    """:func:`orchestrator.kite.fmus.build` of the plant and the block FMUs."""
    return kite_fmus.build(fmu_dir, build_dir, sanitize, clean, verbose, extra=generate())


def main(argv: list[str] | None = None) -> int:
    """``kitecosim build``: every FMU (see :func:`orchestrator.kite.fmus.main`)."""
    return kite_fmus.main(argv, extra=generate())


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
