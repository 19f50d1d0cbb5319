"""Tests of the native FMI 2.0 binaries (components/fmu/bridge/: loader and bridge).

Every test builds a toy FMU with pythonfmu, replaces pythonfmu's binary by the
loader and the bridge (``components.fmu.native.install_bridge``) and drives it
with FMPy (a Python host; tests/test_c_host.py drives the real FMUs from C).
pythonfmu runs every slave in the one interpreter, so each test uses its own
slave module name (two FMUs whose modules share a name would collide in
``sys.modules``).
"""

from __future__ import annotations

import ctypes
import itertools
import re
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    fmi2Discard,
    fmi2Error,
    fmi2FMUstate,
    fmi2LastSuccessfulTime,
    fmi2OK,
    fmi2Real,
    fmi2Terminated,
    fmi2True,
    fmi2ValueReference,
    fmi2Warning,
)
from pythonfmu import FmuBuilder  # noqa: E402

from components.fmu import python_runtime  # noqa: E402
from components.cosim.session import FmuSession  # noqa: E402
from components.fmu.native import bridge_file_name, compile_bridge, install_bridge  # noqa: E402
from fmi_helpers import Opened, make_callbacks, status_of  # noqa: E402,F401

# value references of the toy (registration order)
VR_X, VR_Y, VR_N, VR_FLAG, VR_LABEL = range(5)

TOY_SOURCE = '''
from pathlib import Path

from pythonfmu import (Boolean, Fmi2Causality, Fmi2Slave,
                       Fmi2Variability, Integer, Real, String)
from pythonfmu.enums import Fmi2Status


class BadStep(Exception):
    """Raised for an over-long step; the bridge must report fmi2Discard."""
    fmi2_status = 2


class Toy(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.instance_name == "boom":
            raise RuntimeError("constructor refuses instance name boom")
        # project file shipped in resources/: proves the resource path is right
        self.gain = float((Path(self.resources) / "gain.txt").read_text())
        self.x = 0.0
        self.y = 0.0
        self.n = 1
        self.flag = False
        self.label = "hello"
        self._counter = 0  # internal state, not an FMI variable
        self.register_variable(Real("x", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Integer("n", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete))
        self.register_variable(String("label", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.tunable))
        self.log(f"constructed with logging_on={kwargs.get('logging_on')}")

    def set_real(self, vrs, values):
        for vr, value in zip(vrs, values):
            if vr == 0 and value < 0:
                raise ValueError(f"x must be non-negative, got {value}")
        super().set_real(vrs, values)

    def exit_initialization_mode(self):
        if self.n < 0:
            raise RuntimeError("n must not be negative")

    def do_step(self, current_time, step_size):
        if step_size > 10:
            raise BadStep("step size too large")
        if self.x > 100:
            return False
        self._counter += 1
        self.y = self.gain * self.x + self._counter
        self.log(f"step number {self._counter} done")
        if self.flag:
            self.log("flag is raised", Fmi2Status.warning)
        return True

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_counter"] = self._counter
        return state
'''

_module_ids = itertools.count()


@pytest.fixture(scope="session")
def bridge_library(tmp_path_factory):
    """The bridge, compiled once for the session."""
    return compile_bridge(tmp_path_factory.mktemp("bridge") / "bridge.so")


def build_toy(tmp_path: Path, bridge: Path, source: str = TOY_SOURCE) -> Path:
    """Build the toy FMU with a module name unique to this test, install the bridge."""
    module = f"toy_slave_{next(_module_ids)}_{tmp_path.name}".replace("-", "_")
    src = tmp_path / "src"
    src.mkdir()
    script = src / f"{module}.py"
    script.write_text(source)
    gain = src / "gain.txt"
    gain.write_text("2.0")
    fmu = FmuBuilder.build_FMU(
        script,
        dest=tmp_path / "out",
        project_files=[gain],
        canGetAndSetFMUstate=True,
        canSerializeFMUstate=True,
    )
    # pythonfmu imported the script while building: forget it so the bridge
    # really imports the copy in the FMU's resources
    sys.modules.pop(module, None)
    while str(src) in sys.path:
        sys.path.remove(str(src))
    install_bridge(Path(fmu), bridge_library=bridge)
    return Path(fmu)


