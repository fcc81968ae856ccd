"""FMI 3.0 co-simulation FMUs for kitecosim's tests, built with pythonfmu3 from the slave
classes of this module.

:func:`build` writes one slave class, with what it needs (the :class:`Level`
enumeration, :class:`EnumVariable`), as a standalone script and packs it with
pythonfmu3's ``FmuBuilder`` (about 20 ms); :func:`build_all` builds every FMU of the
module. The FMUs run the script in the importing process's interpreter, so they load
in any Python process with pythonfmu3 installed.

- :class:`TypedFmu3`: inputs, parameters and outputs of every type pythonfmu3 can
  export: Float64, Int32, Int64, UInt64, Boolean, String and Enumeration (``Level``:
  off = 1, low = 2, high = 3), with the start values (:data:`STARTS`, from
  ``typed_fmu.VARIABLES``) and exact formulas of the FMI 2 typed FMU
  (``tests/support/typed_fmu.c``), plus ``big_out`` (Int64, beyond Int32) and
  ``u_out`` (UInt64). Every integer stays below 2**53 in magnitude, so that a master
  carrying numbers in float64 holds them exactly.
- :class:`RequestsFmu3`: ``x`` = its time, ``counter`` = steps done, ``y`` = counter
  as Float64; after ``terminate_after`` steps (>= 0) fmi3DoStep returns fmi3OK with
  ``terminateSimulation = true`` (the step is done: its end is a consistent point; fmpy
  samples it and stops); from ``nan_after`` steps on (>= 0), ``y`` reads NaN with fmi3OK.
  The decisions compare the step counter, so no rounding decides them.
- :class:`ArrayFmu3`: array variables of fixed size (Float64[3] input, parameter and
  output; Int32[2] and Boolean[2] outputs), each output exact per element.

What pythonfmu3 0.3.4 cannot export (so these FMUs do not cover it): Float32, Int8,
Int16, UInt8, UInt16, UInt32 (its fmi3Get/fmi3Set of them throw "not implemented"),
Binary and Clocks (the same), and a ModelStructure with dependencies (every output is
written without a ``dependencies`` attribute: it depends on every input). A slave's
``do_step`` returns True / False (fmi3OK / fmi3Discard) or a
:class:`~pythonfmu3.Fmi3StepResult` (a status, ``terminateSimulation``). Two of its bugs
are worked around: its ``Enumeration`` lacks the ``dimensions`` and ``size`` its own
fmi3GetInt64 / fmi3SetInt64 and start values need (:class:`EnumVariable` adds them); it writes
``canHandleVariableCommunicationStepSize`` from the last common option (false), so
:func:`build` passes the capability flags explicitly.

:func:`write_model_exchange_only` writes an FMI 3.0 FMU with only ``<ModelExchange>``
(a modelDescription, no binary): enough for a master to see it and refuse it.

Built at test time, never committed.
"""

from __future__ import annotations

import ast
import inspect
from enum import Enum
from pathlib import Path

from pythonfmu3 import (
    Boolean,
    Dimension,
    Enumeration,
    EnumerationType,
    Float64,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3StepResult,
    Fmi3Variability,
    FmuBuilder,
    Int32,
    Int64,
    String,
    UInt64,
)

from support import typed_fmu

#: the modules a built slave script imports from (the import lines of this module)
_SCRIPT_MODULES = ("enum", "pythonfmu3")


#: start values of the inputs and parameters TypedFmu3 shares with the FMI 2 typed FMU
STARTS = {
    name: typed_fmu.BY_NAME[name].start
    for name in ("real_in", "gain", "int_in", "int_offset", "bool_in", "invert")
    + ("enum_in", "enum_param", "str_in", "label")
}


def _kind(causality: str, variability: str) -> dict[str, object]:
    """The causality and variability keywords of a pythonfmu3 variable, by their names."""
    return {"causality": Fmi3Causality[causality], "variability": Fmi3Variability[variability]}


class Level(Enum):
    """The enumeration of the typed FMUs."""

    off = 1
    low = 2
    high = 3


