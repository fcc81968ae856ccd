"""FMU fuzzing: hypothesis strategies for FMI 2.0 call programs, a crash- and
hang-proof worker process that runs them, and the properties every call must
satisfy.  Used by ``tests/fmus/test_fuzz_fmus.py`` (CI-sized run) and
``bench/fuzz_fmus.py`` (long run).

A *case* is one FMU instance's life: ``fmi2Instantiate`` (sometimes with a
wrong GUID, type, name or resource URI), usually a valid start (setup, start
values, initialisation), then random calls, including those the FMI 2.0 state
machine forbids, with random, extreme, NaN and infinite values, random
communication points and steps, FMU state get/set/free and (de)serialisation
of corrupted bytes, polar files with random content, and finally
``fmi2FreeFMUstate`` of every slot and ``fmi2FreeInstance``.

Properties checked for every call (:func:`check_case`):

- **no crash**: the worker process survives the case;
- **no hang**: every call returns within ``call_timeout`` seconds;
- **valid status**: fmi2OK, fmi2Warning, fmi2Discard, fmi2Error or fmi2Fatal;
- **logged rejections**: a status >= fmi2Error (or a NULL instance) comes with
  an error-level log message that names the function and, for get/set calls,
  a variable of the call (or the bad value reference / null argument);
- **finite outputs**: an fmi2OK ``fmi2GetReal`` returns no NaN or infinity (a
  block FMU answers fmi2Discard instead, for inputs outside its domain)
  (after every fmi2OK doStep and exit of initialisation the worker reads every
  Real variable);
- **forbidden means rejected**: calls that FMI 2.0 forbids in the current
  state, or that carry an argument the standard or the contract excludes
  (non-finite Real, non-positive step, wrong communication point, setting an
  output or a fixed parameter after initialisation, an unknown value
  reference, corrupted state bytes, ...), are not answered fmi2OK.
"""

from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from hypothesis import strategies as st

HERE = Path(__file__).resolve().parent
WORKER = HERE / "fmu_fuzz_worker.py"
N_SLOTS = 4
DBL_MAX = sys.float_info.max
DBL_TRUE_MIN = 5e-324

#: Real values at the edges of the double range and of the physics.
EXTREME_REALS = [
    math.nan,
    math.inf,
    -math.inf,
    0.0,
    -0.0,
    DBL_TRUE_MIN,
    -DBL_TRUE_MIN,
    1e-300,
    1e-12,
    -1.0,
    1e6,
    -1e6,
    1e154,
    -1e154,
    1e300,
    -1e300,
    DBL_MAX,
    -DBL_MAX,
]
EXTREME_INTS = [0, 1, -1, 2, 7, 2**31 - 1, -(2**31), 1000]

# ---------------------------------------------------------------------------
# model information from the FMU's modelDescription.xml


@dataclass(frozen=True)
class Var:
    name: str
    vr: int
    type: str
    causality: str
    start: str | None


@dataclass(frozen=True)
class ModelInfo:
    name: str
    variables: tuple[Var, ...]

    @classmethod
    def from_fmu(cls, path: Path) -> ModelInfo:
        md = read_model_description(str(path))
        return cls(
            md.coSimulation.modelIdentifier,
            tuple(
                Var(v.name, v.valueReference, v.type, v.causality, v.start)
                for v in md.modelVariables
            ),
        )

    def of(self, kind: str, causalities: tuple[str, ...] = ("parameter", "input")) -> list[Var]:
        return [v for v in self.variables if v.type == kind and v.causality in causalities]

    def by_vr(self, vr: int) -> Var | None:
        return self.variables[vr] if 0 <= vr < len(self.variables) else None

    @property
    def names(self) -> set[str]:
        return {v.name for v in self.variables}


# ---------------------------------------------------------------------------
# strategies


def _weighted(*options: tuple[int, st.SearchStrategy[Any]]) -> st.SearchStrategy[Any]:
    """Pick one strategy with the given integer weights (shrinks to the first)."""
    table: list[st.SearchStrategy[Any]] = []
    for weight, strategy in options:
        table.extend([strategy] * weight)
    return st.integers(0, len(table) - 1).flatmap(lambda i: table[i])


def _start(var: Var | None) -> float:
    """The numeric start value of a variable (0 when it has none or is not numeric)."""
    try:
        return float(var.start) if var is not None and var.start is not None else 0.0
    except ValueError:
        return 0.0


