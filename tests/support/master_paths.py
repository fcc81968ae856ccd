"""Shared drivers of the master for the kernel and snapshot tests.

``run_on_both_paths`` runs a scenario with a native kernel on and off;
``snapshot_and_restore`` saves a run mid-way, finishes it, restores and finishes it
again. Imported by the tests (the tests folder is on ``sys.path`` under pytest).
"""

from __future__ import annotations

from orchestrator.cosim.master import Master


def run_on_both_paths(scenario: object, switch: str) -> tuple[object, object]:
    """The scenario with ``Master.<switch>`` (``use_jacobi_kernel``, ``use_gs_kernel``)
    True, then False: (kernel path, Python path).

    Each FMU instance is unzipped into a folder of its own, named in the FMU's log
    lines: in the results' ``error`` and ``reason`` that folder is replaced by
    ``<unit>``, so that the two paths' texts can be compared.
    """
    results = []
    for kernel in (True, False):
        with Master(scenario) as master:
            setattr(master, switch, kernel)
            result = master.run(progress=False)
            for name, unit in master.units.items():
                folder = getattr(unit, "_unzip_dir", None)
                if result.error and folder:
                    result.error = result.error.replace(str(folder), f"<{name}>")
                    result.reason = result.reason.replace(str(folder), f"<{name}>")
        results.append(result)
    return results[0], results[1]


def snapshot_and_restore(scenario: object, steps: int) -> tuple[object, object]:
    """Start, step ``steps`` times, snapshot, run to the end (first result), restore the
    snapshot, run to the end again (second result)."""
    with Master(scenario) as master:
        master.start()
        for _ in range(steps):
            master.step()
        snap = master.snapshot()
        while master.step():
            pass
        first = master.result()
        master.restore(snap)
        while master.step():
            pass
        second = master.result()
        master.free_snapshot(snap)
    return first, second