class EnumVariable(Enumeration):
    """A scalar pythonfmu3 Enumeration that its fmi3GetInt64 / fmi3SetInt64 can read and set
    (pythonfmu3 0.3.4 asks every Int64-like variable for ``dimensions`` and ``size``)."""

    dimensions: list = []  # noqa: RUF012 - read by pythonfmu3, never changed

    def size(self, variables: object) -> int:
        return 1


class TypedFmu3(Fmi3Slave):
    """Every type pythonfmu3 exports; outputs from the current inputs (feedthrough):
    real_out = real_in * gain + time, int_out = int_in + int_offset + counter,
    big_out = counter * BIG + int_in, u_out = uint_param + counter,
    bool_out = bool_in xor invert xor (counter is odd),
    enum_out = 1 + (enum_param - 1 + enum_in - 1 + counter) mod 3,
    str_out = "<label>:<str_in>:<counter>"."""

    BIG = 10**12  # big_out leaves the Int32 range after one step

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.description = "kitecosim test FMU: variables of every FMI 3 type pythonfmu3 has"
        self.time = 0.0
        self.counter = 0
        for name, start in STARTS.items():  # the FMI 2 typed FMU's start values
            setattr(self, name, start)
        self.uint_param = 2**40
        parameter, given = _kind("parameter", "fixed"), _kind("input", "discrete")
        out, continuous = _kind("output", "discrete"), _kind("output", "continuous")
        level = EnumerationType("Level", values=Level)
        add = self.register_variable
        add(Float64("time", **_kind("independent", "continuous")))
        add(Float64("real_in", **given))
        add(Float64("gain", **parameter))
        add(Float64("real_out", getter=lambda: self.real_in * self.gain + self.time, **continuous))
        add(Int32("int_in", **given))
        add(Int32("int_offset", **parameter))
        add(Int32("int_out", getter=lambda: self.int_in + self.int_offset + self.counter, **out))
        add(Int32("counter", **out))
        add(Int64("big_out", getter=lambda: self.counter * self.BIG + self.int_in, **out))
        add(UInt64("uint_param", **parameter))
        add(UInt64("u_out", getter=lambda: self.uint_param + self.counter, **out))
        add(Boolean("bool_in", **given))
        add(Boolean("invert", **parameter))
        add(
            Boolean(
                "bool_out",
                getter=lambda: (self.bool_in != self.invert) != (self.counter % 2 == 1),
                **out,
            )
        )
        add(EnumVariable("enum_in", **given), var_type=level)
        add(EnumVariable("enum_param", **parameter), var_type=level)
        add(
            EnumVariable(
                "enum_out",
                getter=lambda: 1 + (self.enum_param - 1 + self.enum_in - 1 + self.counter) % 3,
                **out,
            ),
            var_type=level,
        )
        add(String("str_in", **given))
        add(String("label", **parameter))
        add(String("str_out", getter=lambda: f"{self.label}:{self.str_in}:{self.counter}", **out))

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.counter += 1
        self.time = current_time + step_size
        return True


