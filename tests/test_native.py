"""The native FMUs (DESIGN section 12): valid, self-contained, equal to the Python FMUs.

Every test compares with the Python FMU of the same block or names a property of
the FMU itself: the modelDescription (generated from the same table), the
linux64 binary (libc and libm only, the FMI 2.0 CS functions exported), the
sources (they build alone with strict flags), the numbers (native = Python
within 1e-10 on random inputs, the noise bit for bit), the state functions, the
errors (the Python FMUs' messages) and the host contract of DESIGN section 11.
"""

from __future__ import annotations

import math
import shutil
import signal
import struct
import subprocess
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import fmi2Error, fmi2OK
from fmpy.validation import validate_fmu

from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.system import COMPONENTS, FIG6_EXCITATION, loop_parameters
from fmi_helpers import Opened, check_state_round_trip, status_of
from eq1_models import MODELS as EQ1_MODELS, coefficient_settings
import native_state
from native_helpers import EXPORTS, NATIVE
from test_fmus import CORE_CASES, ERROR_CASES, random_inputs, run_fmu

TOLERANCE = 1e-10


@pytest.mark.parametrize("name", NATIVE)
def test_built_valid_and_self_contained(native, name):
    fmu, unzipdir = native[name]
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    cs = md.coSimulation
    assert not cs.needsExecutionTool and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    with zipfile.ZipFile(fmu) as zf:
        members = set(zf.namelist())
    for platform, suffix in (("linux64", ".so"), ("win64", ".dll"), ("darwin64", ".dylib")):
        assert f"binaries/{platform}/{name}{suffix}" in members
    assert not any(m.startswith("resources/") for m in members)        # no Python inside
    listed = [f.get("name") for f in ET_sources(unzipdir)]
    assert listed and all((unzipdir / "sources" / f).is_file() for f in listed)
    from components.native.build import COMMON_C, MODELS
    assert listed == [*COMMON_C, *MODELS[name][0]]          # what the build compiles


def ET_sources(unzipdir: Path):
    from xml.etree import ElementTree as ET
    return ET.parse(unzipdir / "modelDescription.xml").getroot().iter("File")


def _variables(md):
    return [(v.name, v.valueReference, v.description, v.causality, v.variability, v.initial,
             v.type, None if v.start is None else (v.start.lower() if v.type == "Boolean"
                                                   else float(v.start)),
             v.min and float(v.min), v.max and float(v.max)) for v in md.modelVariables]


@pytest.mark.parametrize("name", NATIVE)
def test_model_description_equals_the_python_one(extracted, native, name):
    python = read_model_description(str(extracted[name][0]))
    md = read_model_description(str(native[name][0]))
    assert _variables(md) == _variables(python)
    assert [(u.variable.name, [d.name for d in u.dependencies], u.dependenciesKind)
            for u in md.outputs] == [(u.variable.name, [d.name for d in u.dependencies],
                                      u.dependenciesKind) for u in python.outputs]
    assert [(u.variable.name, sorted(d.name for d in u.dependencies)) for u in md.initialUnknowns] \
        == [(u.variable.name, sorted(d.name for d in u.dependencies))
            for u in python.initialUnknowns]
    assert (md.modelName, md.description, md.coSimulation.modelIdentifier) == \
        (python.modelName, python.description, python.coSimulation.modelIdentifier)
    header = (native[name][1] / "sources" / "model_interface.h").read_text()
    guid = (native[name][1] / "sources" / "model_guid.h").read_text()
    assert f'#define MODEL_GUID "{md.guid}"' in guid and "MODEL_GUID" not in header  # one GUID
    for p in COMPONENTS[name].parameters:                         # defaults from the table
        assert f'X("{p.name}", ' in header


#: the C files that hold nothing of a model: one object per target for every native FMU
MODEL_FREE = ("fmi2_layer.c", "fmi_core.c", "support.c", "lti.c", "eq1.c", "element.c", "qp.c")


