"""One FMU instance on FMPy: instantiate, set up, start values, initialise (the one session).

:class:`FmuSession` is how the master, the benchmark and the tests open an
FMU instance. It keeps the instance's log, and :meth:`FmuSession.start`
does what FMPy's ``simulateCS`` does: ``fmi2SetupExperiment``, the start
values that may be set in the instantiated state (variability not
constant, initial exact or approx: the parameters) before
``fmi2EnterInitializationMode``, the rest that may be set in initialization
mode (inputs) after it. A value that may be set in neither is refused by
name before any call. An FMI 3.0 FMU (by its modelDescription's ``fmiVersion``)
is opened with FMPy's ``FMU3Slave``: its set-up goes to
``fmi3EnterInitializationMode``, and :attr:`FmuSession.api` names its functions.
"""

from __future__ import annotations

import ctypes
from typing import Mapping

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, fmi2Integer, fmi2OK, fmi2Real,
                       fmi2ValueReference)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3Int32

from .standards import Api, fmi_version

__all__ = ["FmuSession", "settable_in_instantiated", "settable_in_initialization"]


def settable_in_instantiated(variable) -> bool:
    """FMI 2.0: may be set between instantiation and initialization mode."""
    return variable.variability != "constant" and variable.initial in ("exact", "approx")


def settable_in_initialization(variable) -> bool:
    """FMI 2.0: may be set in initialization mode."""
    return (variable.variability != "constant" and variable.initial == "exact") \
        or variable.causality == "input"


