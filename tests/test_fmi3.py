"""The FMI 3.0 editions of the native FMUs (issue 18, DESIGN 14): built, valid, equal to FMI 2.

- ``fmus/fmi3/<Model>.fmu`` for every native model: four platform binaries, the
  sources with the standard ``sources/buildDescription.xml``; FMPy's
  ``validate_fmu`` and fmu_manipulation_toolbox's checkers report nothing;
- its modelDescription is the FMI 2 twin's in FMI 3's words (the same names, value
  references, causality, variability, starts, bounds and dependencies), and its
  capability flags are the twin's where both standards have them;
- the Linux binary needs libc and libm only and exports every FMI 3.0 function;
- the outputs equal the FMI 2 twin's bit for bit: call by call on random inputs,
  in FMPy's ``simulate_fmu``, and in the master on a system of FMI 3.0 FMUs and on
  a mixed FMI 2 / FMI 3 system, in Gauss-Seidel and Jacobi mode;
- ``fmi3DoStep``'s flags: no event handling, no termination, no early return,
  ``lastSuccessfulTime`` the FMU's time after the call (accepted or refused);
- what the FMU does not have (event mode, other interface types, other variable
  types, nValues that are not the count) is refused by name and changes nothing;
- libcosim, which reads FMI 1 and 2 only, refuses an FMI 3.0 system with the reason.

The host programs (the C host, wine, ecos), the rebuild from the sources and the
fuzzer are in tests/test_fmi3_hosts.py (slow).
"""

from __future__ import annotations

import logging
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu

from components.cosim.description import System, loop_system
from components.cosim.master import simulate
from components.system import COMPONENTS, FIG6_EXCITATION, loop_parameters
from fmi_helpers import Opened
from native_helpers import NATIVE
from test_fmus import random_inputs, run_fmu
from test_native import NATIVE_CASES, _readelf

PLATFORMS = {"x86_64-linux": ".so", "x86_64-windows": ".dll", "x86_64-darwin": ".dylib",
             "aarch64-darwin": ".dylib"}
#: every function of fmi3Functions.h, and the work counter of the tests
FMI3_EXPORTS = {
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation", "fmi3InstantiateScheduledExecution", "fmi3FreeInstance",
    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3EnterEventMode",
    "fmi3Terminate", "fmi3Reset", "fmi3GetBinary", "fmi3SetBinary", "fmi3GetClock",
    "fmi3SetClock", "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies",
    "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState", "fmi3DeserializeFMUState", "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative", "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal", "fmi3SetShiftFraction", "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates", "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep",
    "fmi3SetTime", "fmi3SetContinuousStates", "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators", "fmi3GetContinuousStates", "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates", "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives", "fmi3DoStep", "fmi3ActivateModelPartition", "idobfuzzy_work",
} | {f"fmi3{way}{kind}" for way in ("Get", "Set") for kind in (
    "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
    "UInt64", "Boolean", "String")}


def toolbox_problems(fmu) -> tuple[list[str], list]:
    """What fmu_manipulation_toolbox's checkers (``fmutool -check``) log at WARNING or above,
    and the checkers (the schema checker says which version it found)."""
    from fmu_manipulation_toolbox.checker import get_checkers
    from fmu_manipulation_toolbox.operations import FMU
    records = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append
    logger = logging.getLogger("fmu_manipulation_toolbox")
    logger.addHandler(handler)
    checkers = [checker() for checker in get_checkers()]
    try:
        with FMU(str(fmu)) as opened:
            for checker in checkers:
                opened.apply_operation(checker)
    finally:
        logger.removeHandler(handler)
    return [r.getMessage() for r in records], checkers