def test_only_the_model_table_and_the_model_files_include_the_model(native):
    """The core, the layer and the numerics include neither the model's interface nor its
    GUID, and read the same bytes in every FMU: the object cache compiles each of them
    once per target (components/native/toolchain.py)."""
    from components.native.toolchain import _included
    model_own = {"model_interface.h", "model_guid.h"}
    closures: dict[str, set] = {}
    for name in NATIVE:
        folder = native[name][1] / "sources"
        assert model_own <= _included(folder, "model_table.c", set())
        for c_file in MODEL_FREE:
            if (folder / c_file).is_file():
                seen = _included(folder, c_file, set())
                assert not seen & model_own, (name, c_file, seen & model_own)
                closures.setdefault(c_file, set()).add(
                    tuple((n, (folder / n).read_bytes()) for n in sorted(seen)))
    assert set(closures) == set(MODEL_FREE)
    assert all(len(variants) == 1 for variants in closures.values()), \
        {c: len(v) for c, v in closures.items()}


@pytest.mark.parametrize("name", NATIVE)
def test_an_fmi3_edition_compiles_only_its_table_and_its_layer_beyond_the_fmi2_one(
        tmp_path, name):
    """Every other C file reads the same bytes in both editions: the same object."""
    from components.native.build import stage_sources
    from components.native.toolchain import _included
    staged = {}
    for fmi in (2, 3):
        folder = tmp_path / f"fmi{fmi}"
        c_files, _ = stage_sources(name, folder, fmi=fmi)
        staged[fmi] = {c: tuple((n, (folder / n).read_bytes())
                                for n in sorted(_included(folder, c, set())))
                       for c in c_files}
    own = {"model_table.c", "fmi2_layer.c", "fmi3_layer.c"}
    shared = set(staged[2]) - own
    assert shared == set(staged[3]) - own and "fmi_core.c" in shared
    assert all(staged[2][c] == staged[3][c] for c in shared)
    assert staged[2]["model_table.c"] != staged[3]["model_table.c"]       # the GUIDs differ


def _readelf(*args) -> str:
    if shutil.which("readelf") is None:
        pytest.skip("readelf (binutils) is not installed")
    return subprocess.run(["readelf", *args], capture_output=True, text=True, check=True).stdout


@pytest.mark.parametrize("name", NATIVE)
def test_linux_binary_needs_only_libc_and_libm_and_exports_fmi2(native, name):
    library = native[name][1] / "binaries" / "linux64" / f"{name}.so"
    needed = {line.split("[")[1].split("]")[0]
              for line in _readelf("-d", str(library)).splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"} and "libc.so.6" in needed, needed
    exported = set()
    for line in _readelf("--dyn-syms", "-W", str(library)).splitlines():
        fields = line.split()
        if len(fields) >= 8 and fields[4] == "GLOBAL" and fields[6] != "UND":
            exported.add(fields[7].split("@")[0])
    assert exported == EXPORTS, exported ^ EXPORTS


@pytest.mark.parametrize("name", NATIVE)
def test_sources_build_from_the_fmu_alone_and_run(native, name, tmp_path):
    fmu, _ = native[name]
    unzipdir = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipdir)
    listed = [f.get("name") for f in ET_sources(unzipdir)]
    shipped = unzipdir / "binaries" / "linux64" / f"{name}.so"
    shipped.rename(tmp_path / "shipped.so")
    command = ["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-shared", "-fPIC",
               *listed, "-o", str(shipped), "-lm"]
    result = subprocess.run(command, cwd=unzipdir / "sources", capture_output=True, text=True,
                            env={"PATH": "/usr/bin:/bin"})
    assert result.returncode == 0 and not result.stderr, result.stderr
    H, steps = 0.37, 100
    inputs = random_inputs(name, 3, steps)
    rebuilt = run_fmu(Opened(fmu, unzipdir, "rebuilt"), H, inputs, steps)
    shipped.unlink()
    shutil.copy(tmp_path / "shipped.so", shipped)
    original = run_fmu(Opened(fmu, unzipdir, "shipped"), H, inputs, steps)
    assert np.array_equal(rebuilt, original)