@pytest.fixture
def toy(tmp_path, bridge_library):
    """(fmu path, extracted directory) of a freshly built toy FMU.

    The directory name has a space and a '%', so the resource URI that FMPy
    passes is percent-encoded (``un%20zip%20100%25``) and the toy's
    constructor (which reads resources/gain.txt) fails unless the bridge
    decodes it.
    """
    fmu = build_toy(tmp_path, bridge_library)
    return fmu, Path(extract(str(fmu), unzipdir=str(tmp_path / "un zip 100%")))


@pytest.fixture
def opened(toy):
    o = Opened(*toy)
    yield o
    o.close()


# --------------------------------------------------------------------------


def _symbols(library: Path, which: str) -> set[str]:
    nm = subprocess.run(["nm", "-D", which, str(library)], capture_output=True, text=True,
                        check=True).stdout
    return {line.split()[-1].split("@")[0] for line in nm.splitlines() if line.strip()}


def test_install_bridge_ships_loader_bridge_and_runtime(tmp_path, bridge_library):
    fmu = build_toy(tmp_path, bridge_library)
    install_bridge(fmu, bridge_library=bridge_library)  # a second install replaces, not adds
    md = read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        assert len(names) == len(set(names))
        assert [n for n in names if n.startswith("binaries/linux64/")] == [
            "binaries/linux64/Toy.so", f"binaries/linux64/{bridge_file_name()}"]
        assert z.read(f"binaries/linux64/{bridge_file_name()}") == bridge_library.read_bytes()
        assert z.read("resources/slaveclass.txt") == b"Toy"
        assert z.read("resources/slavemodule.txt").decode().startswith("toy_slave_")
        assert z.read("resources/guid.txt").decode() == md.guid
        recorded = python_runtime.parse_config(z.read("resources/python.cfg").decode())
        assert recorded == python_runtime.runtime_config()
        assert z.read("resources/write_python_cfg.py") == Path(python_runtime.__file__).read_bytes()
        assert "binaries/win64/Toy.dll" in names
        assert "resources/gain.txt" in names
        loader = tmp_path / "Toy.so"
        loader.write_bytes(z.read("binaries/linux64/Toy.so"))
    assert Path(recorded["libpython"]).is_file()
    assert recorded["version"] == f"{sys.version_info.major}.{sys.version_info.minor}"
    # the loader has no Python symbol at all and exports the FMI functions and the
    # work counter only
    undefined = _symbols(loader, "--undefined-only")
    assert undefined and not [s for s in undefined if s.startswith(("Py", "_Py"))]
    exported = _symbols(loader, "--defined-only")
    assert exported == _symbols(bridge_library, "--defined-only")
    assert all(name.startswith("fmi2") for name in exported - {"idobfuzzy_work"})
    assert "idobfuzzy_work" in exported
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetStringStatus"} <= exported


def test_set_real_exception_gives_error_and_instance_survives(opened):
    fmu = opened.fmu
    opened.start()
    assert status_of(fmu.setReal, [VR_X], [-1.0]) == fmi2Error
    assert any(s == fmi2Error and c == "logStatusError" and "x must be non-negative, got -1.0" in m
               for s, c, m in opened.messages)
    # the instance is still alive and usable
    fmu.setReal([VR_X], [3.0])
    assert fmu.getReal([VR_X]) == [3.0]
    fmu.doStep(0.0, 1.0)
    assert fmu.getReal([VR_Y]) == [2.0 * 3.0 + 1]


def test_exit_initialization_exception_gives_error(opened):
    fmu = opened.fmu
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setInteger([VR_N], [-5])
    assert status_of(fmu.exitInitializationMode) == fmi2Error
    assert "n must not be negative" in opened.texts(fmi2Error)
    fmu.setInteger([VR_N], [5])
    assert status_of(fmu.exitInitializationMode) == fmi2OK


