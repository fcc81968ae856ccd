"""Reading an FMU's modelDescription as the master does: fmpy's validation as a warning
(or, ``strict``, an error), the refusal by name of what kitecosim cannot run, and the
unit interface (variables of every type, the numeric signals, direct feedthrough).

Used by :mod:`~orchestrator.cosim.fmu` (loading units) and
:mod:`~orchestrator.cosim.describe` (``kitecosim describe``), so both read an FMU alike.
"""

from __future__ import annotations

import dataclasses
import threading
import warnings
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.model_description import ValidationError

from orchestrator.cosim.physical_units import UnitDefinition
from orchestrator.cosim.units import NUMERIC_KINDS, UnitInterface, Variable
from orchestrator.errors import ScenarioError

# Loading an FMU with fmpy is not thread-safe: the library is loaded after an
# os.chdir into its folder and a chdir back (the working directory is the process's:
# two threads loading at once leave each other in the wrong folder, or in one already
# deleted), and the model description is validated by lxml's XML Schema parser, which
# fails spuriously when two threads parse at once. Units of one process (a Dask worker
# with several threads) are therefore loaded, and descriptions read, one at a time;
# stepping is not serialised.
LOAD_LOCK = threading.Lock()


def read_description(path: Path | str, strict: bool) -> tuple[object, list[str]]:
    """Read an FMU's model description with fmpy, strictly validated or not.

    fmpy's validation checks the XML against the FMI schema of its version and some rules of
    the standard (a variable of a type other than Real/Float declared
    ``variability="continuous"``, a start value missing where one is required, a unit not
    defined...). Other tools run FMUs that break some of them, so by default a description
    that the validation refuses is read again without it, and what it refused is returned
    for the caller to warn about in one line (:func:`validation_warning`).

    Parameters
    ----------
    path : Path or str
        An ``.fmu`` file, an extracted FMU's folder, or a ``modelDescription.xml``.
    strict : bool
        Refuse, rather than return, a description that fmpy's validation refuses.

    Returns
    -------
    model_description : fmpy.model_description.ModelDescription
        As fmpy reads it (FMI 1.0, 2.0 or 3.0).
    problems : list of str
        What the validation refused, one line each; empty for a valid description.

    Raises
    ------
    ScenarioError
        Naming the file: it does not exist, is no FMU (no zip, no ``modelDescription.xml``),
        its XML cannot be read even without validation, or (``strict``) the validation
        refuses it.
    """
    path = Path(path)
    if not path.exists():
        raise ScenarioError(str(path), "", "no such FMU file")
    try:
        with LOAD_LOCK:  # lxml's schema parser is not thread-safe
            return read_model_description(str(path), validate=True), []
    except ValidationError as exc:
        problems = [_one_line(p) for p in exc.problems] or [_one_line(str(exc))]
    except Exception as exc:  # noqa: BLE001 - fmpy raises bare Exceptions; read again below
        problems = [_one_line(str(exc))]
    try:  # a file that cannot be read without validation either is broken, strict or not
        with LOAD_LOCK:  # lxml's schema parser is not thread-safe
            md = read_model_description(str(path), validate=False)
    except zipfile.BadZipFile:
        raise ScenarioError(str(path), "", "not an FMU (not a zip archive)") from None
    except KeyError:
        raise ScenarioError(str(path), "", "not an FMU (no modelDescription.xml)") from None
    except OSError as exc:
        raise ScenarioError(str(path), "", f"cannot read: {exc}") from exc
    except Exception as exc:  # noqa: BLE001 - lxml's syntax errors, fmpy's bare Exceptions
        raise ScenarioError(str(path), "modelDescription.xml", _one_line(str(exc))) from exc
    if strict:
        raise ScenarioError(
            str(path), "modelDescription.xml", f"fmpy's validation refuses it: {_first(problems)}"
        )
    return md, problems


def validation_warning(path: Path | str, problems: list[str]) -> str:
    """The one line that tells of ``problems`` (of :func:`read_description`) in ``path``."""
    return (
        f"{path}: fmpy's validation refuses its modelDescription.xml, read without validation "
        f"(strict validation makes this an error): {_first(problems)}"
    )


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())


def _first(problems: list[str]) -> str:
    more = len(problems) - 1
    return problems[0] + (f" (and {more} more problem{'s' if more > 1 else ''})" if more else "")


def load_description(path: Path | str, strict: bool = False) -> object:
    """:func:`read_description`, with its problems (if not ``strict``) told in one
    RuntimeWarning (:func:`validation_warning`); returns the model description."""
    md, problems = read_description(path, strict)
    if problems:
        warnings.warn(validation_warning(path, problems), RuntimeWarning, stacklevel=3)
    return md


#: an FMU's interfaces: (what we call it, fmpy's model-description attribute)
INTERFACES = (
    ("co-simulation", "coSimulation"),
    ("model exchange", "modelExchange"),
    ("scheduled execution", "scheduledExecution"),
)


