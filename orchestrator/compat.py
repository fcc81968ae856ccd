"""Names that scenario files and run folders of earlier kitecosim versions hold.

Scenario files are a public interface: a Python unit's ``class = "module:Class"``, a
campaign's ``metrics = "module:function"``. Before the layered package (issue 11) the
package was flat, so files written then name ``orchestrator.control:TrackingController``,
``orchestrator.dive:dive_metrics`` and the like. :func:`import_named_module` resolves
those old module names to where the code lives now; ``tests/cosim/test_named_objects.py``
resolves every one of them.

Neutral ground for every layer: the map holds module names as text and imports nothing.
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: old module name -> the module that holds its public names now
MOVED_MODULES: dict[str, str] = {
    "orchestrator.units": "orchestrator.cosim.units",
    "orchestrator.fmu_unit": "orchestrator.cosim.fmu",
    "orchestrator.python_units": "orchestrator.cosim.python_unit",
    "orchestrator.system": "orchestrator.cosim.ssp",
    "orchestrator.scenario": "orchestrator.cosim.scenario",
    "orchestrator.bundle": "orchestrator.cosim.bundle",
    "orchestrator.master": "orchestrator.cosim.master",
    "orchestrator.results": "orchestrator.cosim.results",
    "orchestrator.campaign": "orchestrator.cosim.campaign",
    "orchestrator.kite_model": "orchestrator.kite.model",
    "orchestrator.equilibria": "orchestrator.kite.equilibria",
    "orchestrator.control": "orchestrator.dive.control",
    "orchestrator.dive": "orchestrator.dive.scenarios",
    "orchestrator.optimizer": "orchestrator.dive.optimizer",
    "orchestrator.robustness": "orchestrator.dive.robustness",
    "orchestrator.table1": "orchestrator.dive.table1",
    "orchestrator.table1_campaign": "orchestrator.dive.table1_campaign",
}


#: old ``module:name`` -> its name now, for objects that moved to another module than the
#: rest of their old module (the open-loop metrics left the generic campaign module for the
#: kite layer, as they read the kite's signals)
MOVED_NAMES: dict[str, str] = {
    "orchestrator.campaign:default_metrics": "orchestrator.kite.metrics:plant_metrics",
}


def moved_name(spec: str) -> str:
    """``module:name`` with an object that left its old module (:data:`MOVED_NAMES`) given
    its new name; other text as it is. The module part is then imported with
    :func:`import_named_module`, which follows the modules that moved whole."""
    return MOVED_NAMES.get(spec, spec)


def import_named_module(name: str) -> ModuleType:
    """Import the module a scenario names, following :data:`MOVED_MODULES` for old names.

    Parameters
    ----------
    name : str
        A dotted module name, the part before ``:`` of ``module:Class``.

    Raises
    ------
    ImportError
        The module (or the one it moved to) cannot be imported.
    """
    return importlib.import_module(MOVED_MODULES.get(name, name))