# -- native = Python ------------------------------------------------------------------
#: delays that are no multiple of H, sampled blocks whose sample time is no multiple of H
NATIVE_CASES = CORE_CASES + [
    ("GrindingCircuit", 0.1, {"g11_delay": 9.05, "g22_delay": 1.13, "start": 2.0}),
    ("Idob", 0.1, {"sample_time": 0.45, "delay": 8.53}),
    ("Idob", 0.37, {"sample_time": 1.0, "delay": 0.81, "order": 3, "alpha": 4.0,
                    "enabled": False}),
    *[("Idob", 0.1, {**coefficient_settings(*EQ1_MODELS[label][:2]), "alpha": 2.0,
                     "delay": EQ1_MODELS[label][2] + 0.03, "sample_time": 0.3})
      for label in ("complex RHP pair", "real and complex RHP, no LHP")],     # Eq. (1) in C
    ("Idob", 0.1, {**coefficient_settings(np.polymul([1.0, -1.0], np.poly([-2.0] * 4)),
                                          np.poly([-1.0] * 6)),
                   "alpha": 1.5, "delay": 1.2}),       # zeros on both sides, one repeated
    ("FuzzyPrefilter", 0.1, {"sample_time": 0.25, "u_min": -0.3, "u_max": 0.3}),
    ("FuzzyPrefilter", 0.37, {"sample_time": 1.0, "output_span": 2}),
    ("FuzzyPrefilter", 0.37, {"sample_time": 0.0, "output_span": 2, "inference": 1}),
    ("MpcPrefilter", 0.5, {}),
    ("MpcPrefilter", 0.3, {"sample_time": 1.0, "du_max": 0.05}),       # T no multiple of H
    ("MpcPrefilter", 0.5, {"u_min": -0.3, "u_max": 0.4, "du_max": 0.02, "start": 3.0}),
    ("MpcPrefilter", 0.37, {"Np": 30, "Nc": 10, "sample_time": 2.3, "g12_delay": 4.7,
                            "g21_zero": 0.0, "wu2": 0.0}),
    ("MpcPrefilter", 1.0, {"Np": 200, "Nc": 100, "u_min": -0.05, "u_max": 0.05,
                           "du_max": 0.01, "steps": 40}),     # the QP at its largest (slow in Python)
    ("Excitation", 0.1, {"r2_step_amplitude": -0.2, "r2_step_time": 1.05,
                         "d_out1_sine_amplitude": 0.3, "d_out1_sine_frequency": 0.7,
                         "d_out1_sine_time": 2.02, "n1_noise_std": 0.1, "n1_noise_seed": -7}),
]


@pytest.mark.parametrize("name, H, parameters", NATIVE_CASES)
def test_native_equals_the_python_fmu(extracted, open_native, name, H, parameters):
    parameters = dict(parameters)
    start, steps = parameters.pop("start", 0.0), parameters.pop("steps", 300)
    inputs = random_inputs(name, 11, steps)
    python = Opened(*extracted[name], "python")
    try:
        expected = run_fmu(python, H, inputs, steps, parameters, start)
    finally:
        python.close()
    actual = run_fmu(open_native(name), H, inputs, steps, parameters, start)
    assert np.ptp(expected) > 0.0
    error = float(np.max(np.abs(actual - expected)))
    print(f"{name} H = {H} {parameters}: max |native - python| = {error:.3g}")
    assert error <= TOLERANCE


def test_the_noise_equals_the_python_noise_bit_for_bit(extracted, open_native):
    parameters = {"n1_noise_std": 0.3, "n1_noise_seed": 123456, "n2_noise_std": 2.0,
                  "n2_noise_seed": -2**31, "n2_noise_period": 0.05}
    python = Opened(*extracted["Excitation"], "python")
    try:
        expected = run_fmu(python, 0.05, lambda k: [], 4000, parameters)
    finally:
        python.close()
    actual = run_fmu(open_native("Excitation"), 0.05, lambda k: [], 4000, parameters)
    assert np.std(expected[:, 7]) > 1.0
    assert np.array_equal(actual, expected)       # glibc's log, sqrt, cos: the same bits


@pytest.mark.parametrize("H, stop, mode, noise", [(0.1, 600.0, "gauss-seidel", False),
                                                  (0.37, 370.0, "jacobi", True)])
