"""Slaves: the units a master steps (FMUs through fmpy, or in-process physics units).

The slave interface follows the FMI co-simulation call order, as libcosim's ``slave``
does: construct -> :meth:`Slave.setup` (start time, parameters) -> :meth:`Slave.initialize`
(leave initialisation mode) -> any number of ``set_inputs`` / :meth:`Slave.do_step` /
``get_outputs`` -> :meth:`Slave.terminate`. Values are exchanged as numpy arrays in the
order of a prepared variable list (``prepare_inputs`` / ``prepare_outputs`` return handles),
so the hot loop allocates nothing. ``get_state`` / ``set_state`` support rollback.

Failures raise :class:`SlaveError` with the unit, the call, the simulation time and the
FMI status, so the master can say where and why a run stopped.
"""

from __future__ import annotations

import abc
import collections
import ctypes
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VariableInfo:
    """What the master needs to know of a slave variable."""

    name: str
    causality: str  # "input", "output", "parameter", "local", ...
    type: str  # "Real", "Integer", "Boolean", "String"
    unit: str | None = None
    start: Any = None


class SlaveError(RuntimeError):
    """A slave call failed.

    Attributes
    ----------
    unit : str
        The slave's name in the scenario.
    call : str
        The failing call (e.g. ``fmi2DoStep``).
    time_s : float or None
        Simulation time of the failure.
    status : str or None
        FMI status name (``fmi2Error``, ``fmi2Discard``...), if any.
    """

    def __init__(
        self,
        unit: str,
        call: str,
        message: str,
        *,
        time_s: float | None = None,
        status: str | None = None,
    ):
        self.unit, self.call, self.time_s, self.status = unit, call, time_s, status
        where = f" at t = {time_s:.6g} s" if time_s is not None else ""
        st = f" (status {status})" if status else ""
        super().__init__(f"unit {unit!r}: {call} failed{where}{st}: {message}")


