"""kitecosim's errors survive pickling (a Dask worker sends a run's error to the client),
with their message, type and context attributes."""

from __future__ import annotations

import importlib
import pickle
import pkgutil

import pytest

import orchestrator
from orchestrator.errors import (
    BuildError,
    InvalidValueError,
    KitecosimError,
    LoopError,
    ScenarioError,
    UnitError,
    UsageError,
)

EXAMPLES = [
    ScenarioError("dive.toml", "units.wind.parameters.intensity_factr", "unknown variable"),
    UnitError("kite", "fmi2DoStep", "error", 12.34, "alpha out of the polar"),
    LoopError(["kite", "winch"], 3.5, 20, 1.5e-3),
    InvalidValueError("sigma_ref_deg", -1.0, "must be positive"),
    BuildError("build", ["cmake", "--build", "x"], "error: no such file"),
    UsageError("--runs", "--runs 0 must be >= 1", 0),
    UsageError.invalid("--efficiency", 1.5, "must lie in (0, 1]"),
]


@pytest.mark.parametrize("error", EXAMPLES, ids=lambda e: type(e).__name__)
def test_errors_round_trip_through_pickle(error: KitecosimError) -> None:
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert str(back) == str(error) and back.args == error.args
    assert vars(back) == vars(error)


def _subclasses(cls: type) -> set[type]:
    found = set(cls.__subclasses__())
    for sub in list(found):
        found |= _subclasses(sub)
    return found


def test_every_error_class_of_the_package_pickles() -> None:
    """Every KitecosimError subclass of every orchestrator module, whatever its
    ``__init__`` takes (built here without calling it); all of them live in
    :mod:`orchestrator.errors`."""
    for module in pkgutil.walk_packages(orchestrator.__path__, "orchestrator."):
        if not module.name.endswith(".__main__"):  # importing it would run the CLI
            importlib.import_module(module.name)
    classes = _subclasses(KitecosimError)
    assert len(classes) >= 19  # the modules were imported: their errors are all here
    # one hierarchy in one module: no module defines an error class of its own
    assert {cls.__module__ for cls in classes} == {"orchestrator.errors"}
    for cls in classes:
        error = cls.__new__(cls)
        Exception.__init__(error, f"{cls.__name__} message")
        error.context = {"unit": "kite", "time": 1.0}
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is cls and str(back) == str(error), cls
        assert back.context == error.context, cls