def real_value(var: Var | None) -> st.SearchStrategy[float]:
    """Values for one Real variable: mostly near its start value, often extreme."""
    start = _start(var)
    scale = max(abs(start), 1.0)
    return _weighted(
        (6, st.just(start)),
        (6, st.floats(-0.2, 0.2).map(lambda f: start + f * scale)),
        (2, st.floats(0.5, 2.0).map(lambda f: start * f)),
        (3, st.sampled_from(EXTREME_REALS)),
        (2, st.floats(allow_nan=True, allow_infinity=True)),
    )


def int_value(var: Var | None) -> st.SearchStrategy[int]:
    start = int(_start(var))
    return _weighted(
        (4, st.just(start)),
        (2, st.sampled_from(EXTREME_INTS)),
        (2, st.integers(-(2**31), 2**31 - 1)),
    )


def _polar_row(alpha: float, cl: float, cd: float) -> str:
    return f"{alpha!r},{cl!r},{cd!r}"


@st.composite
def polar_text(draw: st.DrawFn) -> str:
    """A polar CSV: mostly well formed (any number of rows, any range), often broken."""
    header = draw(
        _weighted(
            (8, st.just("alpha_deg,cl,cd")),
            (1, st.sampled_from(["alpha,cl,cd", "", "\ufeffalpha_deg,cl,cd", "alpha_deg;cl;cd"])),
            (1, st.text(max_size=20)),
        )
    )
    n = draw(st.integers(0, 40))
    alphas = sorted(set(draw(st.lists(st.floats(-180.0, 180.0), min_size=n, max_size=n))))
    rows = [_polar_row(a, draw(st.floats(-2.0, 2.0)), draw(st.floats(0.0, 2.0))) for a in alphas]
    broken = draw(
        st.lists(
            st.sampled_from(
                [
                    "nan,1,0.1",
                    "1e999,1,0.1",
                    "1,2",
                    "1,2,3,4",
                    "x,1,0.1",
                    "  ",
                    "# comment",
                    "5,inf,0.1",
                    "0x1p3,0.5,0.1",
                    "9" * 5000,
                    "\x00",
                ]
            ),
            max_size=3,
        )
    )
    for line in broken:
        rows.insert(draw(st.integers(0, len(rows))), line)
    if draw(st.integers(0, 9)) == 0:
        rows.reverse()  # non-increasing alpha
    return "\n".join(["# fuzz polar", header, *rows]) + "\n"


def string_value() -> st.SearchStrategy[str | None]:
    return _weighted(
        (6, st.just("naca4415.csv")),
        (2, st.just("@resources:naca4415.csv")),
        (4, polar_text().map(lambda text: "@polar:" + text)),
        (
            4,
            st.sampled_from(
                [
                    "",
                    "/nonexistent/polar.csv",
                    "/dev/zero",
                    "/dev/null",
                    "/dev/urandom",
                    "/",
                    "/proc/self/status",
                    "@fifo",
                    "@dir",
                    "@long:1023",
                    "@long:1024",
                    "@long:5000",
                    "../../../etc/passwd",
                    "C:\\polar.csv",
                ]
            ),
        ),
        (1, st.text(max_size=40)),
        (1, st.none()),
    )


def value_for(kind: str, var: Var | None) -> st.SearchStrategy[Any]:
    if kind == "Real":
        return real_value(var)
    if kind == "Integer":
        return int_value(var)
    if kind == "Boolean":
        return st.sampled_from([0, 1, 2, -1])
    return string_value()


def value_references(info: ModelInfo, kind: str, settable: bool) -> st.SearchStrategy[list[int]]:
    """1-4 value references: mostly of the right type (and settable), sometimes not."""
    good = info.of(kind) if settable else [v for v in info.variables if v.type == kind]
    n = len(info.variables)
    single = _weighted(
        (12 if good else 0, st.sampled_from([v.vr for v in good] or [0])),
        (2, st.integers(0, n - 1)),  # any variable: wrong type, output, ...
        (1, st.sampled_from([n, n + 1, 2**31, 2**32 - 1])),  # unknown
    )
    return st.lists(single, min_size=0, max_size=4)


