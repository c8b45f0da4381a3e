"""FMUs driven through fmpy in the tests (not a conftest: that file belongs to all)."""

from __future__ import annotations

import shutil
from pathlib import Path

#: FMI callbacks handed to FMUs here, kept for the life of the process: fmpy's native
#: logger proxy keeps one global logger, the one registered last, so a freed callback
#: (a test's, or fmpy's simulate_fmu's) would crash the next FMU message of any instance.
_KEPT_CALLBACKS: list = []
#: Every message those callbacks received, in order (whichever test registered them): a
#: later FMU of any test logs through the proxy's last logger, so it lands here too.
ALL_MESSAGES: list[str] = []


def kept_callbacks(messages: list):
    """FMI 2.0 callbacks whose logger appends each message to ``messages`` (formatted by
    fmpy's proxy), registered as the proxy's logger and never freed."""
    from ctypes import byref

    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )
    from fmpy.logging import addLoggerProxy

    callbacks = fmi2CallbackFunctions()

    def log(*args) -> None:
        text = args[-1].decode()
        messages.append(text)
        ALL_MESSAGES.append(text)

    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))  # (formats the message before the Python logger)
    _KEPT_CALLBACKS.append(callbacks)
    return callbacks


class Fmu:
    """An FMU stepped through fmpy's FMU2Slave, its parameters and start inputs set
    before the initialisation; its messages in :attr:`messages`."""

    def __init__(self, path: Path, parameters: dict, start_inputs: dict | None = None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="native",
        )
        self.messages: list[str] = []
        self.fmu.instantiate(callbacks=kept_callbacks(self.messages))
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in {**parameters, **(start_inputs or {})}.items():
            self.set(name, value)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def set(self, name, value):
        t, vr = self.types[name], [self.vr[name]]
        if t == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif t == "Integer":
            self.fmu.setInteger(vr, [int(value)])
        elif t == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            self.fmu.setString(vr, [str(value)])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)