def refusal(model_description: object, source: str | Path) -> str | None:
    """Why kitecosim cannot run the FMU of ``model_description`` (one line naming the FMI
    version or interface), or None when it can: FMI 1.0, and FMUs without co-simulation
    (model exchange or, FMI 3.0, scheduled execution only) are refused."""
    md = model_description
    version = str(md.fmiVersion)  # type: ignore[attr-defined]
    if version.startswith("1."):
        return (
            f"{source} is an FMI {version} FMU: kitecosim runs FMI 2.0 and 3.0 co-simulation "
            "FMUs (FMI 1.0 is not supported)"
        )
    if md.coSimulation is None:  # type: ignore[attr-defined]
        kinds = [label for label, attr in INTERFACES if getattr(md, attr, None) is not None]
        return (
            f"{source} is an FMI {version} {' and '.join(kinds) or 'FMU'} FMU without "
            "co-simulation: kitecosim runs co-simulation FMUs only"
        )
    return None


def variable_of(v: object) -> Variable:
    """The :class:`Variable` of an fmpy model variable (FMI 2 or 3)."""
    declared = v.declaredType  # type: ignore[attr-defined]
    items: tuple[tuple[str, int], ...] = ()
    if v.type == "Enumeration" and declared is not None:  # type: ignore[attr-defined]
        items = tuple((item.name, int(item.value)) for item in declared.items)
    shape = tuple(int(d) for d in v.shape) if getattr(v, "dimensions", None) else ()  # type: ignore[attr-defined]
    return Variable(
        name=v.name,  # type: ignore[attr-defined]
        causality=v.causality,  # type: ignore[attr-defined]
        type=v.type,  # type: ignore[attr-defined]
        unit=(v.unit or (declared.unit if declared is not None else None) or ""),  # type: ignore[attr-defined]
        start=v.start,  # type: ignore[attr-defined]
        variability=v.variability or "continuous",  # type: ignore[attr-defined]
        initial=v.initial,  # type: ignore[attr-defined]
        items=items,
        shape=shape,
    )


def is_signal(var: Variable) -> bool:
    """True for a scalar input or output of a numeric kind (a signal of the master)."""
    return var.kind in NUMERIC_KINDS and not var.shape and var.causality in ("input", "output")


def array_elements(var: Variable) -> list[Variable]:
    """The elements of an FMI 3 array variable as scalar variables ``name[i]``
    (``name[i,j]``...: 1-based indices, row-major, the order of the FMI 3 value array),
    each with its own start value when the array declares all of them."""
    starts = str(var.start).split() if var.start is not None else []
    size = int(np.prod(var.shape))
    elements = []
    for flat, index in enumerate(np.ndindex(*var.shape)):
        label = ",".join(str(i + 1) for i in index)
        elements.append(
            dataclasses.replace(
                var,
                name=f"{var.name}[{label}]",
                start=starts[flat] if len(starts) == size else (starts[0] if starts else None),
                shape=(),
                element_of=(var.name, flat),
            )
        )
    return elements


def read_interface(model_description: object) -> UnitInterface:
    """Variables, inputs, outputs and direct feedthrough of an fmpy model description.

    The inputs and outputs are the scalar ones of a numeric kind (:func:`is_signal`), in
    the description's order, an FMI 3 array of a numeric kind by its elements
    (:func:`array_elements`); every variable, and every element, is in ``variables``.
    """
    md = model_description
    variables: dict[str, Variable] = {}
    elements: dict[str, list[str]] = {}  # array -> its elements' names
    for v in md.modelVariables:  # type: ignore[attr-defined]
        var = variable_of(v)
        variables[var.name] = var
        if var.shape and var.kind in NUMERIC_KINDS and var.causality in ("input", "output"):
            parts = array_elements(var)
            variables.update((e.name, e) for e in parts)
            elements[var.name] = [e.name for e in parts]
    inputs = [n for n, v in variables.items() if v.causality == "input" and is_signal(v)]
    outputs = [n for n, v in variables.items() if v.causality == "output" and is_signal(v)]
    feedthrough: dict[str, set[str]] = {}
    for unknown in md.outputs:  # type: ignore[attr-defined]
        name = unknown.variable.name
        if unknown.dependencies is None:  # attribute missing: depends on every input
            depends = set(inputs)
        else:
            depends = set()
            for d in unknown.dependencies:
                if d.causality == "input":
                    depends.update(elements.get(d.name, [d.name]))
        for output in elements.get(name, [name]):
            feedthrough[output] = depends
    definitions = {
        unit.name: UnitDefinition.of(unit.baseUnit)
        for unit in getattr(md, "unitDefinitions", None) or []
        if getattr(unit, "baseUnit", None) is not None
    }
    return UnitInterface(variables, inputs, outputs, feedthrough, definitions)


__all__ = [
    "INTERFACES",
    "LOAD_LOCK",
    "is_signal",
    "load_description",
    "read_description",
    "read_interface",
    "refusal",
    "validation_warning",
    "variable_of",
]