@st.composite
def op_set(draw: st.DrawFn, info: ModelInfo, kind: str | None = None) -> list[Any]:
    kinds = [k for k in ("Real", "Integer", "Boolean", "String") if info.of(k)]
    kind = kind or draw(_weighted((8, st.just("Real")), (2, st.sampled_from(kinds))))
    vrs = draw(value_references(info, kind, settable=True))
    values = [draw(value_for(kind, info.by_vr(vr))) for vr in vrs]
    null = draw(st.integers(0, 40)) == 0 and bool(vrs)
    return ["set", {"type": kind, "vrs": vrs, "values": values, "null": null}]


@st.composite
def op_get(draw: st.DrawFn, info: ModelInfo) -> list[Any]:
    kinds = [
        k
        for k in ("Real", "Integer", "Boolean", "String")
        if any(v.type == k for v in info.variables)
    ]
    kind = draw(_weighted((6, st.just("Real")), (3, st.sampled_from(kinds))))
    vrs = draw(value_references(info, kind, settable=False))
    null = draw(st.integers(0, 40)) == 0 and bool(vrs)
    return ["get", {"type": kind, "vrs": vrs, "null": null}]


STEP_SIZES = [0.01, 0.001, 0.1, 0.0037, 1.0 / 3.0, 0.25, 1.0]
EXTREME_STEPS = [
    0.0,
    -0.0,
    -0.01,
    -math.inf,
    math.inf,
    math.nan,
    DBL_TRUE_MIN,
    1e-12,
    4e-10,
    1e-9,
    1.5e-9,
    2e-9,
    1e4,
    1e6,
    1e9,
    9e9,
    1e10,
    1e300,
    DBL_MAX,
]


def op_do_step() -> st.SearchStrategy[list[Any]]:
    ccp = _weighted(
        (20, st.just(["now", 0.0])),
        (
            3,
            st.sampled_from(
                [1e-13, -1e-13, 5e-10, -5e-10, 2e-9, -2e-9, 1e-6, -1e-6, 0.01, -1.0]
            ).map(lambda d: ["now", d]),
        ),
        (
            2,
            st.sampled_from([0.0, math.nan, math.inf, -math.inf, 1e300, -5.0, 9e9]).map(
                lambda v: ["abs", v]
            ),
        ),
    )
    h = _weighted(
        (20, st.sampled_from(STEP_SIZES)),
        (6, st.floats(1e-6, 2.0)),
        (4, st.sampled_from(EXTREME_STEPS)),
        (1, st.floats(2.0, 150.0)),  # long but legal: up to 1.5e5 sub-steps
    )
    return st.builds(
        lambda c, step, flag: ["do_step", {"ccp": c, "h": step, "no_set": flag}],
        ccp,
        h,
        st.booleans(),
    )


CORRUPTIONS = ["flip", "byte", "zero", "fill", "truncate", "extend", "random"]


def op_deserialize() -> st.SearchStrategy[list[Any]]:
    step = st.tuples(st.sampled_from(CORRUPTIONS), st.floats(0.0, 1.0), st.integers(0, 4096)).map(
        list
    )
    corrupt = _weighted((4, st.just([])), (6, st.lists(step, min_size=1, max_size=3)))
    return st.builds(
        lambda source, slot, c: ["deserialize", {"source": source, "slot": slot, "corrupt": c}],
        st.integers(0, 7),
        st.integers(0, N_SLOTS - 1),
        corrupt,
    )


def op_setup_experiment() -> st.SearchStrategy[list[Any]]:
    start = _weighted(
        (8, st.just(0.0)),
        (2, st.floats(-1e3, 1e3)),
        (1, st.sampled_from([math.nan, math.inf, -math.inf, 9e9, -9e9, 1e10, 1e300])),
    )
    return st.builds(
        lambda tol_defined, tol, s, stop_defined, stop: [
            "setup_experiment",
            {
                "tol_defined": tol_defined,
                "tol": tol,
                "start": s,
                "stop_defined": stop_defined,
                "stop": s + stop if math.isfinite(s) else stop,
            },
        ],
        st.booleans(),
        st.sampled_from([1e-6, 0.0, -1.0, math.nan]),
        start,
        st.booleans(),
        st.sampled_from([10.0, 0.0, -1.0, math.inf, math.nan, 1e300]),
    )


@st.composite
def op_input_derivatives(draw: st.DrawFn, info: ModelInfo) -> list[Any]:
    inputs = [v.vr for v in info.of("Real", ("input",))] or [0]
    vrs = draw(
        st.lists(
            _weighted((8, st.sampled_from(inputs)), (1, st.integers(0, len(info.variables)))),
            max_size=3,
        )
    )
    orders = [draw(_weighted((8, st.just(1)), (1, st.sampled_from([0, 2, -1])))) for _ in vrs]
    values = [draw(real_value(None)) for _ in vrs]
    return ["set_input_derivatives", {"vrs": vrs, "orders": orders, "values": values}]


