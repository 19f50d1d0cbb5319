"""The FMI 3.0 Co-Simulation call table of tests/fmi_fuzz.py (standard library only).

:func:`bind` gives the fuzzer its own ctypes prototypes of the FMI 3.0 functions
(``fmi3Functions.h``), so that it does not depend on how FMPy annotates them;
:data:`VALUE_TYPES` are the types of the project's variables (Float64, Int32,
Boolean), :data:`OTHER_TYPES` the FMI 3 types no variable of these FMUs has,
and :data:`UNSUPPORTED` every function of the FMI 3 API that a Co-Simulation
FMU without Event Mode, clocks, intermediate update, structural parameters,
derivatives and Model Exchange must refuse in every state (components/native/
fmi3_layer.c), with a signature that :func:`unsupported_args` turns into
arguments. The calls are JSON lists (the fuzzer replays and shrinks them):

- ``["other", label, type, "get" | "set", vrs, nValues]``: a getter or setter
  of a type without variables;
- ``["unsup", label, function, vrs, x]``: a function in :data:`UNSUPPORTED`;
  ``vrs`` sizes its arrays (``n``), ``x`` is its Float64 argument;
- ``["inst", label, variant]``: an instantiation, ``variant`` in :data:`INSTANTIATIONS`.
"""

from __future__ import annotations

from ctypes import (CFUNCTYPE, addressof, c_bool, c_char_p, c_double, c_float, c_int,
                    c_int8, c_int16, c_int32, c_int64, c_size_t, c_uint, c_uint8, c_uint16,
                    c_uint32, c_uint64, c_void_p)

#: fmi3LogMessageCallback(instanceEnvironment, status, category, message)
LOGGER = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
#: letter of the fuzzer's rows -> (FMI 3 type name, C type)
VALUE_TYPES = {"R": ("Float64", c_double), "I": ("Int32", c_int32), "B": ("Boolean", c_bool)}
#: the types of FMI 3.0 that no variable of the project's FMUs has -> C type of a value
OTHER_TYPES = {"Float32": c_float, "Int8": c_int8, "UInt8": c_uint8, "Int16": c_int16,
               "UInt16": c_uint16, "UInt32": c_uint32, "Int64": c_int64, "UInt64": c_uint64,
               "String": c_char_p, "Binary": c_void_p}
#: instantiations: variant -> (function, eventModeUsed, earlyReturnAllowed, token) where
#: token None is the right instantiationToken, "" a wrong one, False NULL; all but
#: "valid" and "early-return" must return NULL
INSTANTIATIONS = {
    "valid": ("fmi3InstantiateCoSimulation", False, False, None),
    "early-return": ("fmi3InstantiateCoSimulation", False, True, None),
    "event-mode": ("fmi3InstantiateCoSimulation", True, False, None),
    "token": ("fmi3InstantiateCoSimulation", False, False, ""),
    "null-token": ("fmi3InstantiateCoSimulation", False, False, False),
    "model-exchange": ("fmi3InstantiateModelExchange", False, False, None),
    "scheduled": ("fmi3InstantiateScheduledExecution", False, False, None),
}
VALID_INSTANTIATIONS = {"valid", "early-return"}

#: what a C argument of :data:`UNSUPPORTED` is, by letter: ``V`` value references
#: (``vrs``), ``n`` their count, ``v`` one of them (or 0), ``D`` the Float64 ``x``, ``B``
#: fmi3True; arrays of max(1, n) elements: ``d`` Float64, ``i`` Int32 (all 1: orders),
#: ``u`` UInt64, ``z`` size_t, ``b`` Boolean, ``k`` int (enums)
_ARRAYS = {"d": c_double, "i": c_int32, "u": c_uint64, "z": c_size_t, "b": c_bool, "k": c_int}
_SCALARS = {"n": c_size_t, "v": c_uint, "D": c_double, "B": c_bool}
#: function -> the letters of its arguments after the instance (fmi3Functions.h)
UNSUPPORTED = {
    "fmi3EnterEventMode": "", "fmi3EnterStepMode": "", "fmi3EvaluateDiscreteStates": "",
    "fmi3UpdateDiscreteStates": "bbbbbd", "fmi3EnterConfigurationMode": "",
    "fmi3ExitConfigurationMode": "", "fmi3GetClock": "Vnb", "fmi3SetClock": "Vnb",
    "fmi3GetIntervalDecimal": "Vndk", "fmi3GetIntervalFraction": "Vnuuk",
    "fmi3GetShiftDecimal": "Vnd", "fmi3GetShiftFraction": "Vnuu",
    "fmi3SetIntervalDecimal": "Vnd", "fmi3SetIntervalFraction": "Vnuu",
    "fmi3SetShiftDecimal": "Vnd", "fmi3SetShiftFraction": "Vnuu",
    "fmi3ActivateModelPartition": "vD", "fmi3GetOutputDerivatives": "Vnidn",
    "fmi3GetDirectionalDerivative": "VnVndndn", "fmi3GetAdjointDerivative": "VnVndndn",
    "fmi3GetNumberOfVariableDependencies": "vz", "fmi3GetVariableDependencies": "vzVzkn",
    "fmi3EnterContinuousTimeMode": "", "fmi3CompletedIntegratorStep": "Bbb",
    "fmi3SetTime": "D", "fmi3SetContinuousStates": "dn",
    "fmi3GetContinuousStateDerivatives": "dn", "fmi3GetEventIndicators": "dn",
    "fmi3GetContinuousStates": "dn", "fmi3GetNominalsOfContinuousStates": "dn",
    "fmi3GetNumberOfEventIndicators": "z", "fmi3GetNumberOfContinuousStates": "z",
}