def test_do_step_false_gives_discard(opened):
    fmu = opened.fmu
    opened.start()
    fmu.doStep(0.0, 0.5)
    fmu.setReal([VR_X], [1000.0])
    assert status_of(fmu.fmi2DoStep, fmu.component, 0.5, 0.5, fmi2True) == fmi2Discard
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.5
    assert fmu.getBooleanStatus(fmi2Terminated) is True
    fmu.setReal([VR_X], [1.0])
    assert status_of(fmu.fmi2DoStep, fmu.component, 0.5, 0.5, fmi2True) == fmi2OK
    assert fmu.getRealStatus(fmi2LastSuccessfulTime) == 1.0


def test_exception_with_fmi2_status_discard(opened):
    fmu = opened.fmu
    opened.start()
    assert status_of(fmu.fmi2DoStep, fmu.component, 0.0, 50.0, fmi2True) == fmi2Discard
    assert any(s == fmi2Discard and c == "logStatusDiscard" and m == "step size too large"
               for s, c, m in opened.messages)
    assert status_of(fmu.fmi2DoStep, fmu.component, 0.0, 1.0, fmi2True) == fmi2OK


def test_get_set_round_trip_all_types(opened):
    fmu = opened.fmu
    opened.start()
    assert fmu.getReal([VR_X, VR_Y]) == [0.0, 0.0]
    assert fmu.getInteger([VR_N]) == [1]
    assert fmu.getBoolean([VR_FLAG]) == [0]
    assert fmu.getString([VR_LABEL]) == [b"hello"]
    fmu.setReal([VR_Y, VR_X], [-7.25, 1.5])
    fmu.setInteger([VR_N], [-123456])
    fmu.setBoolean([VR_FLAG], [True])
    fmu.setString([VR_LABEL], ["grüße 100% ok"])
    assert fmu.getReal([VR_X, VR_Y]) == [1.5, -7.25]
    assert fmu.getInteger([VR_N]) == [-123456]
    assert fmu.getBoolean([VR_FLAG]) == [1]
    assert fmu.getString([VR_LABEL, VR_LABEL]) == ["grüße 100% ok".encode()] * 2
    # a type mismatch is an error, not a crash
    assert status_of(fmu.fmi2GetInteger, fmu.component,
                     (fmi2ValueReference * 1)(VR_X), 1, (ctypes.c_int * 1)()) == fmi2Error
    assert any("not of type Integer" in m for m in opened.texts(fmi2Error))


def test_fmu_state_round_trip_restores_python_state(opened):
    fmu = opened.fmu
    opened.start()
    fmu.setReal([VR_X], [1.0])
    for i in range(3):
        fmu.doStep(float(i), 1.0)
    assert fmu.getReal([VR_Y]) == [2.0 + 3]  # internal counter is 3
    state = fmu.getFMUstate()
    serialized = fmu.serializeFMUstate(state)
    fmu.setReal([VR_X], [10.0])
    fmu.doStep(3.0, 1.0)
    fmu.doStep(4.0, 1.0)  # counter 5
    fmu.setFMUstate(state)
    assert fmu.getReal([VR_X]) == [1.0]
    fmu.doStep(3.0, 1.0)
    assert fmu.getReal([VR_Y]) == [2.0 + 4]  # counter restored to 3, then +1

    fmu.doStep(4.0, 1.0)
    restored = fmu.deSerializeFMUstate(serialized)
    fmu.setFMUstate(restored)
    fmu.doStep(3.0, 1.0)
    assert fmu.getReal([VR_Y]) == [2.0 + 4]
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    assert not state and not restored  # *state set to NULL
    # a freed state is rejected, not dereferenced
    assert status_of(fmu.fmi2SetFMUstate, fmu.component, fmi2FMUstate(12345)) == fmi2Error


def test_reset_gives_fresh_instance(opened):
    fmu = opened.fmu
    opened.start()
    fmu.setReal([VR_X], [4.0])
    fmu.setString([VR_LABEL], ["changed"])
    fmu.doStep(0.0, 1.0)
    fmu.doStep(1.0, 1.0)
    fmu.reset()
    assert fmu.getReal([VR_X, VR_Y]) == [0.0, 0.0]
    assert fmu.getString([VR_LABEL]) == [b"hello"]
    opened.start()
    fmu.setReal([VR_X], [1.0])
    fmu.doStep(0.0, 1.0)
    assert fmu.getReal([VR_Y]) == [2.0 + 1]  # counter starts again at 0