def test_the_loop_equals_the_python_loop(fmu_dir, native_dir, H, stop, mode, noise):
    excitation = dict(FIG6_EXCITATION, r1_step_amplitude=0.02, r1_step_time=50.0)
    if noise:
        excitation.update(n1_noise_std=0.01, n2_noise_std=0.02, n2_noise_period=0.25)
    parameters = loop_parameters(excitation=excitation,
                                 fuzzy_extra={"sample_time": 1.0} if noise else None,
                                 idob_extra={"sample_time": 0.5} if noise else None)
    python = simulate(loop_system(fmu_dir, parameters), H, stop, mode=mode)
    ours = simulate(loop_system(native_dir, parameters), H, stop, mode=mode)
    assert ours.dtype.names == python.dtype.names
    errors = {n: float(np.max(np.abs(ours[n] - python[n]))) for n in python.dtype.names}
    print(f"loop H = {H} {mode}: max |native - python| = {max(errors.values()):.3g}")
    assert max(errors.values()) <= TOLERANCE, errors
    assert np.ptp(python["plant.y1"]) > 1e-3 and np.ptp(python["idob2.d_hat"]) > 1e-3


# -- states ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NATIVE)
def test_state_get_set_serialize_and_reset(open_native, name):
    parameters = {"n1_noise_std": 0.01} if name == "Excitation" else {}
    check_state_round_trip(open_native, name, random_inputs(name, 5, 300), 0.37, parameters)


def _checksummed(data: bytes) -> bytes:
    """``data`` (without its last 8 bytes) with a valid FNV-1a 64 checksum (fmi2_layer.h)."""
    h = 0xCBF29CE484222325
    for byte in data[:-8]:
        h = ((h ^ byte) * 0x100000001B3) & (2**64 - 1)
    return data[:-8] + struct.pack("<Q", h)


def _item_offset(data: bytes, guid: str, index: int) -> int:
    """Offset of the tagged payload item number ``index``."""
    return 8 + 8 + 8 + len(guid) + 8 + 9 * index


def _broken_states(o, data: bytes, guid: str):
    n_inputs = len([v for v in o.model_description.modelVariables if v.causality == "input"])
    time_item = _item_offset(data, guid, native_state.TIME_ITEM)
    nan = data[:time_item + 1] + struct.pack("<d", math.nan) + data[time_item + 9:]
    wrong_tag = data[:time_item] + b"I" + data[time_item + 1:]
    order = next(k for k, p in enumerate(COMPONENTS["Idob"].parameters) if p.name == "order")
    order_item = _item_offset(data, guid, native_state.HEADER_ITEMS + n_inputs + order)
    huge_order = data[:order_item + 1] + struct.pack("<q", 2**31 - 1) + data[order_item + 9:]
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0x40
    return [(data[:-20], "its header announces"), (data[:30], "its header announces more"),
            (bytes(flipped), "checksum does not match"),
            (_checksummed(nan), "state time must be finite, got nan"),
            (_checksummed(wrong_tag), "state time must be a number"),
            (_checksummed(huge_order), "order must be in [0, 8], got 2147483647"),
            (_checksummed(data[:-8] + b"\0" * 9 + data[-8:]), "its header announces"),
            (b"IDOBFUZZ" + data[8:16] + struct.pack("<Q", 4) + b"{00}" + data[-40:],
             "saved by another FMU or build")]


def test_corrupted_states_are_refused_by_name_and_change_nothing(open_native):
    o = open_native("Idob")
    o.start(0.0)
    for k in range(30):
        o.set(u0=0.01 * k, y=0.02 * k)
        o.fmu.doStep(0.1 * k, 0.1)
    before = o.get("u", "d_hat")
    state = o.fmu.getFMUstate()
    data = bytes(o.fmu.serializeFMUstate(state))
    guid = o.model_description.guid
    for broken, message in _broken_states(o, data, guid):
        try:
            handle = o.fmu.deSerializeFMUstate(broken)
            status = status_of(o.fmu.setFMUstate, handle)
        except Exception:   # noqa: BLE001 - FMPy raises FMICallException: refused at parse
            status = fmi2Error
        assert status == fmi2Error, message
        assert any(message in t for t in o.texts(fmi2Error)), (message, o.texts()[-1:])
        assert o.get("u", "d_hat") == before
    other = open_native("FuzzyPrefilter")          # a state of another FMU
    assert status_of(other.fmu.deSerializeFMUstate, data) == fmi2Error
    assert any("saved by another FMU" in t for t in other.texts(fmi2Error))
    o.fmu.doStep(3.0, 0.1)                          # still usable, at its own time
    o.fmu.setFMUstate(state)
    assert o.get("u", "d_hat") == before


