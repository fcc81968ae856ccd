"""Fuzz worker: runs FMU call programs ("cases") and reports every call.

Started by :class:`fmu_fuzz.FuzzWorker` as ``python fmu_fuzz_worker.py FMU CMD_FD OUT_FD``.
It loads the FMU once through fmpy (``FMU2Slave``: the shared library with
fmpy's ctypes prototypes of the FMI 2.0 C API), reads one JSON case per line
from ``CMD_FD`` and calls the C API through fmpy's ``fmi2*`` wrappers (a
status above fmi2Warning arrives as ``FMICallException.status``). After every
call it writes one JSON line to ``OUT_FD`` (so that the parent can time out
each call) and a ``{"done": ...}`` line after the case. A crash of the FMU
kills this process: the parent notices the closed pipe and restarts it.

A case is ``{"ops": [[op, {args}], ...]}`` for one FMU instance; the op names
and arguments are produced by ``fmu_fuzz.cases`` (see there). Special String
values: ``@polar:<text>`` writes ``<text>`` to a temporary file and passes its
path; ``@fifo`` a named pipe nobody writes to; ``@dir`` a directory;
``@long:N`` N characters; ``@resources:<name>`` an absolute path inside the
FMU's resources folder.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
    free,
)
from fmpy.logging import addLoggerProxy

N_SLOTS = 4  # FMU state slots per case

C_TYPES = {
    "Real": ctypes.c_double,
    "Integer": ctypes.c_int,
    "Boolean": ctypes.c_int,
    "String": ctypes.c_char_p,
}


def c_array(ctype: type, n: int, values: Sequence[Any] = ()) -> ctypes.Array:
    """A ctypes array of ``n`` elements of ``ctype`` starting with ``values`` (zeros after),
    with room for one element at least: the FMU gets a valid pointer also for n = 0."""
    return (ctype * max(n, 1))(*values)


class Worker:
    """One loaded FMU; executes cases against fresh instances of it."""

    def __init__(self, fmu_path: str, out_fd: int) -> None:
        self.out = os.fdopen(out_fd, "w", buffering=1)
        self.unzip_dir = extract(fmu_path)
        self.resources = Path(self.unzip_dir, "resources")
        self.md = read_model_description(self.unzip_dir)
        self.guid = self.md.guid
        self.real_vrs = [v.valueReference for v in self.md.modelVariables if v.type == "Real"]
        self.slave = FMU2Slave(
            guid=self.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="fuzz",
        )
        self.messages: list[tuple[int, str]] = []

        def _log(env, name, status, category, message) -> None:  # noqa: ANN001
            text = message.decode(errors="replace") if message else ""
            self.messages.append((int(status), text))

        self._logger = fmi2CallbackLoggerTYPE(_log)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = self._logger
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))  # formats the variadic message in C
        self.callbacks = callbacks
        self.tmp = Path(tempfile.mkdtemp(prefix="kc_fuzz_"))
        self.n_files = 0

    def close(self) -> None:
        shutil.rmtree(self.unzip_dir, ignore_errors=True)
        shutil.rmtree(self.tmp, ignore_errors=True)

    # ---- helpers ---------------------------------------------------------------

    def _string_value(self, value: str | None) -> bytes | None:
        if value is None:
            return None
        if value.startswith("@polar:"):
            self.n_files += 1
            path = self.tmp / f"polar_{self.n_files}.csv"
            path.write_text(value[len("@polar:") :])
            return str(path).encode()
        if value == "@fifo":
            path = self.tmp / "fifo"
            if not path.exists():
                os.mkfifo(path)
            return str(path).encode()
        if value == "@dir":
            return str(self.tmp).encode()
        if value.startswith("@long:"):
            return b"a" * int(value[len("@long:") :])
        if value.startswith("@resources:"):
            return str(self.resources / value[len("@resources:") :]).encode()
        return value.encode("utf-8", errors="surrogateescape")

    def _resource_uri(self, kind: str) -> bytes | None:
        uri = self.resources.as_uri()
        plain = str(self.resources)
        table: dict[str, str | None] = {
            "ok": uri,
            "slash": uri + "/",
            "localhost": "file://localhost" + plain,
            "percent": "file://" + plain.replace("/", "%2F"),
            "plain": plain,
            "null": None,
            "bad_percent": "file:///tmp/%zz",
            "nonexistent": "file:///nonexistent/kitecosim/resources",
            "long": "file://" + "/a" * 3000,
        }
        value = table[kind]
        return None if value is None else value.encode()

    # ---- one case ---------------------------------------------------------------

    def run_case(self, case: dict[str, Any]) -> None:
        self.component: int | None = None
        self.t_now = 0.0
        self.time_known = True
        self.slots: list[fmi2FMUstate | None] = [None] * N_SLOTS
        self.slot_times: list[float | None] = [None] * N_SLOTS
        self.pool: list[tuple[bytes, float]] = []  # serialised states of this case
        self.errored = False  # a call answered >= fmi2Error since the last restart
        for index, (op, args) in enumerate(case["ops"]):
            if op != "instantiate" and self.component is None:
                self._emit(index, op, None, [], note="skipped: no instance")
                continue
            getattr(self, "op_" + op)(index, args)
        self.out.write(json.dumps({"done": True}) + "\n")

    def _emit(
        self,
        index: int,
        function: str,
        status: int | None,
        messages: list[tuple[int, str]],
        values: list[Any] | None = None,
        elapsed: float = 0.0,
        **extra: Any,
    ) -> None:
        record = {"k": index, "f": function, "s": status, "m": messages, "dt": elapsed}
        if values is not None:
            record["v"] = values
        record.update(extra)
        self.out.write(json.dumps(record) + "\n")

    def _call(self, index: int, function: str, *args: Any, **extra: Any) -> int:
        """Call fmpy's wrapper of ``function``, report status and messages."""
        start_messages = len(self.messages)
        t0 = time.perf_counter()
        try:
            status = getattr(self.slave, function)(*args)
            status = 0 if status is None else int(status)
        except FMICallException as exc:
            status = int(exc.status)
        elapsed = time.perf_counter() - t0
        self._emit(
            index, function, status, self.messages[start_messages:], elapsed=elapsed, **extra
        )
        self.errored |= status >= 3
        return status

    def _array(self, kind: str, values: list[Any], size: int) -> Any:
        array_type = C_TYPES[kind] * size
        if kind == "String":
            return array_type(*[self._string_value(v) for v in values])
        if kind == "Real":
            return array_type(*[float(v) for v in values])
        return array_type(*[int(v) for v in values])

    def _get_all_reals(self, index: int) -> None:
        vrs = self.real_vrs
        self._get(index, "Real", vrs, null=False, auto=True)

    def _get(self, index: int, kind: str, vrs: list[int], null: bool, auto: bool = False) -> None:
        n = len(vrs)
        vr_array = None if null else c_array(ctypes.c_uint, n, vrs)
        value_array = None if null else c_array(C_TYPES[kind], n)
        function = "fmi2Get" + kind
        start_messages = len(self.messages)
        t0 = time.perf_counter()
        try:
            getattr(self.slave, function)(self.component, vr_array, n, value_array)
            status = 0
        except FMICallException as exc:
            status = int(exc.status)
        elapsed = time.perf_counter() - t0
        self.errored |= status >= 3
        values: list[Any] | None = None
        if status == 0 and value_array is not None:
            if kind == "String":
                values = [(v or b"").decode(errors="replace")[:80] for v in list(value_array)[:n]]
            elif kind == "Real":
                values = [float(v) for v in list(value_array)[:n]]
            else:
                values = [int(v) for v in list(value_array)[:n]]
        self._emit(
            index,
            function,
            status,
            self.messages[start_messages:],
            values=values,
            elapsed=elapsed,
            vrs=vrs,
            auto=auto,
        )

    # ---- ops ---------------------------------------------------------------------

    def op_instantiate(self, index: int, a: dict[str, Any]) -> None:
        guid = {
            "ok": self.guid.encode(),
            "bad": b"{00000000-0000-0000-0000-000000000000}",
            "null": None,
        }[a["guid"]]
        name = {
            "ok": b"unit",
            "empty": b"",
            "null": None,
            "long": b"n" * 5000,
            "bytes": b"\xff\xfe%s%n",
        }[a["name"]]
        callbacks = None if a["callbacks"] == "null" else ctypes.byref(self.callbacks)
        start_messages = len(self.messages)
        t0 = time.perf_counter()
        component = self.slave.fmi2Instantiate(
            name,
            a["type"],
            guid,
            self._resource_uri(a["resource"]),
            callbacks,
            0,
            1 if a["logging"] else 0,
        )
        elapsed = time.perf_counter() - t0
        self.component = component or None
        self._emit(
            index,
            "fmi2Instantiate",
            0 if self.component else 3,
            self.messages[start_messages:],
            elapsed=elapsed,
            logger=a["callbacks"] != "null",
        )

    def op_free(self, index: int, a: dict[str, Any]) -> None:
        start_messages = len(self.messages)
        t0 = time.perf_counter()
        self.slave.fmi2FreeInstance(self.component)
        self._emit(
            index,
            "fmi2FreeInstance",
            0,
            self.messages[start_messages:],
            elapsed=time.perf_counter() - t0,
        )
        self.component = None

    def op_set_debug_logging(self, index: int, a: dict[str, Any]) -> None:
        categories = (ctypes.c_char_p * 1)(b"logEvents")
        self._call(
            index,
            "fmi2SetDebugLogging",
            self.component,
            int(a["on"]),
            1 if a["categories"] else 0,
            categories if a["categories"] else None,
        )

    def op_setup_experiment(self, index: int, a: dict[str, Any]) -> None:
        status = self._call(
            index,
            "fmi2SetupExperiment",
            self.component,
            int(a["tol_defined"]),
            a["tol"],
            a["start"],
            int(a["stop_defined"]),
            a["stop"],
        )
        if status < 3:
            self.t_now = a["start"]
            self.time_known = True

    def op_recover(self, index: int, a: dict[str, Any]) -> None:
        """After an error (only): reset, setup, initialise; a no-op otherwise."""
        if not self.errored:
            return
        self.errored = False
        self.op_reset(index, a)
        self.op_setup_experiment(index, a)
        self.op_enter_init(index, a)
        self.op_exit_init(index, a)

    def op_enter_init(self, index: int, a: dict[str, Any]) -> None:
        self._call(index, "fmi2EnterInitializationMode", self.component)

    def op_exit_init(self, index: int, a: dict[str, Any]) -> None:
        if self._call(index, "fmi2ExitInitializationMode", self.component) == 0:
            self._get_all_reals(index)

    def op_terminate(self, index: int, a: dict[str, Any]) -> None:
        self._call(index, "fmi2Terminate", self.component)

    def op_reset(self, index: int, a: dict[str, Any]) -> None:
        if self._call(index, "fmi2Reset", self.component) < 3:
            self.t_now = 0.0
            self.time_known = True

    def op_set(self, index: int, a: dict[str, Any]) -> None:
        kind, vrs, values = a["type"], a["vrs"], a["values"]
        n = len(vrs)
        vr_array = None if a["null"] else c_array(ctypes.c_uint, n, vrs)
        value_array = None if a["null"] else self._array(kind, values, max(n, 1))
        self._call(
            index,
            "fmi2Set" + kind,
            self.component,
            vr_array,
            n,
            value_array,
            vrs=vrs,
            values=values,
        )

    def op_get(self, index: int, a: dict[str, Any]) -> None:
        self._get(index, a["type"], a["vrs"], a["null"])

    def op_get_all_reals(self, index: int, a: dict[str, Any]) -> None:
        self._get_all_reals(index)

    def op_do_step(self, index: int, a: dict[str, Any]) -> None:
        kind, value = a["ccp"]
        ccp = self.t_now + value if kind == "now" else value
        h = a["h"]
        status = self._call(
            index,
            "fmi2DoStep",
            self.component,
            ccp,
            h,
            int(a["no_set"]),
            ccp=ccp,
            h=h,
            now=self.t_now,
            time_known=self.time_known,
        )
        if status == 0:
            self.t_now = ccp + h
            self._get_all_reals(index)

    def op_get_state(self, index: int, a: dict[str, Any]) -> None:
        slot = a["slot"]
        state = self.slots[slot] or fmi2FMUstate()
        pointer = None if a["null"] else ctypes.byref(state)
        status = self._call(
            index,
            "fmi2GetFMUstate",
            self.component,
            pointer,
            slot=slot,
            reused=self.slots[slot] is not None,
        )
        if status < 3 and not a["null"]:
            self.slots[slot] = state
            self.slot_times[slot] = self.t_now if self.time_known else None

    def op_set_state(self, index: int, a: dict[str, Any]) -> None:
        slot = a["slot"]
        state = self.slots[slot]
        if state is None and a.get("if_filled"):
            return  # a well-behaved master restores only states it saved
        status = self._call(
            index, "fmi2SetFMUstate", self.component, state, slot=slot, empty=state is None
        )
        if status < 3 and state is not None:
            restored = self.slot_times[slot]
            self.t_now = restored if restored is not None else self.t_now
            self.time_known = restored is not None

    def op_free_state(self, index: int, a: dict[str, Any]) -> None:
        slot = a["slot"]
        state = self.slots[slot]
        pointer = ctypes.byref(state) if state is not None else ctypes.byref(fmi2FMUstate())
        self._call(index, "fmi2FreeFMUstate", self.component, pointer, slot=slot)
        self.slots[slot] = None
        self.slot_times[slot] = None

    def op_serialize(self, index: int, a: dict[str, Any]) -> None:
        slot = a["slot"]
        state = self.slots[slot]
        if state is None and a.get("if_filled"):
            return
        size = ctypes.c_size_t(0)
        status = self._call(
            index,
            "fmi2SerializedFMUstateSize",
            self.component,
            state,
            ctypes.byref(size),
            slot=slot,
            empty=state is None,
        )
        if status >= 3:
            return
        n = max(int(size.value) + a["size_delta"], 0)
        buffer = ctypes.create_string_buffer(max(n, 1))
        status = self._call(
            index,
            "fmi2SerializeFMUstate",
            self.component,
            state,
            buffer,
            n,
            slot=slot,
            size_delta=a["size_delta"],
        )
        if status < 3:
            time_of = self.slot_times[slot]
            self.pool.append((buffer.raw[:n], time_of if time_of is not None else math.nan))

    def op_deserialize(self, index: int, a: dict[str, Any]) -> None:
        if not self.pool and a.get("if_filled"):
            return
        if self.pool:
            data, time_of = self.pool[a["source"] % len(self.pool)]
        else:
            data, time_of = b"", math.nan
        original, data = data, corrupt(data, a["corrupt"])
        slot = a["slot"]
        state = self.slots[slot] or fmi2FMUstate()
        buffer = ctypes.create_string_buffer(data, max(len(data), 1))
        status = self._call(
            index,
            "fmi2DeSerializeFMUstate",
            self.component,
            buffer,
            len(data),
            ctypes.byref(state),
            slot=slot,
            size=len(data),
            changed=data != original,
        )
        if status < 3:
            self.slots[slot] = state
            self.slot_times[slot] = None if math.isnan(time_of) else time_of

    def _real_derivatives(
        self, index: int, function: str, vrs: list[int], orders: list[int], values: list[float]
    ) -> None:
        """Call ``function(component, vr[], n, order[], value[])``, n = len(vrs): the shape
        of fmi2SetRealInputDerivatives and fmi2GetRealOutputDerivatives."""
        n = len(vrs)
        self._call(
            index,
            function,
            self.component,
            c_array(ctypes.c_uint, n, vrs),
            n,
            c_array(ctypes.c_int, n, orders),
            c_array(ctypes.c_double, n, values),
            vrs=vrs,
        )

    def op_set_input_derivatives(self, index: int, a: dict[str, Any]) -> None:
        function = "fmi2SetRealInputDerivatives"
        self._real_derivatives(index, function, a["vrs"], a["orders"], a["values"])

    def op_get_output_derivatives(self, index: int, a: dict[str, Any]) -> None:
        vrs = a["vrs"]  # first derivatives, read into zeros
        orders = [1] * max(len(vrs), 1)
        self._real_derivatives(index, "fmi2GetRealOutputDerivatives", vrs, orders, [])

    def op_get_directional_derivative(self, index: int, a: dict[str, Any]) -> None:
        vrs = a["vrs"]
        n = len(vrs)
        array = c_array(ctypes.c_uint, n, vrs)
        self._call(
            index,
            "fmi2GetDirectionalDerivative",
            self.component,
            array,
            n,
            array,
            n,
            c_array(ctypes.c_double, n),
            c_array(ctypes.c_double, n),
        )

    def op_cancel_step(self, index: int, a: dict[str, Any]) -> None:
        self._call(index, "fmi2CancelStep", self.component)

    # harness self-test (tests/fmus/test_fuzz_fmus.py): a crash and a hang on purpose
    def op_selftest_abort(self, index: int, a: dict[str, Any]) -> None:
        os.abort()

    def op_selftest_sleep(self, index: int, a: dict[str, Any]) -> None:
        time.sleep(a["seconds"])
        self._emit(index, "sleep", 0, [])

    def op_get_status(self, index: int, a: dict[str, Any]) -> None:
        kind = a["type"]
        value = {
            "": ctypes.c_int(),
            "Real": ctypes.c_double(),
            "Integer": ctypes.c_int(),
            "Boolean": ctypes.c_int(),
            "String": ctypes.c_char_p(),
        }[kind]
        self._call(
            index, f"fmi2Get{kind}Status", self.component, a["status_kind"], ctypes.byref(value)
        )