@pytest.mark.parametrize("name", NATIVE)
def test_built_with_four_binaries_and_sources_and_valid(fmi3, name):
    fmu, unzipdir = fmi3[name]
    assert validate_fmu(str(fmu)) == []
    problems, checkers = toolbox_problems(fmu)
    assert problems == []
    assert checkers[0].compliant_with_version == "3.0"       # the schema checker ran
    with zipfile.ZipFile(fmu) as zf:
        members = set(zf.namelist())
    assert {f"binaries/{p}/{name}{s}" for p, s in PLATFORMS.items()} <= members
    assert not any(m.startswith(("binaries/linux64", "binaries/win64", "binaries/darwin64"))
                   for m in members)
    (configuration,) = read_build_description(str(fmu))
    (files,) = configuration.sourceFileSets
    assert configuration.modelIdentifier == name and files.language == "C99"
    assert files.sourceFiles[:4] == ["fmi3_layer.c", "fmi_core.c", "model_table.c", "support.c"]
    assert all((unzipdir / "sources" / f).is_file() for f in files.sourceFiles)


def _variables(md):
    kinds = {"Real": "Float64", "Integer": "Int32"}
    return [(v.name, v.valueReference, kinds.get(v.type, v.type), v.causality, v.variability,
             v.initial, v.start, v.min, v.max) for v in md.modelVariables
            if v.causality != "independent"]


@pytest.mark.parametrize("name", NATIVE)
def test_model_description_is_the_fmi2_twins_in_fmi3_words(fmi3, native, name):
    md3, md2 = (read_model_description(str(f[name][0])) for f in (fmi3, native))
    assert md3.fmiVersion == "3.0" and md3.instantiationToken != md2.guid
    assert _variables(md3) == _variables(md2)
    (time,) = [v for v in md3.modelVariables if v.causality == "independent"]
    assert (time.name, time.type, time.valueReference) == ("time", "Float64",
                                                           len(md2.modelVariables))
    for o3, o2 in zip(md3.outputs, md2.outputs, strict=True):
        assert o3.variable.name == o2.variable.name
        assert [d.name for d in o3.dependencies] == [d.name for d in o2.dependencies]
    cs3, cs2 = md3.coSimulation, md2.coSimulation
    assert cs3.canGetAndSetFMUstate and cs3.canSerializeFMUstate and not cs3.needsExecutionTool
    assert cs3.canHandleVariableCommunicationStepSize == cs2.canHandleVariableCommunicationStepSize
    assert cs3.fixedInternalStepSize == cs2.fixedInternalStepSize is None
    assert not cs3.hasEventMode and not cs3.providesIntermediateUpdate
    assert not cs3.mightReturnEarlyFromDoStep and not cs3.canReturnEarlyAfterIntermediateUpdate
    assert [k.name for k in COMPONENTS[name].inputs] == [v.name for v in md3.modelVariables
                                                         if v.causality == "input"]