# -- errors and the host contract -------------------------------------------------------------
@pytest.mark.parametrize("name, prepare, call, message", ERROR_CASES,
                         ids=[f"{c[0]}-{c[3][:40]}" for c in ERROR_CASES])
def test_errors_are_the_python_fmus_errors(open_native, name, prepare, call, message):
    o = open_native(name)
    prepare(o)
    assert status_of(call, o) == fmi2Error
    assert any(message in text for text in o.texts()), o.texts()
    value = o.fmu.getReal([o.vr[COMPONENTS[name].parameters[0].name]])
    assert len(value) == 1 and math.isfinite(value[0])


def test_refused_steps_leave_the_state_as_it_was(open_native):
    for model, setup, good in (("GrindingCircuit", {"u1": 2.0}, ("y1", "y2")),
                               ("Idob", {"u0": 0.3, "y": -0.2}, ("u", "d_hat"))):
        refused, clean = open_native(model, "a"), open_native(model, "b")
        for o in (refused, clean):
            o.start(0.0)
            for k in range(10):
                o.set(**{n: 0.1 * k * (j + 1) for j, n in enumerate(setup)})
                o.fmu.doStep(0.5 * k, 0.5)
            o.set(**setup)
        assert status_of(refused.fmu.doStep, 5.0, 1e308) == fmi2Error
        assert any("is refused" in t for t in refused.texts(fmi2Error))
        for o in (refused, clean):
            o.fmu.doStep(5.0, 20.0)
        assert refused.get(*good) == clean.get(*good)


@pytest.mark.parametrize("model, parameters, named", [
    ("GrindingCircuit", {"g11_T2": 5e-324}, "g11_T2 = 5e-324"),
    ("GrindingCircuit", {"g22_T1": 1e-300, "g22_T2": 1e-300}, "g22_T1 = 1e-300"),
    ("Idob", {"alpha": 5e-324}, "alpha = 5e-324"),
    ("Idob", {"order": 9}, "order must be in [0, 8]"),
    ("Excitation", {"r1_step_amplitude": 1e308, "r1_sine_amplitude": 1e308}, "r1"),
])
def test_degenerate_parameters_are_refused_by_name(open_native, model, parameters, named):
    o = open_native(model)
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()
    statuses = [status_of(lambda: o.set(**{n: v})) for n, v in parameters.items()]
    if fmi2Error not in statuses:
        assert status_of(o.fmu.exitInitializationMode) == fmi2Error
    assert any(named in t for t in o.texts(fmi2Error)), o.texts()


@pytest.mark.parametrize("model, inputs, named", [
    ("GrindingCircuit", {"d_out1": 1e308, "n1": 1e308}, "n1 = 1e+308"),
    ("Idob", {"u0": 0.0, "y": 1.7e308}, "y = 1.7e+308"),
])
def test_inputs_that_overflow_an_output_are_refused(open_native, model, inputs, named):
    o = open_native(model)
    o.start(0.0)
    outputs = [p.variable.name for p in o.model_description.outputs]
    before = o.get(*outputs)
    assert status_of(lambda: o.fmu.setReal([o.vr[n] for n in inputs], list(inputs.values()))) \
        == fmi2Error
    assert any(named in t and "non-finite" in t for t in o.texts(fmi2Error))
    assert o.get(*outputs) == before and o.get(*inputs) == [0.0] * len(inputs)


def test_communication_points_and_the_stop_time(open_native):
    o = open_native("FuzzyPrefilter")
    o.fmu.setupExperiment(startTime=1000.0, stopTime=1000.1)
    o.fmu.enterInitializationMode()
    o.fmu.exitInitializationMode()
    # the tolerance is 1e-9*max(1, |t|), whatever the step: never scaled by h
    assert status_of(o.fmu.doStep, 1000.0 + 2e-6, 1e-6) == fmi2Error
    assert status_of(o.fmu.doStep, 1000.0 - 2e-6, 1e9) == fmi2Error
    assert status_of(o.fmu.doStep, 1000.0 + 5e-7, 1e-6) == fmi2OK
    t = 1000.0 + 1e-6
    for k in range(10):
        assert status_of(o.fmu.doStep, t, 0.01) == fmi2OK       # ends near 1000.1: accepted
        t = 1000.0 + 1e-6 + (k + 1) * 0.01
    assert status_of(o.fmu.doStep, t, 0.01) == fmi2Error
    assert any("after the stop time 1000.1" in m for m in o.texts(fmi2Error))