class FmuSession:
    """An FMU instance (FMPy ``FMU2Slave``) and the log messages it produced.

    Parameters
    ----------
    unzipdir : str or Path
        The extracted FMU.
    model_description : fmpy.model_description.ModelDescription, optional
        Read from ``unzipdir`` if omitted.
    name : str
        Instance name.
    logging_on : bool
        Ask the FMU for debug logging.
    guid : str, optional
        The GUID passed to ``fmi2Instantiate``; the modelDescription's by default.
    instantiate : bool
        Call ``fmi2Instantiate`` now (FMPy raises if it returns NULL).
    pool : SharedExtractions, optional
        Take the loaded library from this pool
        (:data:`components.cosim.extracted.SHARED`, for an FMU it extracted) and give
        it back, loaded, on :meth:`close`; the default loads the library for this
        instance and unloads it with the instance (FMPy's ``freeInstance``).
    """

    def __init__(self, unzipdir, model_description=None, name: str = "instance",
                 logging_on: bool = False, guid: str | None = None, instantiate: bool = True,
                 pool=None):
        md = model_description or read_model_description(str(unzipdir))
        self.name, self.model_description, self.logging_on = name, md, logging_on
        self.variables = {v.name: v for v in md.modelVariables}
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        #: (status, category, message) of every log call
        self.messages: list[tuple[int, str, str]] = []
        #: the FMI version (2 or 3) and the names of its functions
        self.api = Api(fmi_version(md))
        self.pool = pool if guid is None and self.api.version == 2 else None
        slave = FMU2Slave if self.api.version == 2 else FMU3Slave
        self.fmu = self.pool.slave(str(unzipdir), md, name) if self.pool is not None else \
            slave(guid=md.guid if guid is None else guid, unzipDirectory=str(unzipdir),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)

        def logger(env, instance_name, status, category, message):
            self.messages.append((status, category.decode("utf-8", "replace") if category else "",
                                  message.decode("utf-8", "replace") if message else ""))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.log_message = lambda env, status, category, message: logger(  # FMI 3's logger
            env, None, status, category, message)
        self.component = None
        if instantiate:
            self.instantiate()

    # -- log ---------------------------------------------------------------------
    @property
    def log(self) -> list[str]:
        """The log as lines ``[status N] message``."""
        return [f"[status {s}] {m}" for s, _, m in self.messages]

    def texts(self, status: int | None = None) -> list[str]:
        """The log messages, only those of ``status`` if given."""
        return [m for s, _, m in self.messages if status is None or s == status]

    # -- lifecycle ---------------------------------------------------------------
    def instantiate(self) -> None:
        """``fmi2Instantiate`` (``fmi3InstantiateCoSimulation``); ``FMICallException`` on NULL."""
        try:
            if self.api.version == 2:
                self.fmu.instantiate(callbacks=self.callbacks, loggingOn=self.logging_on)
            else:
                self.fmu.instantiate(loggingOn=self.logging_on, logMessage=self.log_message)
        except FMICallException:
            raise
        except Exception as error:  # FMPy raises a bare Exception for NULL
            raise FMICallException(self.api.instantiate, None) from error
        self.component = self.fmu.component

    def start(self, start_time: float = 0.0, stop_time: float | None = None,
              start_values: Mapping | None = None, exit_initialization: bool = True,
              where: dict | None = None) -> None:
        """Set up, apply start values by variability and causality, initialise.

        ``where["call"]``, if given, names each call as it is made (a caller
        reporting a failure says which one failed).

        Raises
        ------
        ValueError
            Before any call, for a value that is not a variable or may not be set.
        FMICallException
            If a call fails.
        """
        start_values = dict(start_values or {})
        early, late = {}, {}
        for name, value in start_values.items():
            variable = self.variables.get(name)
            if variable is None:
                raise ValueError(f"{self.name} has no variable {name!r}")
            if settable_in_instantiated(variable):
                early[name] = value
            elif settable_in_initialization(variable):
                late[name] = value
            else:
                raise ValueError(f"{self.name}.{name} ({variable.causality}, "
                                 f"{variable.variability}) cannot be given a start value")
        where = {} if where is None else where
        if self.api.version == 2:
            where["call"] = "fmi2SetupExperiment"
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
        for name, value in early.items():
            where["call"] = f"set parameter {name}"
            self.set_one(name, value)
        where["call"] = self.api.enter
        if self.api.version == 2:
            self.fmu.enterInitializationMode()
        else:                               # FMI 3: the set-up comes with it
            self.fmu.enterInitializationMode(startTime=start_time, stopTime=stop_time)
        for name, value in late.items():
            where["call"] = f"set input {name}"
            self.set_one(name, value)
        if exit_initialization:
            where["call"] = self.api.exit
            self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        """Set variables by name, each with the FMI type of its variable."""
        for name, value in values.items():
            self.set_one(name, value)

    def set_one(self, name: str, value) -> int:
        """Set one variable with its FMI type; the status (FMPy raises above Warning)."""
        kind = self.types[name]
        vr = (fmi2ValueReference * 1)(self.vr[name])
        fmi3 = {"Float64": (fmi3Float64, float), "Int32": (fmi3Int32, int),
                "Boolean": (fmi3Boolean, bool)}.get(kind) if self.api.version == 3 else None
        if fmi3 is not None:
            status = getattr(self.fmu, f"fmi3Set{kind}")(self.component, vr, 1,
                                                         (fmi3[0] * 1)(fmi3[1](value)), 1)
        elif kind == "Real":
            status = self.fmu.fmi2SetReal(self.component, vr, 1, (fmi2Real * 1)(float(value)))
        elif kind == "Integer":
            status = self.fmu.fmi2SetInteger(self.component, vr, 1, (fmi2Integer * 1)(int(value)))
        elif kind == "Boolean":
            status = self.fmu.fmi2SetBoolean(self.component, vr, 1,
                                             (fmi2Boolean * 1)(bool(value)))
        else:
            raise ValueError(f"{self.name}.{name}: unsupported type {kind}")
        return fmi2OK if status is None else status

    def get(self, *names) -> list[float]:
        """Real (FMI 3: Float64) variables by name."""
        vrs = [self.vr[n] for n in names]
        return self.fmu.getReal(vrs) if self.api.version == 2 else self.fmu.getFloat64(vrs)

    def work(self) -> int | None:
        """The work units the instance has spent (:mod:`components.runtime.work`).

        Read from the binary's ``idobfuzzy_work``, which every FMU of this
        project exports; None for an FMU without it.
        """
        function = getattr(self.fmu.dll, "idobfuzzy_work", None)
        if function is None:
            return None
        function.restype, function.argtypes = ctypes.c_ulonglong, [ctypes.c_void_p]
        return int(function(self.component))

    def close(self) -> None:
        """``fmi2FreeInstance`` (once; errors while freeing are ignored); a pooled
        library goes back to its pool, loaded."""
        if self.component is not None:
            try:
                if self.pool is not None:        # the library stays loaded for the next run
                    self.fmu.fmi2FreeInstance(self.component)
                else:
                    self.fmu.freeInstance()
            except Exception:  # noqa: BLE001 - freeing must not hide an earlier error
                pass
            self.component = None
        if self.pool is not None:
            self.pool.give_back(self.fmu)
            self.pool = None
