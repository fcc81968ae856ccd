"""What flying the dive in 3-D costs per step, beside the planar dive in the same run (a
benchmark, not a test).

    python bench/dive_3d_cost.py [--repeat 7]

The row (α∘, σ_ref) = (−3°, 6°) (it stays off the zenith) at μ = 10 %, seed 2, 10 ms step,
on the native Gauss-Seidel kernel: the planar dive (KitePlant) and the 3-D dive (KitePlant3D
and the roll unit, which the kernel calls back into Python), alternating, each a fresh
master; the best wall time per step of each and the 3-D one as a multiple of the planar one.
"""

from __future__ import annotations

import argparse
import math

from orchestrator.cli.dive_setup import reference_for
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.dive.block_fmus import ensure_fmus
from orchestrator.dive.scenarios import PLANTS, dive_scenario_dict

ROW_DEG = (-3.0, 6.0)


def main() -> None:
    """Print the best µs per step of each plant and their ratio."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="rounds over both plants (7)")
    args = parser.parse_args()
    ensure_fmus()
    reference, _ = reference_for(*ROW_DEG, None)
    alpha_crit = math.radians(ROW_DEG[0])
    scenarios = {
        plant: parse_scenario(
            dive_scenario_dict(reference, alpha_crit, plant=plant, intensity_factor=0.1, seed=2)
        )
        for plant in PLANTS
    }
    best = dict.fromkeys(PLANTS, math.inf)
    for _ in range(args.repeat):
        for plant, scenario in scenarios.items():
            with Master(scenario) as master:
                result = master.run(progress=False)
            meta = result.metadata
            assert meta["gs_kernel"] and result.status == "completed", (plant, result.status)
            best[plant] = min(best[plant], meta["wall_time_s"] / meta["steps_done"])
    for plant, seconds in best.items():
        print(f"{plant:>6}: {seconds * 1e6:.1f} us per step (best of {args.repeat})")
    print(f"3-D / planar: {best['3d'] / best['planar']:.2f}x")


if __name__ == "__main__":
    main()
