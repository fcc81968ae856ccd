"""Exception classes of kitecosim; each carries the context a user needs."""

from __future__ import annotations


class KitecosimError(Exception):
    """Base class of every error kitecosim raises on purpose.

    Errors pickle with their message and attributes (a Dask worker sends the error of
    a run to the client): the default pickling calls ``__init__`` with the message
    alone, which fails for every subclass whose ``__init__`` takes its context.
    """

    def __reduce__(self) -> tuple[object, ...]:
        return _rebuild, (type(self), self.args, self.__dict__)


def _rebuild(cls: type[KitecosimError], args: tuple[object, ...], state: dict) -> KitecosimError:
    error = cls.__new__(cls)
    Exception.__init__(error, *args)
    error.__dict__.update(state)
    return error


class InvalidValueError(KitecosimError, ValueError):
    """A named value (parameter, option, argument) that is not admissible.

    Parameters
    ----------
    name : str
        The parameter or option, as the user spelled it where possible.
    value : object
        Its value.
    reason : str
        Why it is rejected, or what is admissible.

    Subclasses set ``subject`` (e.g. ``"polar parameter"``) to prefix the message
    ``"<subject> <name> = <value>: <reason>"``.
    """

    subject = ""

    def __init__(self, name: str, value: object, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        prefix = f"{self.subject} " if self.subject else ""
        super().__init__(f"{prefix}{name} = {value!r}: {reason}")


class BuildError(KitecosimError, RuntimeError):
    """Building the FMUs failed.

    Parameters
    ----------
    step : str
        The build step that failed (``configure``, ``build``, ...).
    command : list of str
        The command that was run.
    output : str
        Its combined output (the tail is shown in the message).
    """

    def __init__(self, step: str, command: list[str], output: str) -> None:
        self.step = step
        self.command = command
        self.output = output
        tail = "\n".join(output.strip().splitlines()[-25:])
        super().__init__(f"FMU build failed at {step}: {' '.join(command)}\n{tail}")


class ScenarioError(KitecosimError, ValueError):
    """A scenario or system file is invalid.

    Parameters
    ----------
    file : str
        The file that holds the problem.
    key : str
        The dotted key (or element) that is wrong, ``""`` for the file itself.
    problem : str
        What is wrong, with the offending value.
    """

    def __init__(self, file: str, key: str, problem: str) -> None:
        self.file = str(file)
        self.key = key
        self.problem = problem
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(f"{where}: {problem}")


class UnitError(KitecosimError, RuntimeError):
    """A unit rejected a call.

    Parameters
    ----------
    unit : str
        Instance name of the unit.
    function : str
        The FMI function (or Python method) that failed.
    status : str
        ``error``, ``discard``, ``fatal`` or ``exception``.
    time : float
        Simulation time of the call [s].
    detail : str
        The unit's log or exception text.
    """

    def __init__(
        self, unit: str, function: str, status: str, time: float, detail: str = ""
    ) -> None:
        self.unit = unit
        self.function = function
        self.status = status
        self.time = time
        self.detail = detail
        text = f"unit '{unit}': {function} returned {status} at t = {time:.6g} s"
        super().__init__(f"{text}: {detail}" if detail else text)


class LoopError(KitecosimError, RuntimeError):
    """An algebraic loop did not converge at a communication point."""

    def __init__(self, units: list[str], time: float, iterations: int, residual: float) -> None:
        self.units = units
        self.time = time
        self.iterations = iterations
        self.residual = residual
        super().__init__(
            f"algebraic loop through {', '.join(units)} did not converge at t = {time:.6g} s "
            f"after {iterations} iterations (residual {residual:.3g})"
        )