def corrupt(data: bytes, spec: list[list[Any]]) -> bytes:
    """Apply corruption steps ``[kind, position fraction, value]`` to a byte string
    (``abs_byte``: position is a byte offset)."""
    buffer = bytearray(data)
    for kind, where, value in spec:
        pos = int(where * len(buffer)) if buffer else 0
        if kind == "abs_byte" and 0 <= int(where) < len(buffer):  # absolute offset
            buffer[int(where)] = value % 256
        elif kind == "flip" and buffer:
            buffer[min(pos, len(buffer) - 1)] ^= 1 << (value % 8)
        elif kind == "byte" and buffer:
            buffer[min(pos, len(buffer) - 1)] = value % 256
        elif kind == "zero":  # zero `value` bytes from pos
            buffer[pos : pos + value] = bytes(len(buffer[pos : pos + value]))
        elif kind == "fill":  # pseudo-random bytes from pos
            chunk = bytes((value * 131 + 7 * i) % 256 for i in range(len(buffer[pos : pos + 64])))
            buffer[pos : pos + 64] = chunk
        elif kind == "truncate":
            del buffer[max(len(buffer) - value, 0) :]
        elif kind == "extend":
            buffer.extend(bytes([value % 256]) * (value % 64 + 1))
        elif kind == "random":  # replace everything, same length
            buffer = bytearray((value * 2654435761 + 97 * i) % 256 for i in range(len(buffer)))
    return bytes(buffer)


def main(argv: list[str]) -> int:
    fmu_path, cmd_fd, out_fd = argv[1], int(argv[2]), int(argv[3])
    worker = Worker(fmu_path, out_fd)
    worker.out.write(json.dumps({"ready": True}) + "\n")
    commands = os.fdopen(cmd_fd, "r")
    try:
        for line in commands:
            if not line.strip():
                continue
            worker.run_case(json.loads(line))
    finally:
        worker.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