def test_two_instances_are_independent(toy):
    a = Opened(*toy, name="a")
    b = Opened(*toy, name="b")
    try:
        a.start()
        b.start()
        a.fmu.setReal([VR_X], [1.0])
        b.fmu.setReal([VR_X], [5.0])
        for t in range(3):
            a.fmu.doStep(float(t), 1.0)
        b.fmu.doStep(0.0, 1.0)
        assert a.fmu.getReal([VR_X, VR_Y]) == [1.0, 2.0 + 3]
        assert b.fmu.getReal([VR_X, VR_Y]) == [5.0, 10.0 + 1]
        assert status_of(b.fmu.setReal, [VR_X], [-1.0]) == fmi2Error
        assert a.fmu.getReal([VR_X]) == [1.0]
        assert a.texts(fmi2Error) == [] and b.texts(fmi2Error)
    finally:
        a.close()
        b.close()


def test_logging_ok_messages_follow_logging_flag(toy):
    off = Opened(*toy, name="off", logging_on=False)
    on = Opened(*toy, name="on", logging_on=True)
    try:
        for o in (off, on):
            o.start()
            o.fmu.doStep(0.0, 1.0)
        assert "step number 1 done" not in off.texts()
        assert "step number 1 done" in on.texts(fmi2OK)
        # logging_on is passed to a constructor accepting **kwargs
        assert "constructed with logging_on=True" in on.texts(fmi2OK)
        # warnings are forwarded even with logging off
        off.fmu.setBoolean([VR_FLAG], [True])
        off.fmu.doStep(1.0, 1.0)
        assert ("flag is raised" in off.texts(fmi2Warning)
                and "step number 2 done" not in off.texts())
        # switching logging on later works, and off again
        off.fmu.setDebugLogging(True, [])
        off.fmu.doStep(2.0, 1.0)
        assert "step number 3 done" in off.texts(fmi2OK)
        off.fmu.setDebugLogging(False, [])
        off.fmu.doStep(3.0, 1.0)
        assert "step number 4 done" not in off.texts()
    finally:
        off.close()
        on.close()


def test_unsupported_calls_and_status_inquiries(toy):
    o = Opened(*toy, name="ok")
    try:
        fmu = o.fmu
        assert status_of(fmu.fmi2CancelStep, fmu.component) == fmi2Error
        assert any("fmi2CancelStep is not supported" in m for m in o.texts(fmi2Error))
        assert status_of(fmu.fmi2GetStatus, fmu.component, 0, ctypes.byref(ctypes.c_int())) \
            == fmi2Discard
        assert status_of(fmu.fmi2GetRealStatus, fmu.component, fmi2LastSuccessfulTime,
                         ctypes.byref(fmi2Real())) == fmi2OK
    finally:
        o.close()


def test_instantiate_failure_is_logged(tmp_path, bridge_library):
    fmu = build_toy(tmp_path, bridge_library)
    unzipdir = Path(extract(str(fmu), unzipdir=str(tmp_path / "x")))
    session = FmuSession(unzipdir, name="boom", instantiate=False)
    with pytest.raises(FMICallException):
        session.instantiate()
    assert any(s == fmi2Error and "constructor refuses instance name boom" in m
               for s, _, m in session.messages)
    session.fmu.freeLibrary()


STRICT_SOURCE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, String