class RequestsFmu3(Fmi3Slave):
    """x = time, counter = steps done, y = counter (NaN from nan_after steps on);
    asks to terminate after terminate_after steps."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.description = "kitecosim test FMU: a termination request and a NaN output"
        self.time = 0.0
        self.counter = 0
        self.terminate_after = -1
        self.nan_after = -1
        out = _kind("output", "discrete")
        add = self.register_variable
        add(Float64("time", **_kind("independent", "continuous")))
        add(Float64("x", getter=lambda: self.time, **_kind("output", "continuous")))
        add(Int32("counter", **out))
        add(Float64("y", getter=self.y, **out))
        add(Int32("terminate_after", **_kind("parameter", "fixed")))
        add(Int32("nan_after", **_kind("parameter", "fixed")))

    def y(self) -> float:
        """counter, or NaN from nan_after (>= 0) steps on."""
        return float("nan") if 0 <= self.nan_after <= self.counter else float(self.counter)

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        self.counter += 1
        self.time = current_time + step_size
        return Fmi3StepResult(terminateSimulation=0 <= self.terminate_after <= self.counter)


class ArrayFmu3(Fmi3Slave):
    """FMI 3 arrays (fixed sizes): input u (Float64[3]), parameter gain (Float64[3]),
    outputs y = gain * u + counter (Float64[3], element by element), counts =
    [counter, 2 counter] (Int32[2]) and flags = [counter is odd, counter is even]
    (Boolean[2])."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.description = "kitecosim test FMU: array variables"
        self.time = 0.0
        self.counter = 0
        self.u = [1.0, 2.0, 3.0]
        self.gain = [0.5, 1.0, 2.0]
        three, two = [Dimension(start="3")], [Dimension(start="2")]
        out = _kind("output", "discrete")
        add = self.register_variable
        add(Float64("time", **_kind("independent", "continuous")))
        for name, causality in (("u", "input"), ("gain", "parameter")):  # lists, not numpy
            add(
                Float64(
                    name,
                    dimensions=three,
                    getter=lambda name=name: list(getattr(self, name)),
                    setter=lambda values, name=name: setattr(self, name, list(values)),
                    **_kind(causality, "continuous" if causality == "input" else "fixed"),
                )
            )
        add(
            Float64(
                "y",
                dimensions=three,
                getter=lambda: [
                    g * u + self.counter for g, u in zip(self.gain, self.u, strict=True)
                ],
                **_kind("output", "continuous"),
            )
        )
        add(Int32("counts", dimensions=two, getter=lambda: [self.counter, 2 * self.counter], **out))
        add(
            Boolean(
                "flags",
                dimensions=two,
                getter=lambda: [self.counter % 2 == 1, self.counter % 2 == 0],
                **out,
            )
        )

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.counter += 1
        self.time = current_time + step_size
        return True


#: every slave class of the module, by model identifier
SLAVES = {cls.__name__: cls for cls in (TypedFmu3, RequestsFmu3, ArrayFmu3)}


def _imports() -> str:
    """This module's import lines of :data:`_SCRIPT_MODULES` (what the slaves use)."""
    source = Path(__file__).read_text()
    lines = []
    for node in ast.parse(source).body:
        if isinstance(node, ast.ImportFrom) and node.module in _SCRIPT_MODULES:
            lines.append(ast.get_source_segment(source, node))
    return "\n".join(lines) + "\n"


def script_text(cls: type) -> str:
    """A standalone pythonfmu3 script of slave class ``cls``: its first and only slave
    class (pythonfmu3 finds it by a regular expression), with what it uses."""
    parts = [_imports(), f"STARTS = {STARTS!r}\n"]
    parts += [inspect.getsource(thing) for thing in (_kind, Level, EnumVariable, cls)]
    return "\n\n".join(parts)


def build(dest: Path, name: str) -> Path:
    """Build ``dest/<name>.fmu`` from the slave class ``name`` of :data:`SLAVES`; returns
    its path. The FMU can neither save its state nor serialize it (pythonfmu3's default),
    and handles variable communication steps."""
    dest = Path(dest)
    scripts = dest / "scripts"
    scripts.mkdir(parents=True, exist_ok=True)
    script = scripts / f"{name}.py"
    script.write_text(script_text(SLAVES[name]))
    fmu = FmuBuilder.build_FMU(
        script,
        dest=dest,
        canHandleVariableCommunicationStepSize=True,
        canGetAndSetFMUState=False,
        canSerializeFMUState=False,
    )
    return Path(fmu)


def build_all(dest: Path) -> dict[str, Path]:
    """Every FMU of :data:`SLAVES`, built into ``dest``: model identifier -> path."""
    return {name: build(dest, name) for name in SLAVES}


_ME_ONLY_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{name}"
  instantiationToken="{{7a4c2e90-3b5d-4f61-8e2a-13000000me30}}" generationTool="kitecosim tests">
  <ModelExchange modelIdentifier="{name}"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" variability="continuous"
      initial="exact" start="0"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
"""


def write_model_exchange_only(dest: Path, name: str = "ExchangeOnly") -> Path:
    """``dest/<name>.fmu``: an FMI 3.0 model-exchange-only modelDescription, no binary."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    xml = _ME_ONLY_XML.format(name=name).encode()
    return typed_fmu.write_zip(dest / f"{name}.fmu", {"modelDescription.xml": xml})