def any_op(info: ModelInfo) -> st.SearchStrategy[list[Any]]:
    slot = st.integers(0, N_SLOTS - 1)
    rare = st.integers(0, 30).map(lambda i: i == 0)
    return _weighted(
        (25, op_do_step()),
        (15, op_set(info)),
        (6, op_get(info)),
        (2, st.just(["get_all_reals", {}])),
        (5, st.builds(lambda s, n: ["get_state", {"slot": s, "null": n}], slot, rare)),
        (5, st.builds(lambda s: ["set_state", {"slot": s}], slot)),
        (2, st.builds(lambda s: ["free_state", {"slot": s}], slot)),
        (
            4,
            st.builds(
                lambda s, d: ["serialize", {"slot": s, "size_delta": d}],
                slot,
                _weighted((6, st.just(0)), (1, st.sampled_from([-1, 1, 100, -(10**6)]))),
            ),
        ),
        (5, op_deserialize()),
        (2, op_setup_experiment()),
        (2, st.just(["enter_init", {}])),
        (2, st.just(["exit_init", {}])),
        (2, st.just(["terminate", {}])),
        (2, st.just(["reset", {}])),
        (3, op_input_derivatives(info)),
        (
            1,
            st.builds(
                lambda vrs: ["get_output_derivatives", {"vrs": vrs}],
                value_references(info, "Real", False),
            ),
        ),
        (
            1,
            st.builds(
                lambda vrs: ["get_directional_derivative", {"vrs": vrs}],
                value_references(info, "Real", False),
            ),
        ),
        (1, st.just(["cancel_step", {}])),
        (
            2,
            st.builds(
                lambda kind, sk: ["get_status", {"type": kind, "status_kind": sk}],
                st.sampled_from(["", "Real", "Integer", "Boolean", "String"]),
                st.sampled_from([0, 1, 2, 3, 99, -1]),
            ),
        ),
        (
            1,
            st.builds(
                lambda on, cats: ["set_debug_logging", {"on": on, "categories": cats}],
                st.booleans(),
                st.booleans(),
            ),
        ),
    )


def op_instantiate() -> st.SearchStrategy[list[Any]]:
    def variant(good: str, *bad: str) -> st.SearchStrategy[str]:
        return _weighted((30, st.just(good)), (1, st.sampled_from(list(bad))))

    return st.builds(
        lambda guid, name, kind, resource, callbacks, logging: [
            "instantiate",
            {
                "guid": guid,
                "name": name,
                "type": kind,
                "resource": resource,
                "callbacks": callbacks,
                "logging": logging,
            },
        ],
        variant("ok", "bad", "null"),
        variant("ok", "empty", "null", "long", "bytes"),
        _weighted((30, st.just(1)), (1, st.sampled_from([0, 7]))),
        _weighted(
            (20, st.just("ok")),
            (2, st.sampled_from(["slash", "localhost", "percent", "plain"])),
            (1, st.sampled_from(["null", "bad_percent", "nonexistent", "long"])),
        ),
        _weighted((60, st.just("ok")), (1, st.just("null"))),
        st.booleans(),
    )


def good_op(info: ModelInfo) -> st.SearchStrategy[list[Any]]:
    """Calls a well-behaved master makes: they drive the instance deep into its life."""
    inputs = info.of("Real", ("input",))
    slot = st.integers(0, 1)  # few slots: saved states get restored and serialised
    step = st.builds(
        lambda h: ["do_step", {"ccp": ["now", 0.0], "h": h, "no_set": False}],
        _weighted((6, st.sampled_from(STEP_SIZES)), (2, st.floats(1e-4, 1.0))),
    )
    set_input = st.sampled_from(inputs or info.of("Real")).flatmap(
        lambda var: st.builds(
            lambda value: [
                "set",
                {"type": "Real", "vrs": [var.vr], "values": [value], "null": False},
            ],
            st.just(_start(var)) | st.floats(-0.2, 0.2).map(lambda f: _start(var) * (1.0 + f) + f),
        )
    )
    return _weighted(
        (30, step),
        (10, set_input),
        (3, st.just(["get_all_reals", {}])),
        (3, st.builds(lambda s: ["get_state", {"slot": s, "null": False}], slot)),
        (3, st.builds(lambda s: ["set_state", {"slot": s, "if_filled": True}], slot)),
        (
            2,
            st.builds(
                lambda s: ["serialize", {"slot": s, "size_delta": 0, "if_filled": True}], slot
            ),
        ),
        (
            2,
            st.builds(
                lambda src, s: [
                    "deserialize",
                    {"source": src, "slot": s, "corrupt": [], "if_filled": True},
                ],
                st.integers(0, 7),
                slot,
            ),
        ),
    )