class Strict(Fmi2Slave):
    """No **kwargs; modelName differs from the class name."""

    def __init__(self, instance_name, resources=None, visible=False):
        super().__init__(instance_name=instance_name, resources=resources, visible=visible)
        self.modelName = "Renamed"
        self.received = f"{instance_name}|{visible!r}"
        self.register_variable(String("received", causality=Fmi2Causality.output,
                                      variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        return True
'''


def test_class_fallback_and_constructor_without_kwargs(tmp_path, bridge_library):
    fmu = build_toy(tmp_path, bridge_library, STRICT_SOURCE)
    with zipfile.ZipFile(fmu) as z:
        assert z.read("resources/slaveclass.txt") == b"Renamed"  # = modelIdentifier
    o = Opened(fmu, Path(extract(str(fmu), unzipdir=str(tmp_path / "u"))), name="strict")
    try:
        # slaveclass.txt names no class: the module's only Fmi2Slave subclass is used
        assert any("using its only Fmi2Slave subclass" in m for m in o.texts(fmi2Warning))
        # no logging_on keyword for a constructor without **kwargs
        assert o.fmu.getString([0]) == [b"strict|False"]
        o.start()
        o.fmu.doStep(0.0, 1.0)
    finally:
        o.close()


FREE_AFTER_ERROR_SCRIPT = textwrap.dedent('''
    import sys
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2True
    from components.cosim.session import FmuSession

    unzipdir, guid, identifier = sys.argv[1:4]
    session = FmuSession(unzipdir, guid=guid)
    fmu = session.fmu

    def status(call, *args):
        try:
            call(*args)
            return 0
        except FMICallException as exc:
            return exc.status

    errors = [status(fmu.setReal, [0], [-1.0]),
              status(fmu.fmi2DoStep, fmu.component, 0.0, 50.0, fmi2True),
              status(fmu.setReal, [0], [-2.0])]
    stale = fmu.component
    fmu.fmi2FreeInstance(stale)          # free after errors
    # calls with a freed or NULL component are rejected, not crashed
    errors.append(status(fmu.fmi2DoStep, stale, 0.0, 1.0, fmi2True))
    errors.append(status(fmu.fmi2Reset, None))
    fmu.fmi2FreeInstance(stale)          # double free is harmless
    fmu.fmi2FreeInstance(None)
    fmu.freeLibrary()
    print("ERRORS", errors, flush=True)
    print(chr(10).join(m for _, _, m in session.messages))
''')


def test_free_after_error_does_not_crash(toy, tmp_path):
    fmu_path, unzipdir = toy
    md = read_model_description(str(fmu_path))
    script = tmp_path / "free_after_error.py"
    script.write_text(FREE_AFTER_ERROR_SCRIPT)
    proc = subprocess.run(
        [sys.executable, str(script), str(unzipdir), md.guid, md.coSimulation.modelIdentifier],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    match = re.search(r"ERRORS \[(.*)\]", proc.stdout)
    assert match, proc.stdout + proc.stderr
    assert [int(v) for v in match.group(1).split(",")] == [
        fmi2Error, fmi2Discard, fmi2Error, fmi2Error, fmi2Error]
    assert "x must be non-negative" in proc.stdout  # the session's log, printed
    # the calls with the freed handle were logged through its logger, NULL too
    assert proc.stdout.count("was already freed by fmi2FreeInstance") == 2, proc.stdout


def test_compile_bridge_reports_compiler_errors(tmp_path, monkeypatch):
    import components.fmu.native as native

    broken = tmp_path / "broken.c"
    broken.write_text("this is not C\n")
    monkeypatch.setattr(native, "BRIDGE_SOURCE", broken)
    with pytest.raises(RuntimeError, match="error"):
        compile_bridge(tmp_path / "out.so")
    assert not (tmp_path / "out.so").exists()


def test_wrong_guid_is_refused(toy):
    fmu_path, unzipdir = toy
    md = read_model_description(str(fmu_path))
    session = FmuSession(unzipdir, md, "g", guid="{not-the-guid}", instantiate=False)
    with pytest.raises(FMICallException):
        session.instantiate()
    assert any(s == fmi2Error and "{not-the-guid}" in m and md.guid in m
               for s, _, m in session.messages)
    session.fmu.freeLibrary()


def test_instances_survive_reloading_the_binary(toy):
    """Like ecos: instance A lives on while the library is closed and opened again."""
    fmu_path, unzipdir = toy
    a = Opened(fmu_path, unzipdir, name="a")
    a.start()
    a.fmu.setReal([VR_X], [1.0])
    a.fmu.doStep(0.0, 1.0)
    component = a.fmu.component
    a.fmu.freeLibrary()                  # dlclose while instance a lives
    b = Opened(fmu_path, unzipdir, name="b")  # dlopen again
    try:
        fmu = b.fmu
        assert status_of(fmu.fmi2DoStep, component, 1.0, 1.0, fmi2True) == fmi2OK
        values = (fmi2Real * 2)()
        assert status_of(fmu.fmi2GetReal, component, (fmi2ValueReference * 2)(VR_X, VR_Y), 2,
                         values) == fmi2OK
        assert list(values) == [1.0, 2.0 + 2]  # a's counter went on: 2 steps
        b.start()
        fmu.doStep(0.0, 1.0)
        assert fmu.getReal([VR_Y]) == [0.0 + 1]
        fmu.fmi2FreeInstance(component)
        assert status_of(fmu.fmi2DoStep, component, 2.0, 1.0, fmi2True) == fmi2Error
        assert any("instance 'a'" in m and "already freed" in m for m in a.texts(fmi2Error))
    finally:
        b.close()


INTERRUPT_SOURCE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Stopper(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time >= 2.0:
            raise SystemExit(7)
        if current_time >= 1.0:
            raise KeyboardInterrupt("stop requested in do_step")
        self.x += 1.0
        return True
'''

INTERRUPT_SCRIPT = textwrap.dedent('''
    import sys, threading, traceback
    sys.path.insert(0, sys.argv[4])
    from fmi_helpers import status_of
    from fmpy.fmi2 import fmi2True
    from components.cosim.session import FmuSession

    unzipdir, guid, identifier = sys.argv[1:4]
    session = FmuSession(unzipdir, guid=guid)
    fmu = session.fmu
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1.0)
    try:
        fmu.doStep(1.0, 1.0)
        print("NOT RAISED")
    except KeyboardInterrupt as exc:
        frames = [f.name for f in traceback.extract_tb(exc.__traceback__)]
        print("CAUGHT KeyboardInterrupt:", exc, "| slave frame:", "do_step" in frames)
    print("LOG", session.messages[-1][0], session.messages[-1][2])
    # from a worker thread the status comes back, the exception appears in the main thread
    result = []
    raw_do_step = fmu.dll.fmi2DoStep     # the ctypes function: returns the status
    worker = threading.Thread(
        target=lambda: result.append(raw_do_step(fmu.component, 1.0, 1.0, fmi2True)))
    try:
        worker.start()
        worker.join()
        sum(range(1000))
        print("NOT RAISED IN MAIN THREAD")
    except KeyboardInterrupt:
        print("CAUGHT in the main thread")
    worker.join()
    print("WORKER STATUS", result)
    try:
        fmu.doStep(2.0, 1.0)
    except SystemExit as exc:
        print("CAUGHT SystemExit", exc.code)
    print("X", fmu.getReal([0]), status_of(fmu.doStep, 0.5, 0.5))
    fmu.terminate()
    fmu.freeInstance()
    print("END")
''')


def test_keyboard_interrupt_in_the_slave_is_raised_again_in_the_host(tmp_path, bridge_library):
    fmu_path = build_toy(tmp_path, bridge_library, INTERRUPT_SOURCE)
    unzipdir = extract(str(fmu_path), unzipdir=str(tmp_path / "u"))
    md = read_model_description(str(fmu_path))
    script = tmp_path / "interrupt_host.py"
    script.write_text(INTERRUPT_SCRIPT)
    proc = subprocess.run(
        [sys.executable, str(script), unzipdir, md.guid, md.coSimulation.modelIdentifier,
         str(Path(__file__).parent)], capture_output=True, text=True, timeout=60)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    assert "CAUGHT KeyboardInterrupt: stop requested in do_step | slave frame: True" in out, out
    assert (f"LOG {fmi2Error} do_step was interrupted (KeyboardInterrupt: stop requested in "
            "do_step); the call is refused and the exception is raised again") in out, out
    assert "CAUGHT in the main thread" in out and f"WORKER STATUS [{fmi2Error}]" in out, out
    assert "CAUGHT SystemExit 7" in out, out
    assert f"X [1.0] {fmi2OK}" in out and out.rstrip().endswith("END"), out
