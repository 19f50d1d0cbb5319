"""Drive an FMU through FMPy's FMU2Slave and capture its log messages (tests only)."""

from __future__ import annotations

from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2OK)


def status_of(call, *args):
    """Run an FMPy call; return its FMI status (FMPy raises above fmi2Warning)."""
    try:
        result = call(*args)
    except FMICallException as exc:
        return exc.status
    return fmi2OK if result is None else result


def make_callbacks(logger) -> fmi2CallbackFunctions:
    """FMI callbacks with a Python logger (FMI 2.0 requires the memory functions too)."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    return callbacks


class Opened:
    """An instantiated FMU2Slave plus the log messages it produced."""

    def __init__(self, fmu_path: Path, unzipdir: Path, name: str = "toy", logging_on=False):
        md = read_model_description(str(fmu_path))
        self.model_description = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []

        def logger(env, instance_name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.callbacks = make_callbacks(logger)
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def texts(self, status=None):
        return [m for s, _, m in self.messages if status is None or s == status]

    def start(self, start_time: float = 0.0, parameters=None):
        """setupExperiment, apply ``parameters`` in initialization mode, exit it."""
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(**(parameters or {}))
        self.fmu.exitInitializationMode()

    def set(self, **values) -> None:
        """Set variables by name, each with the FMI type of its variable."""
        for name, value in values.items():
            kind = self.types[name]
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean}[kind]
            setter([self.vr[name]], [value])

    def get(self, *names) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self):
        self.fmu.freeInstance()