@pytest.mark.parametrize("name", NATIVE)
def test_linux_binary_needs_only_libc_and_libm_and_exports_fmi3(fmi3, name):
    library = fmi3[name][1] / "binaries" / "x86_64-linux" / f"{name}.so"
    needed = {line.split("[")[1].split("]")[0]
              for line in _readelf("-d", str(library)).splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"} and "libc.so.6" in needed, needed
    exported = set()
    for line in _readelf("--dyn-syms", "-W", str(library)).splitlines():
        fields = line.split()
        if len(fields) >= 8 and fields[4] == "GLOBAL" and fields[6] != "UND":
            exported.add(fields[7].split("@")[0])
    assert exported == FMI3_EXPORTS, exported ^ FMI3_EXPORTS


@pytest.mark.parametrize("name, H, parameters", [c for c in NATIVE_CASES   # not the 10 s QP
                                                  if c[2].get("Np", 0) < 100])
def test_fmi3_equals_its_fmi2_twin_bit_for_bit(fmi3, native, name, H, parameters):
    parameters = dict(parameters)
    start, steps = parameters.pop("start", 0.0), 150
    inputs = random_inputs(name, 7, steps)
    runs = []
    for folder, label in ((fmi3, "three"), (native, "two")):
        o = Opened(*folder[name], label)
        try:
            runs.append(run_fmu(o, H, inputs, steps, parameters, start))
        finally:
            o.close()
    assert np.array_equal(runs[0], runs[1])
    assert np.ptp(runs[1]) > 0.0


#: model -> start values of FMPy's simulate_fmu
SIMULATE = {
    "Excitation": {"r1_step_amplitude": 1.0, "d_in1_sine_amplitude": 0.1,
                   "d_in1_sine_frequency": 0.2, "n1_noise_std": 0.01},
    "GrindingCircuit": {"u1": 0.3, "u2": -0.2, "d_out1": 0.05},
    "Idob": {"u0": 0.4, "y": 0.1, "sample_time": 0.5},
    "FuzzyPrefilter": {"r": 1.0, "y": 0.2},
    "MpcPrefilter": {"r1": 1.0, "r2": -0.5},
}


@pytest.mark.parametrize("name", NATIVE)
def test_fmpy_simulate_fmu_gives_the_fmi2_twins_outputs(fmi3, native, name):
    runs = [simulate_fmu(str(f[name][0]), stop_time=60.0, output_interval=0.3,
                         start_values=SIMULATE[name], logger=lambda *a: None)
            for f in (fmi3, native)]
    assert runs[0].dtype.names == runs[1].dtype.names and len(runs[0]) == 201
    for column in runs[0].dtype.names:
        error = float(np.max(np.abs(runs[0][column] - runs[1][column])))
        assert error <= 1e-12 and np.array_equal(runs[0][column], runs[1][column]), column
    assert max(np.ptp(runs[0][c]) for c in runs[0].dtype.names[1:]) > 0.0


@pytest.fixture(scope="module")
def fig6(native_dir, fmi3_dir):
    """The Fig. 6 loop on the FMI 2 FMUs, on the FMI 3 ones, and mixed (every other instance)."""
    parameters = loop_parameters(alpha=(15.0, 15.0), excitation=dict(FIG6_EXCITATION),
                                 idob_extra={"order": 1})
    two, three = loop_system(native_dir, parameters), loop_system(fmi3_dir, parameters)
    mixed = System({n: (three if k % 2 else two).components[n]
                    for k, n in enumerate(two.components)}, two.connections, two.parameters)
    assert {p.parent for p in mixed.components.values()} == {native_dir, fmi3_dir}
    return two, three, mixed


@pytest.mark.parametrize("mode", ["gauss-seidel", "jacobi"])
def test_the_master_runs_fmi3_and_mixed_systems_like_fmi2(fig6, mode, capfd):
    two, three, mixed = fig6
    expected = simulate(two, 0.1, 150.0, mode=mode)
    for system in (three, mixed):
        run = simulate(system, 0.1, 150.0, mode=mode)
        assert run.dtype.names == expected.dtype.names
        for column in expected.dtype.names:
            assert np.array_equal(run[column], expected[column]), column
    assert np.ptp(expected["plant.y1"]) > 0.01
    err = capfd.readouterr().err             # the kernel's note: once per process at most
    assert err.count("takes the Python loop") <= 1


def test_do_step_flags_tell_the_truth(open_fmi3):
    o = open_fmi3("Idob")
    o.start(0.0, {"sample_time": 0.5})
    assert o.fmu.doStep(0.0, 0.3) == (False, False, False, 0.3)
    assert o.fmu.doStep(0.3, 0.05) == (False, False, False, 0.3 + 0.05)
    lib = o.fmu.dll
    flags = [np.ctypeslib.ctypes.c_bool(True) for _ in range(3)]
    last = np.ctypeslib.ctypes.c_double(-1.0)
    ct = np.ctypeslib.ctypes
    status = lib.fmi3DoStep(ct.c_void_p(o.component), ct.c_double(9.0), ct.c_double(0.1),
                            ct.c_bool(True), *[ct.byref(f) for f in flags], ct.byref(last))
    assert status == 3 and "is not the FMU's current time 0.35" in o.texts()[-1]
    assert [f.value for f in flags] == [False] * 3 and last.value == 0.3 + 0.05   # unchanged
    status = lib.fmi3DoStep(ct.c_void_p(o.component), ct.c_double(0.35), ct.c_double(0.1),
                            ct.c_bool(True), None, *[ct.byref(f) for f in flags[1:]],
                            ct.byref(last))
    assert status == 3 and o.texts()[-1] == "fmi3DoStep: NULL eventHandlingNeeded pointer"
    assert o.fmu.doStep(0.35, 0.1) == (False, False, False, 0.35 + 0.1)     # nothing changed


def test_what_the_fmu_does_not_have_is_refused_by_name(open_fmi3, fmi3):
    o = open_fmi3("Idob")
    o.start(0.0)
    state = o.fmu.getFMUState()
    before = o.fmu.serializeFMUState(state)
    ct = np.ctypeslib.ctypes
    c, lib = ct.c_void_p(o.component), o.fmu.dll
    vr = (ct.c_uint * 1)(o.vr["u0"])
    calls = [
        (lambda: lib.fmi3EnterEventMode(c), "fmi3EnterEventMode is not supported by this FMU: "
                                            "it has no Event Mode"),
        (lambda: lib.fmi3EnterStepMode(c), "fmi3EnterStepMode is not supported"),
        (lambda: lib.fmi3EnterConfigurationMode(c), "no structural parameters"),
        (lambda: lib.fmi3GetFloat32(c, vr, ct.c_size_t(1), (ct.c_float * 1)(), ct.c_size_t(1)),
         f"value reference {o.vr['u0']} (u0) is a Float64, not a Float32"),
        (lambda: lib.fmi3GetFloat64(c, vr, ct.c_size_t(1), (ct.c_double * 2)(), ct.c_size_t(2)),
         "fmi3GetFloat64: nValues = 2, but 1 value references are given"),
        (lambda: lib.fmi3SetFloat64(c, (ct.c_uint * 1)(o.vr["time"]), ct.c_size_t(1),
                                    (ct.c_double * 1)(5.0), ct.c_size_t(1)),
         "time is the independent variable and cannot be set"),
        (lambda: lib.fmi3SetInt32(c, vr, ct.c_size_t(1), (ct.c_int32 * 1)(1), ct.c_size_t(1)),
         "is a Float64, not a Int32"),
        (lambda: lib.fmi3GetContinuousStates(c, (ct.c_double * 1)(), ct.c_size_t(1)),
         "it is a Co-Simulation FMU only"),
        (lambda: lib.fmi3Terminate(c), None),                          # allowed in Step Mode
    ]
    for call, message in calls[:-1]:
        assert call() == 3 and message in o.texts()[-1], (message, o.texts()[-1])
        now = o.fmu.getFMUState()
        assert o.fmu.serializeFMUState(now) == before                 # nothing changed
        o.fmu.freeFMUState(now)
    assert o.fmu.getFloat64([o.vr["time"]]) == [0.0]
    md = read_model_description(str(fmi3["Idob"][0]))
    fresh = Opened(*fmi3["Idob"], "fresh")
    fresh.fmu.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException):                  # FMI 3: not in Initialization Mode
        fresh.fmu.terminate()
    assert "fmi3Terminate is not allowed in state InitializationMode" in fresh.texts()[-1]
    fresh.close()
    for eventModeUsed, token, words in ((True, md.instantiationToken, "eventModeUsed must be "),
                                        (False, "{0}", "wrong instantiationToken")):
        texts = []
        bad = FMU3Slave(guid=token, unzipDirectory=str(fmi3["Idob"][1]), modelIdentifier="Idob",
                        instanceName="bad")
        with pytest.raises(Exception, match="Failed to instantiate"):
            bad.instantiate(eventModeUsed=eventModeUsed,
                            logMessage=lambda env, status, category, text: texts.append(text))
        assert words.encode() in texts[-1], texts
        bad.freeLibrary()


def test_libcosim_refuses_an_fmi3_system_with_the_reason(fig6, fmi3, tmp_path):
    from components.cosim import libcosim
    from components.cosim.ssp import Experiment, write_ssp
    from components.runtime.errors import LibcosimError
    _, three, mixed = fig6
    for system in (three, mixed):
        archive = write_ssp(tmp_path / "loop.ssp", system, Experiment(0.0, 1.0, 0.1))
        with pytest.raises(LibcosimError, match="reads only FMI 1.0 and 2.0 FMUs") as error:
            libcosim.run_ssp(archive, 0.1, 1.0, ["plant.y1"])
        assert "Idob.fmu" in str(error.value) and "run this system in the master" in \
            str(error.value)
    with pytest.raises(LibcosimError, match=r"Excitation.fmu is FMI 3.0"):
        libcosim.run_fmu(fmi3["Excitation"][0], {}, ["r1"], 0.1, 3)