P = c_void_p   # every pointer argument: arrays, out-arguments, strings of bytes
_I = [c_void_p]
#: function -> (restype, argtypes) of the calls the fuzzer makes
PROTOTYPES = {
    "fmi3InstantiateCoSimulation": (c_void_p, [c_char_p, c_char_p, c_char_p, c_bool, c_bool,
                                               c_bool, c_bool, P, c_size_t, c_void_p, LOGGER,
                                               c_void_p]),
    "fmi3InstantiateModelExchange": (c_void_p, [c_char_p, c_char_p, c_char_p, c_bool, c_bool,
                                                c_void_p, LOGGER]),
    "fmi3InstantiateScheduledExecution": (c_void_p, [c_char_p, c_char_p, c_char_p, c_bool,
                                                     c_bool, c_void_p, LOGGER, c_void_p,
                                                     c_void_p, c_void_p]),
    "fmi3FreeInstance": (None, _I),
    "fmi3SetDebugLogging": (c_int, _I + [c_bool, c_size_t, P]),
    "fmi3EnterInitializationMode": (c_int, _I + [c_bool, c_double, c_double, c_bool, c_double]),
    "fmi3ExitInitializationMode": (c_int, _I),
    "fmi3Terminate": (c_int, _I),
    "fmi3Reset": (c_int, _I),
    "fmi3DoStep": (c_int, _I + [c_double, c_double, c_bool, P, P, P, P]),
    "fmi3GetFMUState": (c_int, _I + [P]),
    "fmi3SetFMUState": (c_int, _I + [c_void_p]),
    "fmi3FreeFMUState": (c_int, _I + [P]),
    "fmi3SerializedFMUStateSize": (c_int, _I + [c_void_p, P]),
    "fmi3SerializeFMUState": (c_int, _I + [c_void_p, P, c_size_t]),
    "fmi3DeserializeFMUState": (c_int, _I + [P, c_size_t, P]),
    **{f"fmi3{op}{t}": (c_int, _I + [P, c_size_t, P, c_size_t])
       for op in ("Get", "Set") for t in [name for name, _ in VALUE_TYPES.values()]
       + [t for t in OTHER_TYPES if t != "Binary"]},
    "fmi3GetBinary": (c_int, _I + [P, c_size_t, P, P, c_size_t]),
    "fmi3SetBinary": (c_int, _I + [P, c_size_t, P, P, c_size_t]),
    **{name: (c_int, _I + [_SCALARS.get(k, P) for k in letters])
       for name, letters in UNSUPPORTED.items()},
}


def bind(dll) -> dict:
    """name -> a function of ``dll`` with the prototype of :data:`PROTOTYPES`.

    ``dll[name]`` makes a function object of its own (``getattr`` would share the
    one FMPy annotated)."""
    functions = {}
    for name, (restype, argtypes) in PROTOTYPES.items():
        f = dll[name]
        f.restype, f.argtypes = restype, argtypes
        functions[name] = f
    return functions


def unsupported_args(letters: str, vrs: list, x: float) -> list:
    """The C arguments (after the instance) of a function of :data:`UNSUPPORTED`."""
    n, args = len(vrs), []
    for k in letters:
        if k == "V":
            args.append((c_uint * max(1, n))(*vrs))
        elif k == "n":
            args.append(n)
        elif k == "v":
            args.append(vrs[0] if vrs else 0)
        elif k == "D":
            args.append(x)
        elif k == "B":
            args.append(True)
        else:
            array = (_ARRAYS[k] * max(1, n))()
            if k == "i":
                array[:] = [1] * len(array)
            args.append(array)
    return args


_BYTE = (c_uint8 * 1)(7)


def other_args(type_name: str, get: bool, vrs: list, n_values: int) -> list:
    """The C arguments (after the instance) of fmi3Get/Set<type_name> of :data:`OTHER_TYPES`.

    A Binary call gets ``valueSizes`` too, and the values of its setter point to one byte.
    """
    size = max(1, n_values, len(vrs))
    refs = (c_uint * max(1, len(vrs)))(*vrs)
    if type_name == "Binary":
        values = (c_void_p * size)(*([None if get else addressof(_BYTE)] * size))
        return [refs, len(vrs), (c_size_t * size)(*([1] * size)), values, n_values]
    ctype = OTHER_TYPES[type_name]
    values = (ctype * size)(*([] if get else [b"x" if ctype is c_char_p else 0] * size))
    return [refs, len(vrs), values, n_values]


__all__ = ["LOGGER", "VALUE_TYPES", "OTHER_TYPES", "INSTANTIATIONS", "VALID_INSTANTIATIONS",
           "UNSUPPORTED", "PROTOTYPES", "bind", "unsupported_args", "other_args"]