SETUP = {"tol_defined": False, "tol": 0.0, "start": 0.0, "stop_defined": False, "stop": 0.0}
#: a valid restart: reset, setup, initialise (the way out of the error state)
RESTART = [["reset", {}], ["setup_experiment", SETUP], ["enter_init", {}], ["exit_init", {}]]
#: the same restart, made by the worker only if a call failed since the last one
RECOVER = ["recover", SETUP]


@st.composite
def cases(draw: st.DrawFn, info: ModelInfo, max_ops: int = 60) -> dict[str, Any]:
    """One instance's life as a list of ``[op, args]``.

    After the (usually valid) start, each call is a hostile one (any op, any
    value) with a per-case probability, else one a well-behaved master makes;
    restarts (reset and initialisation; unconditional, or only after a failed
    call) let a case go on after an error.
    """
    ops: list[list[Any]] = [draw(op_instantiate())]
    if draw(st.integers(0, 9)) > 0:
        ops.append(RESTART[1])
        ops.extend(draw(st.lists(op_set(info), max_size=3)))
        if info.of("String") and draw(st.integers(0, 3)) == 0:
            ops.append(draw(op_set(info, "String")))  # polar files of every kind
        ops.append(RESTART[2])
        ops.extend(draw(st.lists(op_set(info), max_size=2)))
        ops.append(RESTART[3])
        if draw(st.booleans()):  # a saved and serialised initial state to play with
            ops.append(["get_state", {"slot": 0, "null": False}])
            ops.append(["serialize", {"slot": 0, "size_delta": 0}])
    hostile = draw(st.sampled_from([10, 3, 25, 50]))  # percent of hostile calls
    good, bad = good_op(info), any_op(info)
    for _ in range(draw(st.integers(0, max_ops))):
        choice = draw(st.integers(0, 99))
        if choice < 3:
            ops.extend(RESTART)
        elif choice < 23:
            ops.append(RECOVER)
        else:
            ops.append(draw(bad if choice < 23 + hostile else good))
    ops.extend(["free_state", {"slot": s}] for s in range(N_SLOTS))
    ops.append(["free", {}])
    return {"ops": ops}


# ---------------------------------------------------------------------------
# the worker process


@dataclass
class CaseResult:
    records: list[dict[str, Any]]
    crashed: bool = False
    hung: bool = False
    returncode: int | None = None
    stderr_tail: str = ""
    failed_op: int | None = None  # the op during which the worker died or hung