class Slave(abc.ABC):
    """A unit stepped by the master (see the module docstring for the call order)."""

    name: str

    @property
    @abc.abstractmethod
    def variables(self) -> Mapping[str, VariableInfo]:
        """All variables by name."""

    @abc.abstractmethod
    def setup(self, start_time: float, parameters: Mapping[str, Any]) -> None:
        """Instantiate, set parameters and enter initialisation at ``start_time`` [s]."""

    @abc.abstractmethod
    def initialize(self) -> None:
        """Leave initialisation mode (inputs set before this call are the initial ones)."""

    @abc.abstractmethod
    def prepare_inputs(self, names: Sequence[str]) -> Any:
        """A handle for setting the Real inputs ``names`` in this order."""

    @abc.abstractmethod
    def prepare_outputs(self, names: Sequence[str]) -> Any:
        """A handle for reading the Real variables ``names`` in this order."""

    @abc.abstractmethod
    def set_inputs(self, handle: Any, values: np.ndarray) -> None:
        """Set the inputs of ``handle`` to ``values``."""

    @abc.abstractmethod
    def get_outputs(self, handle: Any, out: np.ndarray) -> None:
        """Read the variables of ``handle`` into ``out``."""

    @abc.abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` by ``h`` [s]."""

    # Bound calls for the master's hot loop: the master owns the value arrays and calls
    # these without arguments (a slave may move values straight between its variables
    # and those arrays). The defaults go through set_inputs / get_outputs / do_step.
    def bind_inputs(self, handle: Any, values: np.ndarray) -> Callable[[], None]:
        """A call that sets the inputs of ``handle`` to the current contents of ``values``
        (a contiguous float array the caller keeps and updates in place)."""
        return lambda: self.set_inputs(handle, values)

    def bind_outputs(self, handle: Any, out: np.ndarray) -> Callable[[], None]:
        """A call that reads the variables of ``handle`` into ``out`` (a contiguous float
        array or view the caller keeps)."""
        return lambda: self.get_outputs(handle, out)

    def bind_step(self) -> Callable[[float, float], None]:
        """The call ``step(t, h)`` advancing the unit (:meth:`do_step`)."""
        return self.do_step

    def prepare_step(self, h: float) -> None:  # noqa: B027 (optional hook)
        """Called once before steps of ``h`` [s] (the communication step)."""

    def service(self, t: float, h: float) -> None:  # noqa: B027 (optional hook)
        """Called after the step from ``t`` returned ``fmi2Warning`` in the compiled loop
        (before the next step); raise :class:`SlaveError` to stop the run there."""

    def failure(self, t: float, h: float, status: int) -> SlaveError:
        """The error of a step from ``t`` that the compiled loop saw fail with ``status``."""
        return SlaveError(
            self.name, "fmi2DoStep", step_refused(h), time_s=t, status=status_name(status)
        )

    def get_state(self) -> Any:
        """Save the full state (for rollback)."""
        raise SlaveError(self.name, "get_state", "this unit cannot save its state")

    def set_state(self, state: Any) -> None:
        """Restore a state from :meth:`get_state`."""
        raise SlaveError(self.name, "set_state", "this unit cannot restore its state")

    def terminate(self) -> None:  # noqa: B027 (optional hook)
        """Release resources."""

    @property
    def can_rollback(self) -> bool:
        return False


class DirectSlave(Slave):
    """Base of the slaves whose ``fmi2SetReal`` / ``fmi2GetReal`` / ``fmi2DoStep`` are C
    functions called directly (an FMU's, or a native unit's compiled entry points).

    Subclasses set ``_calls`` (call name -> ctypes function taking plain addresses),
    ``_component`` (the instance address) and ``_time`` (of the last step, for messages),
    and implement :meth:`value_references`. Values move straight between the functions
    and the caller's arrays; every status above ``fmi2Warning`` raises :class:`SlaveError`.
    """

    _calls: dict[str, Any]
    _component: Any
    _time: float

    @abc.abstractmethod
    def value_references(self, names: Sequence[str]) -> np.ndarray:
        """The value references of ``names`` as an ``fmi2ValueReference`` (uint32) array."""

    def _addresses(self) -> dict[str, int]:
        """The instance and the addresses of the three functions (for a compiled caller)."""
        return {
            "component": int(self._component),
            **{name: ctypes.cast(f, ctypes.c_void_p).value for name, f in self._calls.items()},
        }

    def do_step(self, t: float, h: float) -> None:
        self.bind_step()(t, h)

    def _handle(self, names: Sequence[str]) -> tuple[np.ndarray, int, np.ndarray]:
        """(value references, count, value buffer) of ``names``."""
        return self.value_references(names), len(names), np.zeros(len(names))

    def prepare_inputs(self, names: Sequence[str]) -> Any:
        return self._handle(names)

    def prepare_outputs(self, names: Sequence[str]) -> Any:
        return self._handle(names)

    def _failed(self, call: str, message: str, status: int) -> SlaveError:
        return SlaveError(self.name, call, message, time_s=self._time, status=status_name(status))

    def _values_call(self, call: str, message: str, vr: np.ndarray, values: np.ndarray):
        """A call of fmi2SetReal / fmi2GetReal on ``values`` (contiguous float64, kept
        alive by the caller), raising SlaveError on a status above warning."""
        f, c, n = self._calls[call], self._component, len(vr)
        vra, pa = vr.ctypes.data, values.ctypes.data

        def call_(_keep=(vr, values)) -> None:  # (keeps the arrays alive)
            status = f(c, vra, n, pa)
            if status > 1:
                raise self._failed(call, message, status)

        return call_

    def set_inputs(self, handle: Any, values: np.ndarray) -> None:
        vr, n, buf = handle
        buf[:] = values[:n]
        self._values_call("fmi2SetReal", "could not set inputs", vr, buf)()

    def get_outputs(self, handle: Any, out: np.ndarray) -> None:
        vr, n, buf = handle
        self._values_call("fmi2GetReal", "could not read outputs", vr, buf)()
        out[:n] = buf

    @staticmethod
    def _check_buffer(values: np.ndarray, n: int) -> bool:
        return values.dtype == np.float64 and values.flags.c_contiguous and values.shape == (n,)

    def bind_inputs(self, handle: Any, values: np.ndarray) -> Callable[[], None]:
        vr, n, _ = handle
        if not self._check_buffer(values, n):
            return super().bind_inputs(handle, values)
        return self._values_call("fmi2SetReal", "could not set inputs", vr, values)

    def bind_outputs(self, handle: Any, out: np.ndarray) -> Callable[[], None]:
        vr, n, _ = handle
        if not self._check_buffer(out, n):
            return super().bind_outputs(handle, out)
        return self._values_call("fmi2GetReal", "could not read outputs", vr, out)


#: The logger callbacks given to FMUs (never freed, see FMUSlave._logger_callbacks).
_KEPT_CALLBACKS: list[Any] = []
#: Messages logged by FMU instances, by instance name (read by :meth:`FMUSlave.reasons`).
_FMU_MESSAGES: dict[str, collections.deque[tuple[int, str]]] = {}
#: Libraries whose Python state :func:`release_pythonfmu_state_at_exit` releases at the
#: exit, by path (each held open, so that it is still loaded then).
_PYTHONFMU_LIBRARIES: dict[str, Any] = {}


def release_pythonfmu_state_at_exit(dll: Any) -> bool:
    """If the loaded FMU library ``dll`` (a :class:`ctypes.CDLL`) is pythonfmu's own (an
    FMU built by pythonfmu without this project's loader), release its Python state once
    at the exit of the interpreter, before the library would release it twice; return
    whether it is.

    pythonfmu's library (0.7) keeps that state in a global ``std::shared_ptr`` released
    both by the C++ destructor of the global (a C exit handler) and, after it, by the
    library's destructor function ``finalizePythonInterpreter``, which then decrements a
    count inside the freed block: a write into the heap's free lists that aborts some
    processes at their exit ("corrupted double-linked list") after a completed run. The
    library is never unloaded before the exit (it has unique C++ symbols). Calling
    ``finalizePythonInterpreter`` from an :mod:`atexit` handler (run while the
    interpreter finalises, before every C exit handler) releases the state while the
    global is alive; both later releases find it empty. (In a Python host the state is
    only a thread that has ended: nothing else happens. The builtin FMUs' loader does
    the same for any host, ``fmus/pythonfmu_loader.c``.)
    """
    library = str(dll._name)
    if library in _PYTHONFMU_LIBRARIES:
        return True
    if not hasattr(dll, "finalizePythonInterpreter"):
        return False
    import atexit

    try:
        lib = ctypes.CDLL(library)  # a reference of our own: loaded until the exit
        release = lib.finalizePythonInterpreter
    except (OSError, AttributeError):
        return False
    release.restype = None
    release.argtypes = []
    _PYTHONFMU_LIBRARIES[library] = lib
    atexit.register(release)
    return True


class FMUSlave(DirectSlave):
    """An FMI 2.0 co-simulation FMU loaded with fmpy.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    name : str
        The unit's name in the scenario (used in messages).
    """

    def __init__(self, path: Any, name: str):
        from orchestrator.errors import UserError
        from orchestrator.master.archives import read_model_description

        self.name = name
        self.path = str(path)
        self._unzipdir: str | None = None
        self._fmu: Any = None
        try:  # the archive's members and its modelDescription.xml checked first
            self.model_description = read_model_description(self.path)
        except UserError as exc:
            raise SlaveError(name, "load", str(exc)) from None
        md = self.model_description
        if md.coSimulation is None:
            raise SlaveError(name, "load", f"{self.path} is not a co-simulation FMU")
        self.fmi_version = md.fmiVersion
        self._vars: dict[str, VariableInfo] = {}
        self._vr: dict[str, int] = {}
        for v in md.modelVariables:
            unit = v.declaredType.unit if v.unit is None and v.declaredType else v.unit
            self._vars[v.name] = VariableInfo(v.name, v.causality, v.type, unit, v.start)
            self._vr[v.name] = v.valueReference
        self._unzipdir = self._extract()
        #: the messages of the FMU attached to its failures so far (status, text)
        self.messages: collections.deque[tuple[int, str]] = collections.deque(maxlen=16)
        self._callbacks: Any = None
        self._calls: dict[str, Any] = {}
        #: stop time passed to fmi2SetupExperiment (None: not defined)
        self.stop_time: float | None = None
        self._time = 0.0

    def _extract(self) -> str:
        """Extract the FMU into a private temporary folder (every member checked first,
        :func:`orchestrator.master.archives.extract`)."""
        from orchestrator.errors import UserError
        from orchestrator.master.archives import FMU_EXPECTED, extract

        try:
            path = extract(self.path, what="an FMU", expected=FMU_EXPECTED, prefix="awe-cosim-fmu-")
            return str(path)
        except UserError as exc:
            raise SlaveError(self.name, "extract", str(exc)) from None

    @property
    def variables(self) -> Mapping[str, VariableInfo]:
        return self._vars

    @property
    def can_rollback(self) -> bool:
        return bool(self.model_description.coSimulation.canGetAndSetFMUstate)

    def _logger_callbacks(self) -> Any:
        """FMI callbacks whose logger keeps the FMU's messages in :attr:`messages` (the
        FMU names the cause of a failure there; fmpy's native proxy formats them)."""
        from fmpy import fmi2

        unit = self.name  # (the callback outlives the slave: no reference to it)

        def logger(env: Any, instance: Any, status: int, category: Any, message: Any) -> None:
            text = message.decode("utf-8", "replace") if message else ""
            name = instance.decode("utf-8", "replace") if instance else unit
            # by the instance name the FMU gives: FMUs built with one exporter may share
            # the logger of the instance created last (pythonfmu does)
            _FMU_MESSAGES.setdefault(name, collections.deque(maxlen=16)).append((int(status), text))
            log.debug("%s [%s] %s", name, status_name(status), text)

        cb = fmi2.fmi2CallbackFunctions()
        cb.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
        cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # no native proxy: messages unformatted
            log.debug("fmpy's logger proxy is not available")
        # kept alive for the life of the process: an FMU may keep calling a logger after
        # its instance is freed (pythonfmu's FMUs share the logger of the instance made
        # last), and a freed callback would crash the process
        _KEPT_CALLBACKS.append(cb)
        return cb

    def reasons(self) -> str:
        """The warnings and errors the FMU logged since the last call, as one clause."""
        messages = _FMU_MESSAGES.pop(self.name, ())
        self.messages.extend(messages)
        bad = [text for status, text in messages if status >= 1 and text]
        if not bad:
            return ""
        shown = [t if len(t) <= 300 else t[:297] + "..." for t in bad[-3:]]
        return "; the unit logged: " + " | ".join(shown)

    def _failed(self, call: str, message: str, status: int) -> SlaveError:
        return super()._failed(call, message + self.reasons(), status)

    def failure(self, t: float, h: float, status: int) -> SlaveError:
        return SlaveError(
            self.name,
            "fmi2DoStep",
            step_refused(h) + self.reasons(),
            time_s=t,
            status=status_name(status),
        )

    def _check(self, call: str, func: Any, *args: Any) -> Any:
        try:
            return func(*args)
        except Exception as exc:
            status = getattr(exc, "status", None)
            raise SlaveError(
                self.name,
                call,
                str(exc) + self.reasons(),
                time_s=self._time,
                status=None if status is None else status_name(status),
            ) from None

    def setup(self, start_time: float, parameters: Mapping[str, Any]) -> None:
        from fmpy.fmi2 import FMU2Slave

        if not self.fmi_version.startswith("2."):
            raise SlaveError(
                self.name,
                "setup",
                f"FMI {self.fmi_version} is not supported (FMI 2.0 co-simulation only)",
            )
        md = self.model_description
        if self._unzipdir is None:  # set up again after terminate()
            self._unzipdir = self._extract()
        self._fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._time = start_time
        release_pythonfmu_state_at_exit(self._fmu.dll)
        self._callbacks = self._logger_callbacks()
        self._check(
            "fmi2Instantiate",
            lambda: self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True),
        )
        # keyword arguments: fmpy's signature is setupExperiment(tolerance, startTime, stopTime)
        self._check(
            "fmi2SetupExperiment",
            lambda: self._fmu.setupExperiment(startTime=start_time, stopTime=self.stop_time),
        )
        self._set_parameters(parameters)
        self._check("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)

    def _set_parameters(self, parameters: Mapping[str, Any]) -> None:
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for key, value in parameters.items():
            info = self._vars.get(key)
            if info is None:
                raise SlaveError(self.name, "set parameter", f"no variable named {key!r}")
            vrs, vals = by_type.setdefault(info.type, ([], []))
            vrs.append(self._vr[key])
            vals.append(value)
        setters = {
            "Real": self._fmu.setReal,
            "Integer": self._fmu.setInteger,
            "Boolean": self._fmu.setBoolean,
            "String": self._fmu.setString,
        }
        for typ, (vrs, vals) in by_type.items():
            if typ == "String":
                vals = [str(v) for v in vals]  # fmpy encodes
            self._check(f"fmi2Set{typ}", setters[typ], vrs, vals)

    def initialize(self) -> None:
        self._check("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        # The exchange calls the C functions directly, through prototypes taking plain
        # addresses: fmpy's checked wrappers cost about 3 us per call (logging hook,
        # status check, ctypes argument objects), and the status is checked here.
        fmu = self._fmu
        self._component = fmu.component
        self._calls = {
            name: ctypes.CFUNCTYPE(ctypes.c_int, *argtypes)(
                ctypes.cast(getattr(fmu.dll, name), ctypes.c_void_p).value
            )
            for name, argtypes in DIRECT_PROTOTYPES.items()
        }

    def direct_functions(self) -> dict[str, Any] | None:
        """The instance and the addresses of its C functions ``fmi2SetReal``, ``fmi2GetReal``,
        ``fmi2DoStep``
        for a compiled caller (:mod:`orchestrator.master.compiled`), or None before
        initialisation."""
        if self._fmu is None or not self._calls:
            return None
        return self._addresses()

    def value_references(self, names: Sequence[str]) -> np.ndarray:
        return np.array([self._vr[k] for k in names], dtype=np.uint32)

    def bind_step(self) -> Callable[[float, float], None]:
        f, c = self._calls["fmi2DoStep"], self._component

        def step(t: float, h: float) -> None:
            self._time = t
            status = f(c, t, h, 1)
            if status == 1:  # fmi2Warning: the host's part, as in the compiled loop
                self.service(t, h)
            elif status > 1:
                raise self._failed("fmi2DoStep", step_refused(h), status)

        return step

    def get_state(self) -> Any:
        return self._check("fmi2GetFMUstate", self._fmu.getFMUState)

    def set_state(self, state: Any) -> None:
        self._check("fmi2SetFMUstate", self._fmu.setFMUState, state)

    def free_state(self, state: Any) -> None:
        self._check("fmi2FreeFMUstate", self._fmu.freeFMUState, state)

    def terminate(self) -> None:
        try:
            if self._fmu is not None:
                try:
                    self._fmu.terminate()
                finally:
                    self._fmu.freeInstance()
                    self._fmu = None
        finally:
            self.remove_extracted()

    def remove_extracted(self) -> None:
        """Delete the FMU's extracted copy (after :meth:`terminate`; no instance left)."""
        if self._fmu is None and getattr(self, "_unzipdir", None):
            import shutil

            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    def __del__(self) -> None:
        try:
            self.remove_extracted()
        except Exception:  # interpreter shutdown
            pass


#: Argument types of the directly called functions (instance and arrays as addresses).
DIRECT_PROTOTYPES = {
    "fmi2SetReal": (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p),
    "fmi2GetReal": (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p),
    "fmi2DoStep": (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int),
}


def step_refused(h: float) -> str:
    """The message of a refused step of ``h`` [s] (one wording for every caller)."""
    return f"step of {h:g} s refused"


def status_name(status: int) -> str:
    """The FMI 2.0 name of a status code."""
    return {
        0: "fmi2OK",
        1: "fmi2Warning",
        2: "fmi2Discard",
        3: "fmi2Error",
        4: "fmi2Fatal",
        5: "fmi2Pending",
    }.get(int(status), str(status))


class PythonSlave(Slave):
    """Base for in-process slaves: variables are Python attributes read/written by name.

    Subclasses define ``_variables`` (name -> VariableInfo), keep their inputs and
    outputs in two float arrays indexed by ``_index``, and implement the physics calls.
    """

    _variables: dict[str, VariableInfo]
    _index: dict[str, int]

    def __init__(self, name: str):
        self.name = name
        self.values = np.zeros(len(self._variables))

    @property
    def variables(self) -> Mapping[str, VariableInfo]:
        return self._variables

    def _handle(self, names: Sequence[str]) -> Any:
        idx = [self._index[n] for n in names]
        if idx == list(range(idx[0], idx[0] + len(idx))):
            return slice(idx[0], idx[0] + len(idx))  # contiguous: a view, no fancy indexing
        return np.array(idx, dtype=int)

    def prepare_inputs(self, names: Sequence[str]) -> Any:
        return self._handle(names)

    def prepare_outputs(self, names: Sequence[str]) -> Any:
        return self._handle(names)

    def set_inputs(self, handle: Any, values: np.ndarray) -> None:
        self.values[handle] = values
        self.inputs_changed()

    def get_outputs(self, handle: Any, out: np.ndarray) -> None:
        v = self.values[handle]
        out[: len(v)] = v

    def inputs_changed(self) -> None:
        """Called after inputs are set (direct-feedthrough outputs are updated here)."""