def test_a_huge_order_is_refused_at_once(open_native):
    o = open_native("Idob")
    o.fmu.setupExperiment(startTime=0.0)
    o.fmu.enterInitializationMode()
    start = time.monotonic()
    assert status_of(lambda: o.set(order=2**31 - 1)) == fmi2Error
    assert status_of(o.fmu.exitInitializationMode) == fmi2OK
    assert time.monotonic() - start < 0.5
    assert any("order must be in [0, 8], got 2147483647" in t for t in o.texts(fmi2Error))


def test_wrong_guid_is_refused(native):
    from fmpy.fmi1 import FMICallException

    from components.cosim.session import FmuSession
    fmu, unzipdir = native["Idob"]
    wrong = "{00000000-0000-0000-0000-000000000000}"
    session = FmuSession(unzipdir, read_model_description(str(fmu)), "wrong", guid=wrong,
                         instantiate=False)
    with pytest.raises(FMICallException):
        session.instantiate()
    assert any("wrong GUID" in m and wrong in m and session.model_description.guid in m
               for m in session.texts(fmi2Error)), session.texts()


def test_fmpy_simulates_every_native_fmu(native):
    import fmpy
    for name in NATIVE:
        result = fmpy.simulate_fmu(str(native[name][1]), stop_time=5.0, output_interval=0.5)
        assert len(result) == 11 and all(np.all(np.isfinite(result[n])) for n in
                                         result.dtype.names)


def test_calls_never_hang(open_native):
    """A step of 1e9 s with a delayed switch per 1e-3 s of input history stays fast."""
    def expire(signum, frame):
        raise TimeoutError("a call took longer than 5 s")
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, 5.0)
    try:
        o = open_native("GrindingCircuit")
        o.start(0.0)
        for k in range(2000):
            o.set(u1=float(k % 7), u2=float(k % 5))
            o.fmu.doStep(k * 1e-3, 1e-3)
        o.fmu.doStep(2.0, 1e9)
        assert all(np.isfinite(o.get("y1", "y2")))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def test_serialized_state_is_documented_bytes(open_native):
    o = open_native("Excitation")
    o.start(0.0)
    data = bytes(o.fmu.serializeFMUstate(o.fmu.getFMUstate()))
    guid = o.model_description.guid.encode()
    assert data[:8] == b"IDOBFUZZ" and struct.unpack("<QQ", data[8:24]) == (2, len(guid))
    assert data[24:24 + len(guid)] == guid and _checksummed(data) == data


@pytest.mark.slow
@pytest.mark.parametrize("name", ["step_output_disturbance", "sinusoidal_input_disturbance",
                                  "setpoint_tracking", "measurement_noise"])
def test_every_scenario_on_the_native_set_equals_the_python_set(fmu_dir, native_dir, tmp_path,
                                                                name):
    """The scenarios of run_all (first 150 s) on both FMU sets: every recorded signal."""
    import importlib

    from components.results import read_csv
    from scenarios.api import run_scenario
    for fmu_set, folder in (("python", fmu_dir), ("native", native_dir)):
        scenario = importlib.import_module(f"scenarios.paper.{name}").build()
        scenario.plot = None      # the CSVs are compared, not the figures
        run_scenario(scenario, tmp_path / fmu_set, folder, stop_time=150.0, verbose=False)
    worst, noise_equal = 0.0, True
    for csv in sorted((tmp_path / "python" / name).glob("*.csv")):
        a, b = read_csv(csv), read_csv(tmp_path / "native" / name / csv.name)
        assert a.dtype.names == b.dtype.names and len(a) == len(b) == 1501
        worst = max(worst, *(float(np.max(np.abs(a[n] - b[n]))) for n in a.dtype.names))
        noise_equal &= all(np.array_equal(a[n], b[n]) for n in ("excitation.n1", "excitation.n2"))
    print(f"{name}: max |native - python| = {worst:.3g}; noise bit for bit: {noise_equal}")
    assert worst <= 1e-10
    assert noise_equal        # glibc's log, sqrt and cos: the same bits in C and Python