class FuzzWorker:
    """A ``fmu_fuzz_worker.py`` process for one FMU, restarted after a crash or hang.

    Every call of a case must answer within ``call_timeout`` seconds (the
    worker writes one line per call); otherwise the process group is killed
    and the case is reported as hung.
    """

    def __init__(
        self,
        fmu_path: Path,
        call_timeout: float = 10.0,
        startup_timeout: float = 120.0,
        env: dict[str, str] | None = None,
    ) -> None:
        self.fmu_path = Path(fmu_path)
        self.call_timeout = call_timeout
        self.startup_timeout = startup_timeout
        self.env = env
        self.proc: subprocess.Popen[bytes] | None = None
        self.restarts = 0
        self._buffer = b""

    def __enter__(self) -> FuzzWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _start(self) -> None:
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, str(WORKER), str(self.fmu_path), str(cmd_r), str(out_w)],
            pass_fds=(cmd_r, out_w),
            stdin=subprocess.DEVNULL,
            stdout=self._stderr,
            stderr=self._stderr,
            start_new_session=True,  # its own process group: killed as one
            env=self.env,
        )
        os.close(cmd_r)
        os.close(out_w)
        self._buffer = b""
        self._first_line = True

    def _read_line(self, timeout: float) -> bytes | None:
        """Next line from the worker; None on EOF; raises TimeoutError."""
        deadline = time.monotonic() + timeout
        while b"\n" not in self._buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError
            ready, _, _ = select.select([self._out_r], [], [], remaining)
            if not ready:
                raise TimeoutError
            chunk = os.read(self._out_r, 1 << 16)
            if not chunk:
                return None
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line

    def _stop(self) -> tuple[int | None, str]:
        assert self.proc is not None
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        returncode = self.proc.wait()
        self._stderr.seek(0)
        tail = self._stderr.read()[-4000:].decode(errors="replace")
        self._stderr.close()
        for fd in (self._cmd_w, self._out_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self.proc = None
        return returncode, tail

    def _wait_exit(self) -> tuple[int | None, str]:
        """After EOF: the worker died by itself; collect its exit status."""
        assert self.proc is not None
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
        returncode = self.proc.returncode
        _, tail = self._stop()
        return returncode, tail

    def run(self, case: dict[str, Any]) -> CaseResult:
        if self.proc is None:
            self._start()
            self.restarts += 1
        assert self.proc is not None
        records: list[dict[str, Any]] = []
        try:
            if self._first_line:
                line = self._read_line(self.startup_timeout)
                self._first_line = False
                if line is None:
                    returncode, tail = self._wait_exit()
                    raise RuntimeError(f"fuzz worker did not start ({returncode}): {tail}")
            os.write(self._cmd_w, (json.dumps(case) + "\n").encode())
            while True:
                line = self._read_line(self.call_timeout)
                if line is None:
                    return self._lost(records, hung=False)
                record = json.loads(line)
                if record.get("done"):
                    return CaseResult(records)
                records.append(record)
        except TimeoutError:
            return self._lost(records, hung=True)
        except BrokenPipeError:
            return self._lost(records, hung=False)

    def _lost(self, records: list[dict[str, Any]], hung: bool) -> CaseResult:
        """The result of a case during which the worker hung (it is stopped) or died."""
        returncode, tail = self._stop() if hung else self._wait_exit()
        return CaseResult(
            records,
            crashed=not hung,
            hung=hung,
            returncode=returncode,
            stderr_tail=tail,
            failed_op=_next_op(records),
        )

    def close(self) -> None:
        if self.proc is not None:
            self._stop()


def _next_op(records: list[dict[str, Any]]) -> int:
    return records[-1]["k"] + 1 if records else 0


# ---------------------------------------------------------------------------
# properties

#: words that identify what was wrong with a call (besides variable names)
SUBJECTS = (
    "currentCommunicationPoint",
    "communicationStepSize",
    "startTime",
    "stopTime",
    "GUID",
    "fmuType",
    "instance name",
    "fmuResourceLocation",
    "FMUstate",
    "state",
    "value reference",
    "null",
    "solver step",
    "derivative order",
    "maxOutputDerivativeOrder",
    "providesDirectionalDerivative",
    "buffer",
    "bytes",
)

VALUE_FUNCTIONS = {
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetRealInputDerivatives",
}


@dataclass
class Tracker:
    """What the FMI 2.0 state machine says the instance is in (None: unknown)."""

    state: str | None = "instantiated"
    slots: dict[int, str | None] = field(default_factory=dict)
    pool: list[str | None] = field(default_factory=list)


def _must_reject(
    info: ModelInfo, op: str, args: dict[str, Any], record: dict[str, Any], tr: Tracker
) -> str | None:
    """Why FMI 2.0 (or the units' contract) rules out an fmi2OK answer, else None."""
    f, state = record["f"], tr.state
    known = state is not None
    if f == "fmi2Instantiate":
        if args["guid"] != "ok" or args["type"] != 1 or args["name"] in ("empty", "null"):
            return "instantiate with a wrong GUID, fmuType or instance name"
        return None
    if f == "fmi2SetupExperiment":
        if known and state != "instantiated":
            return f"fmi2SetupExperiment in state {state}"
        if not math.isfinite(args["start"]):
            return "non-finite startTime"
    if f == "fmi2EnterInitializationMode" and known and state != "instantiated":
        return f"fmi2EnterInitializationMode in state {state}"
    if f == "fmi2ExitInitializationMode" and known and state != "init":
        return f"fmi2ExitInitializationMode in state {state}"
    if f == "fmi2Terminate" and known and state != "stepComplete":
        return f"fmi2Terminate in state {state}"
    if f == "fmi2DoStep":
        if known and state != "stepComplete":
            return f"fmi2DoStep in state {state}"
        ccp, h, now = record["ccp"], record["h"], record["now"]
        if not (math.isfinite(h) and h > 0):
            return f"communicationStepSize {h}"
        if not math.isfinite(ccp):
            return f"currentCommunicationPoint {ccp}"
        if known and record["time_known"] and abs(ccp - now) > 1e-6 + 1e-9 * abs(now):
            return f"currentCommunicationPoint {ccp} while the FMU is at {now}"
    if f.startswith("fmi2Set") and f[7:] in ("Real", "Integer", "Boolean", "String"):
        kind = f[7:]
        if known and state in ("terminated", "error"):
            return f"{f} in state {state}"
        if args["null"]:
            return "null array"
        for vr, value in zip(args["vrs"], args["values"], strict=True):
            var = info.by_vr(vr)
            if var is None or var.type != kind:
                return f"value reference {vr} is not a {kind}"
            if var.causality == "output":
                return f"{var.name} is an output"
            if var.causality == "parameter" and known and state == "stepComplete":
                return f"fixed parameter {var.name} after initialisation"
            if kind == "Real" and not math.isfinite(value):
                return f"{var.name} = {value}"
            if kind == "String" and value is None:
                return f"{var.name} = NULL"
    if f == "fmi2SetRealInputDerivatives":
        if known and state in ("terminated", "error"):
            return f"{f} in state {state}"
        for vr, order, value in zip(args["vrs"], args["orders"], args["values"], strict=True):
            var = info.by_vr(vr)
            if var is None or var.causality != "input" or var.type != "Real":
                return f"derivative of value reference {vr}, not a Real input"
            if order < 1 or not math.isfinite(value):
                return f"derivative order {order} value {value}"
    if f in ("fmi2GetRealOutputDerivatives", "fmi2GetDirectionalDerivative"):
        return "the capability flags exclude it"
    if f == "fmi2GetFMUstate" and args.get("null"):
        return "null FMUstate pointer"
    if f in ("fmi2SetFMUstate", "fmi2SerializedFMUstateSize") and record.get("empty"):
        return "NULL FMUstate"
    if f == "fmi2SerializeFMUstate" and args["size_delta"] < 0:
        return "serialisation buffer too small"
    if f == "fmi2DeSerializeFMUstate" and (record.get("changed") or record.get("size") == 0):
        return "corrupted serialised state"
    return None


def _transition(op: str, args: dict[str, Any], record: dict[str, Any], tr: Tracker) -> None:
    f, status = record["f"], record["s"]
    if status >= 3:
        if f != "fmi2Instantiate":
            tr.state = "error"
        return
    if status == 2:  # fmi2Discard: not done (a block refused its outputs); the state stays
        return
    if f == "fmi2EnterInitializationMode":
        tr.state = "init"
    elif f == "fmi2ExitInitializationMode":
        tr.state = "stepComplete"
    elif f == "fmi2Terminate":
        tr.state = "terminated"
    elif f == "fmi2Reset":
        tr.state = "instantiated"
    elif f == "fmi2GetFMUstate":
        tr.slots[args["slot"]] = tr.state
    elif f == "fmi2FreeFMUstate":
        tr.slots[args["slot"]] = None
    elif f == "fmi2SerializeFMUstate":
        tr.pool.append(tr.slots.get(args["slot"]))
    elif f == "fmi2DeSerializeFMUstate":
        if record.get("changed") or not tr.pool:
            tr.slots[args["slot"]] = None
        else:
            tr.slots[args["slot"]] = tr.pool[args["source"] % len(tr.pool)]
    elif f == "fmi2SetFMUstate":
        restored = tr.slots.get(args["slot"])
        # a state saved after an error has no defined FMI 2.0 state
        tr.state = None if restored in (None, "error") else restored


def _message_problem(
    info: ModelInfo, op: str, args: dict[str, Any], record: dict[str, Any]
) -> str | None:
    """Why the log of a rejected call does not explain it, else None."""
    f = record["f"]
    errors = [text for status, text in record["m"] if status >= 3]
    if not errors:
        return "rejected without an error-level log message"
    text = "\n".join(errors)
    if f not in text:
        return f"the message does not name the function {f}: {text!r}"
    if f in VALUE_FUNCTIONS and "vrs" in record:
        # a variable (of the call, or the one whose value makes the outputs
        # fail), the unknown value reference, the null argument or the state
        bad_vrs = [str(vr) for vr in record["vrs"] if info.by_vr(vr) is None]
        if not (
            any(name in text for name in info.names)
            or any(vr in text for vr in bad_vrs)
            or "null" in text
            or "not allowed in state" in text
        ):
            return f"the message names no variable of {record['vrs']}: {text!r}"
        return None
    if not (any(name in text for name in info.names) or any(s in text for s in SUBJECTS)):
        return f"the message names neither a variable nor an argument: {text!r}"
    return None


def check_case(info: ModelInfo, case: dict[str, Any], result: CaseResult) -> list[str]:
    """Every violated property of one case, as readable lines."""
    problems: list[str] = []
    ops = case["ops"]
    index = result.failed_op
    failed = ops[index] if index is not None and index < len(ops) else None
    if result.crashed:
        problems.append(
            f"CRASH (exit status {result.returncode}) during op {index} {failed}:\n"
            f"{result.stderr_tail}"
        )
    if result.hung:
        problems.append(
            f"HANG: no answer within the call timeout during op {index} "
            f"{failed}\n{result.stderr_tail}"
        )
    tracker = Tracker()
    logger = True
    for record in result.records:
        if record["s"] is None:
            continue  # skipped: no instance
        if record["f"] == "fmi2Instantiate":
            logger = record.get("logger", True)
        op, args = ops[record["k"]]
        f, status = record["f"], record["s"]
        where = f"op {record['k']} {f}{json.dumps(args)[:300]}"
        if status not in (0, 1, 2, 3, 4):
            problems.append(f"{where}: invalid status {status}")
        if status >= 3:
            problem = _message_problem(info, op, args, record)
            if problem and logger:  # without callbacks there is no logger to call
                problems.append(f"{where}: UNLOGGED rejection: {problem}")
        elif f != "fmi2FreeInstance":
            reason = _must_reject(info, op, args, record, tracker)
            if reason:
                problems.append(f"{where}: answered {status} although forbidden ({reason})")
        if f == "fmi2GetReal" and status == 0 and "v" in record:
            bad = [
                (vr, value)
                for vr, value in zip(record["vrs"], record["v"], strict=True)
                if not math.isfinite(value)
            ]
            if bad:
                named = [(v.name if (v := info.by_vr(vr)) else vr, value) for vr, value in bad]
                problems.append(f"{where}: NON-FINITE values after fmi2OK: {named}")
        if f == "fmi2Instantiate" and status >= 3:
            break
        _transition(op, args, record, tracker)
    return problems


# ---------------------------------------------------------------------------
# statistics


@dataclass
class FuzzStats:
    cases: int = 0
    calls: int = 0
    crashes: int = 0
    hangs: int = 0
    unlogged: int = 0
    nonfinite: int = 0
    forbidden_ok: int = 0
    other: int = 0
    ok_steps: int = 0
    statuses: Counter[str] = field(default_factory=Counter)
    max_call_seconds: float = 0.0
    examples: list[str] = field(default_factory=list)
    reproducers: list[str] = field(default_factory=list)  # JSON of failing cases
    _seen: set[str] = field(default_factory=set)

    def add(self, result: CaseResult, problems: list[str], case: dict[str, Any]) -> None:
        self.cases += 1
        if problems and len(self.reproducers) < 5:
            self.reproducers.append(json.dumps(case))
        for record in result.records:
            if record["s"] is None:
                continue
            self.calls += 1
            self.statuses[f"{record['f']}:{record['s']}"] += 1
            self.max_call_seconds = max(self.max_call_seconds, record["dt"])
            if record["f"] == "fmi2DoStep" and record["s"] == 0:
                self.ok_steps += 1
        self.crashes += result.crashed
        self.hangs += result.hung
        for problem in problems:
            if "UNLOGGED" in problem:
                self.unlogged += 1
            elif "NON-FINITE" in problem:
                self.nonfinite += 1
            elif "although forbidden" in problem:
                self.forbidden_ok += 1
            elif not problem.startswith(("CRASH", "HANG")):
                self.other += 1
        for problem in problems:
            kind = problem.split(":", 1)[0].split(" ")[0] + problem.split("(")[0][-40:]
            if kind not in self._seen and len(self.examples) < 40:
                self._seen.add(kind)
                self.examples.append(problem[:2000])

    def by_status(self) -> dict[str, int]:
        names = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal"}
        out: Counter[str] = Counter()
        for key, count in self.statuses.items():
            out[names.get(int(key.rsplit(":", 1)[1]), key)] += count
        return dict(out)
