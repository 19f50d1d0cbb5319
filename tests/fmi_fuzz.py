"""Seeded random FMI 2.0 and 3.0 CS call sequences against one of the project's FMUs (issue 9).

The standard comes from the unzipped modelDescription (``fmiVersion``): FMI 2.0
(the Python and the native FMUs) or FMI 3.0 Co-Simulation (their FMI 3 editions,
``fmi3/``; :class:`Run3`, its call table in tests/fmi3_fuzz_calls.py). Sequence
``i`` of model ``m`` (20-60 calls) comes from
``numpy.random.default_rng([seed, MODELS.index(m), i])`` and mixes valid and
invalid calls. A fork server (a worker process without threads) loads the FMU
library once and forks one child per batch of sequences (its share of them, up
to :data:`BATCH`; a failure after the first of a batch is checked again alone,
and the batch goes on in a new child); each sequence runs two instances
A and B: every call goes to A, and to B only if A accepted it (OK or
Warning). It checks, after DESIGN sections 2, 11 and 14:

- no crash (signal or abnormal exit) and no hang (a call with no answer after
  ``timeout`` seconds, 60 by default: generous, so that the verdict never
  depends on the speed or the load of the machine);
- no call spends more work than the bound of its FMU
  (:func:`components.runtime.work.call_bound`), read from the binary's
  ``idobfuzzy_work`` before and after every call: a count, not a clock; the
  slowest call and the most work of one call are reported;
- no call returns Fatal, no call the validity model knows to be invalid
  returns OK (wrong state for the call, non-finite Real, unknown or
  wrongly typed value reference, setting an output or a fixed parameter after
  initialisation, h <= 0 or non-finite, a communication point off the FMU's
  time by more than 1e-9*max(1, |time|), a step past a defined stopTime, an
  Integer parameter outside its bounds, a NULL or corrupted FMU state), and
  Reals read with OK are finite;
- a refused call changes nothing: after every call the outputs and
  fmi2LastSuccessfulTime (FMI 3: the independent variable) of A and B, and
  after every refused call (and every 8th call) also all variables and the
  serialized states, are equal bit for bit (A's FMU state handles map to B's).

What differs for FMI 3.0 CS (instances made by fmi3InstantiateCoSimulation with
eventModeUsed and earlyReturnAllowed false, no required intermediate variables
and a logger): the set-up (tolerance, start and stop time) is an argument of
fmi3EnterInitializationMode; fmi3Terminate is invalid outside Step Mode;
getters and setters of Float64, Int32 and Boolean take ``nValues``, and a wrong
one is invalid, as is setting the independent variable; every function of the
API that an FMU without Event Mode, clocks, intervals, intermediate update,
structural parameters, derivatives, Model Exchange and Scheduled Execution must
refuse (fmi3EnterEventMode, fmi3UpdateDiscreteStates, fmi3EnterStepMode,
fmi3Get/SetClock, fmi3GetOutputDerivatives, ...), every getter and setter of a
type without variables (Float32, Int8, ..., String, Binary) with value
references, and the instantiations with eventModeUsed, a wrong or NULL
instantiationToken, of Model Exchange and of Scheduled Execution are called and
must be refused (a plain one, or one with earlyReturnAllowed, must not); an
empty getter or setter is valid where its type's would be (a setter after
fmi3Terminate is not). After a successful fmi3DoStep its eventHandlingNeeded,
terminateSimulation and earlyReturn are false and lastSuccessfulTime is t + h,
the FMU's time after the call, and the independent variable read after any
call is the model's time (unless a state was perturbed); a restored state keeps
the instance's own stop time (DESIGN 14; FMI 2 leaves the stop time open after
a restore). There is no fmi2LastSuccessfulTime to compare: the outputs, all
variables and the serialized states are.

A deserialized state is corrupted at times: truncated, a byte changed, or (JSON
states) an entry dropped, mistyped or made non-finite; a native (binary) state
also gets structure-aware corruptions with its checksum repaired (an item's value
or tag, a count and its entries, an item dropped or repeated, a header length:
tests/native_state.py), and the summary counts the corrupted native states that
got past the checksum to the item parser (``parsed``). With ``IDOBFUZZY_SANITIZED``
set (a sanitized FMU, the sanitizer runtime preloaded), the children end through
the C library's ``exit`` instead of ``os._exit``, so that LeakSanitizer checks
them, and a child's non-zero exit status after its sequences ended (a leak or a
sanitizer report, in the worker's stderr) fails the last sequence it ran.

Where the model cannot know (a parameter value that may realise into
something invalid, a perturbed state, a finite write to a feedthrough input
once an earlier value or a parameter is extreme; FMI 3: a deserialization of a
state saved with such values, as its restore), either answer is accepted. A
failure carries seed, model, index and the concrete call list, shrunk to a
minimal list that fails the same way. Usage (``--fmus`` is a folder of
``<model>.fmu``, e.g. ``fmus/native`` or a build's ``fmi3/``; ``--dir`` an unzipped FMU)::

    python tests/fmi_fuzz.py --model Idob --sequences 5000 --seed 1 [--fmus DIR | --dir DIR] [--jobs 2]
    python tests/fmi_fuzz.py --model Idob --seed 1 --replay 17     # one sequence, call by call
    python tests/fmi_fuzz.py --model Idob --ops calls.json          # a call list (a failure's)
"""

import os

if __name__ == "__main__":  # before numpy: a fork server must not start BLAS threads
    os.environ.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")

import argparse
import bisect
import copy
import functools
import gc
import json
import math
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
import ctypes
from ctypes import (byref, c_bool, c_double, c_int, c_int32, c_size_t, c_uint, c_ulonglong,
                    c_void_p, create_string_buffer)
from pathlib import Path

import numpy as np
from numpy.random import default_rng   # imported lazily by numpy: once, before any fork

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from components.runtime.work import call_bound  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODELS = ["GrindingCircuit", "Idob", "FuzzyPrefilter", "Excitation", "MpcPrefilter"]
BOUNDS = {("Idob", "order"): (0, 8)}   # used when neither the table nor the XML has bounds
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
NAN, INF = float("nan"), float("inf")
SPECIAL = [NAN, INF, -INF, 1e308, -1e308, 5e-324, -0.0]


def _encoder():
    """json.dumps without its keyword handling (the records are trees: no circular check);
    the C encoder made once, not at every call, where the interpreter has it."""
    from json import encoder
    plain = json.JSONEncoder().encode
    try:
        chunks = encoder.c_make_encoder(None, None, encoder.encode_basestring_ascii, None,
                                        ": ", ", ", False, False, True)
    except (TypeError, AttributeError):
        return plain
    fast = lambda obj: "".join(chunks(obj, 0))   # noqa: E731
    sample = [["set", "a\u00e9", [1, -2], [0.1, float("nan"), -float("inf"), 1e308]], None,
              True, {"s": 0, "m": None}, "x", 5e-324]
    return fast if fast(sample) == plain(sample) else plain


ENCODE = _encoder()
LAST_SUCCESSFUL_TIME = c_int(2)         # fmi2StatusKind fmi2LastSuccessfulTime
UNPACK_DOUBLE_AT = struct.Struct("=d").unpack_from
CT, TYPE = {"R": c_double, "I": c_int, "B": c_int}, {"R": "Real", "I": "Integer", "B": "Boolean"}
PLAIN = {"enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
         "terminate": "fmi2Terminate", "reset": "fmi2Reset"}
WEIGHTS = {  # kind of call: how often in the states Instantiated, InitializationMode, Step, Terminated
    "setup": (4, 1, 1, 1), "enter": (5, 1, 1, 1), "exit": (1, 6, 1, 1), "terminate": (.5, .5, 1.5, 1),
    "reset": (.5, .5, 1, 6), "setin": (6, 6, 10, 2), "setpar": (6, 6, 4, 2), "setbad": (3, 3, 4, 1),
    "get": (3, 4, 5, 3), "step": (3, 3, 30, 2), "getst": (2, 2, 3, 2), "setst": (2, 2, 3, 4),
    "freest": (1, 1, 1, 1), "ser": (2, 2, 3, 2), "deser": (2, 3, 4, 2)}
KINDS = list(WEIGHTS)
#: per state, the cumulative weights (as numpy sums them) for bisect
CUMULATIVE = {st: np.cumsum([w[i] for w in WEIGHTS.values()]).tolist() for i, st in enumerate("INST")}
INVALID_CORRUPTIONS = {"trunc", "utf8", "nan", "drop-key", "type"}
#: the FMU under test is sanitized (tests/test_sanitizers.py): children exit through libc
SANITIZED = bool(os.environ.get("IDOBFUZZY_SANITIZED"))
WARMUP = [  # valid and plainly invalid calls, run a few times in the fork server before it forks
    ["step", "step", 0.0, 1.0], ["setup", "setup", 0.0, 100.0, None], ["enter", "enter"],
    ["enter", "enter"], ["exit", "exit"], ["get", "get:outputs"], ["step", "step", 0.0, 0.5],
    ["step", "step", 0.0, 0.5], ["step", "step", 0.5, NAN], ["setup", "setup", 0.0, None, None],
    ["set", "set", "R", [2**32 - 1], [0.0]], ["get", "get", "I", [2**32 - 1]],
    ["getst", "getst", 0], ["ser", "ser", 0], ["deser", "deser:valid", 0, 1, None],
    ["setst", "setst", 1], ["deser", "deser:trunc", 0, 2, ["trunc", 5]], ["setst", "setst", -1],
    ["step", "step", 0.5, 3.0], ["terminate", "terminate"], ["reset", "reset"]]

# -- FMI 3.0 CS (Run3): the set-up is an argument of fmi3EnterInitializationMode, and the
# calls the FMU does not have (tests/fmi3_fuzz_calls.py) are made too
PLAIN3 = {"exit": "fmi3ExitInitializationMode", "terminate": "fmi3Terminate",
          "reset": "fmi3Reset"}
WEIGHTS3 = {  # as WEIGHTS; "enter" has the set-up's share, and the FMI 3 kinds follow
    "enter": (8, 1, 1, 1), "exit": (1, 6, 1, 1), "terminate": (.5, .5, 1.5, 1),
    "reset": (.5, .5, 1, 6), "setin": (6, 6, 10, 2), "setpar": (6, 6, 4, 2), "setbad": (3, 3, 4, 1),
    "get": (3, 4, 5, 3), "step": (3, 3, 30, 2), "getst": (2, 2, 3, 2), "setst": (2, 2, 3, 4),
    "freest": (1, 1, 1, 1), "ser": (2, 2, 3, 2), "deser": (2, 3, 4, 2),
    "nvalues": (.7, .7, 1, .3), "other": (.7, .7, 1, .7), "unsup": (1, 1, 2, 1),
    "inst": (.2, .2, .2, .2), "debug": (.1, .1, .1, .1)}
KINDS3 = list(WEIGHTS3)
CUMULATIVE3 = {st: np.cumsum([w[i] for w in WEIGHTS3.values()]).tolist()
               for i, st in enumerate("INST")}
WARMUP3 = [
    ["step", "step", 0.0, 1.0], ["enter", "enter", 0.0, 100.0, None],
    ["enter", "enter", 0.0, None, None], ["exit", "exit"], ["get", "get:outputs"],
    ["step", "step", 0.0, 0.5], ["step", "step", 0.0, 0.5], ["step", "step", 0.5, NAN],
    ["set", "set", "R", [2**32 - 1], [0.0]], ["get", "get", "I", [2**32 - 1]],
    ["get", "get:nvalues", "R", [0], None, 2], ["other", "other:getFloat32:known", "Float32",
                                                 "get", [0], 1],
    ["unsup", "unsup:fmi3EnterEventMode", "fmi3EnterEventMode", [], 0.0],
    ["inst", "inst:event-mode", "event-mode"], ["debug", "debug", False],
    ["getst", "getst", 0], ["ser", "ser", 0], ["deser", "deser:valid", 0, 1, None],
    ["setst", "setst", 1], ["deser", "deser:trunc", 0, 2, ["trunc", 5]], ["setst", "setst", -1],
    ["step", "step", 0.5, 3.0], ["terminate", "terminate"], ["reset", "reset"]]
#: the instance environments of A and B (an "inst" call's instance has 3: "X" in the log)
ENVIRONMENTS = {1: "A", 2: "B"}


def tol(x):
    return 1e-9 * max(1.0, abs(x))


def pick(rng, seq):
    return seq[int(rng.integers(len(seq)))]


def real(rng, around=0.0):
    r = rng.random()
    if r < 0.25:
        return pick(rng, SPECIAL) if r < 0.2 else 0.0
    return float(around * rng.uniform(0.5, 2.0) if around and r < 0.7 else rng.normal(around, 1.0))


def in_bounds(row, value):
    return (row[6] is None or value >= row[6]) and (row[7] is None or value <= row[7])


#: the letter of a variable type in the rows: FMI 2.0 and FMI 3.0 names
LETTER = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Boolean": "B"}


def variables(unzipdir, model):
    """modelDescription and rows (name, vr, R/I/B, causality, tunable, default, min, max).

    FMI 3.0: Float64, Int32 and Boolean scalars (the rows' R, I, B), and the
    independent variable (causality ``independent``) among them."""
    from fmpy import read_model_description
    sys.path.insert(0, str(ROOT))
    try:
        from components.system import COMPONENTS
    except Exception:   # the FMU's modelDescription and BOUNDS still apply
        COMPONENTS = {}
    md, itf, rows = read_model_description(str(unzipdir)), COMPONENTS.get(model), []
    table = {p.name: p for p in itf.parameters} if itf else {}
    for v in md.modelVariables:
        if v.type not in LETTER or getattr(v, "dimensions", None):
            raise ValueError(f"{model}.{v.name}: the fuzzer knows scalar Real/Float64, "
                             f"Integer/Int32 and Boolean variables, not a {v.type} "
                             f"{'array' if getattr(v, 'dimensions', None) else 'scalar'}")
        p = table.get(v.name)
        lo, hi = getattr(p, "minimum", None), getattr(p, "maximum", None)
        lo = lo if lo is not None or getattr(v, "min", None) is None else int(float(v.min))
        hi = hi if hi is not None or getattr(v, "max", None) is None else int(float(v.max))
        lo, hi = BOUNDS.get((model, v.name), (lo, hi)) if lo is hi is None else (lo, hi)
        letter = LETTER[v.type]
        convert = {"R": float, "I": int, "B": lambda s: str(s).lower() in ("true", "1")}[letter]
        rows.append((v.name, v.valueReference, letter, v.causality,
                     v.variability == "tunable", convert(v.start) if v.start else 0, lo, hi))
    return md, rows


class Model:
    """What the validity oracle knows: FMI state I/N/S/T, times, out-of-bounds Integers."""

    def __init__(self):
        self.st, self.time, self.start, self.stop = "I", 0.0, 0.0, None
        self.bad, self.dirty, self.taint = frozenset(), False, False

    def copy(self):
        return copy.copy(self)


def nodes(obj, path=()):
    """(path, value) of every node of a JSON tree except the root."""
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in items:
        yield path + (k,), v
        yield from nodes(v, path + (k,))


#: corruptions of a native state that keep it well-formed, checksum included (native_state)
NATIVE_CORRUPTIONS = {"item", "tag", "count", "drop", "dup", "length"}


def corrupt(data, corr):
    """``data`` with the corruption ``corr`` applied; ValueError if it does not apply."""
    kind, where = corr[0], corr[1]
    if kind in NATIVE_CORRUPTIONS:
        import native_state
        try:
            return native_state.mutate(data, corr)
        except (IndexError, KeyError, TypeError, struct.error) as error:
            raise ValueError(f"corruption does not apply: {error}") from None
    if kind in ("trunc", "utf8", "byte"):
        if not 0 <= where < len(data):
            raise ValueError("corruption outside the data")
        return data[:where] + (b"" if kind == "trunc" else bytes([corr[2]]) + data[where + 1:])
    obj = json.loads(data)
    parent = functools.reduce(lambda o, k: o[k], where[:-1], obj)
    old = parent[where[-1]]
    if kind == "nan" and type(old) not in (int, float) or kind == "type" and type(old) is type(corr[2]):
        raise ValueError("corruption does not apply")
    if kind.startswith("drop"):
        del parent[where[-1]]
    else:
        parent[where[-1]] = corr[2]
    return json.dumps(obj).encode()


def first_diff(a, b, path=""):
    """Where two JSON trees differ first (None if equal)."""
    if isinstance(a, (dict, list)) and type(a) is type(b) and len(a) == len(b):
        keys = list(a) if isinstance(a, dict) else range(len(a))
        if isinstance(a, dict) and set(a) != set(b):
            return f"{path}: keys {sorted(a)} != {sorted(b)}"
        return next((d for k in keys if (d := first_diff(a[k], b[k], f"{path}/{k}"))), None)
    return None if json.dumps(a) == json.dumps(b) else f"{path}: A {a!r} != B {b!r}"


class Run:
    """One sequence: instances A and B, the validity model, the generator and the checks (FMI 2.0).

    :class:`Run3` is the FMI 3.0 edition; the class attributes are what differs."""
    KINDS, CUMULATIVE, PLAIN, CT = KINDS, CUMULATIVE, PLAIN, CT
    #: fmi2Terminate in initialization mode: either answer (FMI 3.0: fmi3Terminate is
    #: allowed in Step Mode only, an invalid call in Initialization Mode)
    TERMINATE_IN_INIT = True
    #: the state serialization functions (FMI 2.0 names)
    SERIALIZE = ("fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate")
    #: the functions the checks call after every call, bound without argument types
    #: (:attr:`Server.raw`: called with ctypes objects only, the instance as ``cv``)
    RAW = ("fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetRealStatus",
           "fmi2GetFMUstate", "fmi2FreeFMUstate", *SERIALIZE)

    def __init__(self, server, fd):
        self.f, self.fd, self.rows, self.msg = server.f, fd, server.rows, {}
        self.raw, self.work, self.bound = server.raw, server.work, server.bound
        self.feedthrough = server.feedthrough
        self.__dict__.update(server.layout)
        self.instantiate(server)
        self.cv = [c_void_p(c) for c in self.c]    # the instances as the raw functions take them

    @classmethod
    def layout(cls, server):
        """What every sequence of ``server``'s FMU shares (made once, read only)."""
        by_vr, groups = {r[1]: r for r in server.rows}, {}
        for r in server.rows:
            groups.setdefault((r[2], r[3] == "output"), []).append(r[1])
        groups = [(t, vrs, (c_uint * len(vrs))(*vrs)) for (t, _), vrs in sorted(groups.items())]
        observed = [(server.raw[f"fmi2Get{TYPE[t]}"], arr, c_size_t(len(vrs)), CT[t] * len(vrs),
                     (t, vrs)) for t, vrs, arr in groups]   # getter, references, count, values, what
        return {"by_vr": by_vr, "nvr": max(by_vr) + 1,
                "of": {c: [r for r in server.rows if r[3] == c]
                       for c in ("input", "output", "parameter")},
                "observed": (observed[-1:], observed)}   # (outputs, all)

    def instantiate(self, server):
        """Instances A and B (``self.c``)."""
        from fmi_helpers import make_callbacks
        self.cb = make_callbacks(lambda env, name, status, cat, msg: self.msg.__setitem__(
            name.decode(), msg.decode(errors="replace")))
        uri = (Path(server.unzipdir) / "resources").as_uri().encode()
        self.c = [self.f["fmi2Instantiate"](n, 1, server.md.guid.encode(), uri, byref(self.cb), 0, 0)
                  for n in (b"A", b"B")]
        if not all(self.c):
            raise RuntimeError(f"fmi2Instantiate returned NULL: {self.msg}")

    def emit(self, **record):
        os.write(self.fd, (ENCODE(record) + "\n").encode())

    def run(self, rng=None, ops=None):
        """Generate (``rng``) or replay (``ops``) one sequence, reporting through ``fd``.

        Returns True if it failed (the failure is reported)."""
        self.m, self.slots, self.plan, self.nslot, self.seen = Model(), {}, [], 0, {}
        n = len(ops) if ops is not None else int(rng.integers(20, 61))
        if ops is None:
            self.plan = self.initial_plan(rng)
        for i in range(n):
            op, data = self.gen(rng) if ops is None else ops[i], None
            if op[0] == "get" and len(op) == 2:     # WARMUP: all outputs
                op = op + ["R", [r[1] for r in self.of["output"]]]
            if op[0] == "deser":
                try:   # replayed lists may lack the source or the corrupted item
                    data = bytes(self.slots[op[2]]["bytes"])
                    data = corrupt(data, op[4]) if op[4] else data
                except (KeyError, IndexError, TypeError, ValueError):
                    self.emit(c=op, skip=True)
                    continue
            verdict, reason = self.judge(op)
            os.write(self.fd, b'{"c": %s, "v": "%s", "r": %s}\n' % (
                ENCODE(op).encode(), verdict.encode(), ENCODE(reason).encode() if reason else b'""'))
            self.msg.pop("A", None)
            (sa, ra), seconds, work = self.timed(0, op, data)
            if sa > WARNING:
                self.emit(s=sa, m=self.msg.get("A"), d=seconds, w=work)
            else:
                os.write(self.fd, b'{"s": %d, "m": null, "d": %r, "w": %d}\n'
                         % (sa, seconds, work))
            fail = self.check(op, verdict, sa, ra) or self.within_bound(work)
            if fail is None and sa <= WARNING:
                (sb, rb), _, work_b = self.timed(1, op, data)
                self.seen = {}      # B changed: observe it afresh
                fail = self.twin(op, sa, ra, sb, rb) or self.within_bound(work_b)
                if fail is None:
                    self.apply(op, ra, rb)
            if fail is None:
                fail = self.compare(full=sa > WARNING or i % 8 == 7 or i == n - 1)
            if fail:
                self.emit(fail=fail)
                return True
        self.emit(end=True)
        return False

    def initial_plan(self, rng):
        """Most sequences start with a set-up: the kinds of their first calls."""
        if rng.random() < 0.75:
            return ["setup", "enter"] + ["setpar"] * int(rng.integers(0, 4)) + ["exit"]
        return []

    # -- FMI calls -----------------------------------------------------------------
    def timed(self, side, op, data=None):
        """``call`` with its wall time (reported only) and its work units (checked)."""
        c = self.cv[side]
        before, start = self.work(c), time.perf_counter()
        result = self.call(side, op, data)
        seconds, after = time.perf_counter() - start, self.work(c)
        return result, seconds, after - before if after >= before else after   # fmi2Reset

    def within_bound(self, work):
        if work > self.bound:
            return {"kind": "work", "detail": f"{work} work units in one call, more than the "
                                              f"bound {self.bound} of this FMU"}

    def call(self, side, op, data=None):
        """Status of ``op`` on instance ``side`` (0 = A, 1 = B) and what it returned."""
        f, c, name = self.f, self.c[side], op[0]
        if name == "setup":
            t0, t1, tl = op[2:]
            return f["fmi2SetupExperiment"](c, tl is not None, tl or 0.0, t0, t1 is not None,
                                            0.0 if t1 is None else t1), None
        if name in PLAIN:
            return f[PLAIN[name]](c), None
        if name in ("set", "get"):
            t, vrs = op[2], op[3]
            values = (CT[t] * len(vrs))(*(op[4] if name == "set" else ()))
            return f[f"fmi2{name.title()}{TYPE[t]}"](c, (c_uint * len(vrs))(*vrs), len(vrs),
                                                      values), values
        if name == "step":
            return f["fmi2DoStep"](c, op[2], op[3], 0), None
        slot = self.slots.get(op[3] if name == "deser" else op[2])
        h = slot["h"][side] if slot else c_void_p()
        if name == "setst":
            return f["fmi2SetFMUstate"](c, h), None
        if name == "ser":
            return self.serialize(self.cv[side], h)
        if name == "deser":
            buf = create_string_buffer(data, max(1, len(data)))
            return f["fmi2DeSerializeFMUstate"](c, buf, len(data), byref(h)), h
        return f["fmi2GetFMUstate" if name == "getst" else "fmi2FreeFMUstate"](c, byref(h)), h

    def serialize(self, c, h):
        """Status and bytes of the FMU state ``h`` of the instance ``c`` (a ``cv``)."""
        size_of, serialize = (self.raw[name] for name in self.SERIALIZE)
        size = c_size_t()
        s = size_of(c, h, byref(size))
        if s > WARNING:
            return s, None
        buf = create_string_buffer(max(1, size.value))
        return max(s, serialize(c, h, buf, size)), \
            buf.raw if size.value else b""     # the buffer is the size (one byte for 0)

    # -- the validity model --------------------------------------------------------
    def judge(self, op):
        """("valid" | "unsure" | "invalid", reason) of ``op`` in the model's state."""
        m, name = self.m, op[0]
        if name == "setup":
            t0, t1, tl = op[2:]
            return ("invalid", "fmi2SetupExperiment outside Instantiated") if m.st != "I" else \
                ("invalid", "non-finite startTime") if not math.isfinite(t0) else \
                ("invalid", "stopTime before startTime") if t1 is not None and not t1 >= t0 else \
                ("valid" if (tl is None or tl > 0) and (t1 is None or t1 < INF) else "unsure", "")
        if name in self.PLAIN:
            allowed = {"enter": "I", "exit": "N", "terminate": "S", "reset": m.st}[name]
            if m.st != allowed and not (self.TERMINATE_IN_INIT and name == "terminate"
                                        and m.st == "N"):
                return "invalid", f"{self.PLAIN[name]} in state {m.st}"
            if name == "exit" and m.bad and not m.taint:
                return "invalid", "Integer parameter out of bounds"
            return ("unsure" if m.dirty or m.taint or m.st != allowed else "valid"), ""
        if name in ("set", "get"):
            return self.judge_values(op)
        if name == "step":
            t, h = op[2], op[3]
            return ("invalid", "fmi2DoStep outside StepComplete") if m.st != "S" else \
                ("invalid", "step size not finite and > 0") if not (math.isfinite(h) and h > 0) else \
                ("invalid", "non-finite communication point") if not math.isfinite(t) else \
                ("unsure", "") if m.taint else \
                ("invalid", "communication point is not the FMU's time") \
                if abs(t - m.time) > tol(m.time) else \
                ("invalid", "step end overflows") if not math.isfinite(t + h) else \
                ("unsure", "") if m.stop == "?" else \
                ("invalid", "step past stopTime") \
                if m.stop is not None and t + h > m.stop + tol(m.stop) else \
                ("unsure" if m.dirty or h > 1e6 or abs(t) > 1e12 else "valid", "")
        slot = self.slots.get(op[3] if name == "deser" else op[2])
        if name in ("getst", "freest"):
            return "valid", ""
        if name == "deser":
            return ("valid" if op[4] is None and self.slots[op[2]]["bm"] else "unsure"), ""
        if slot is None or not slot["h"][0]:
            return "invalid", "NULL or freed FMU state"
        if name == "setst" and slot["m"] is None:
            return "invalid", "corrupted FMU state"
        return ("unsure" if slot["m"] is None or slot["m"].taint or slot["m"].dirty else "valid"), ""

    def judge_values(self, op):
        m, t, rows = self.m, op[2], [self.by_vr.get(vr) for vr in op[3]]
        if None in rows:
            return "invalid", "unknown value reference"
        if any(r[2] != t for r in rows):
            return "invalid", "wrong type for the value reference"
        if op[0] == "set" and any(r[3] == "independent" for r in rows):   # FMI 3's time
            return "invalid", "independent variable set"
        outputs = any(r[3] == "output" for r in rows)
        if op[0] == "get":
            if m.st == "I":
                return ("invalid", "outputs read in Instantiated") if outputs else ("unsure", "")
            if outputs and m.st == "N" and m.bad and not m.taint:
                return "invalid", "outputs of out-of-bounds Integer parameters"
            return ("unsure" if outputs and (m.dirty or m.taint) else "valid"), ""
        if m.st == "T":
            return "invalid", f"value set after {self.PLAIN['terminate']}"
        verdict = "valid"
        for r, v in zip(rows, op[4]):
            if r[3] == "output":
                return "invalid", "output set"
            if t == "R" and not math.isfinite(v):
                return "invalid", "non-finite Real"
            if r[3] == "parameter" and m.st == "S" and not r[4]:
                return "invalid", "fixed parameter set after initialisation"
            if r[3] == "parameter" and t == "I" and m.st == "S" and not in_bounds(r, v):
                return "invalid", "Integer parameter out of bounds"
            if (r[3] == "parameter" and (v != r[5] or t == "B" and v not in (0, 1))) or abs(v) > 1e300:
                verdict = "unsure"
            if r[3] == "input" and r[0] in self.feedthrough and (m.dirty or m.taint):
                verdict = "unsure"   # the outputs of every input held now may overflow
        return verdict, ""

    def apply(self, op, ra, rb):
        """Advance the model after A and B accepted ``op``."""
        m, name = self.m, op[0]
        if name == "setup":
            m.start = m.time = op[2]
            m.stop = op[3]
        elif name in self.PLAIN:
            self.m = m = Model() if name == "reset" else m
            m.st = {"enter": "N", "exit": "S", "terminate": "T"}.get(name, m.st)
            m.time = m.start if name == "exit" else m.time
        elif name == "set":
            for vr, v in zip(op[3], op[4]):
                r = self.by_vr[vr]
                if r[3] == "parameter" and r[2] == "I":
                    m.bad = m.bad - {r[0]} if in_bounds(r, v) else m.bad | {r[0]}
                m.dirty = m.dirty or (v != r[5] if r[3] == "parameter" else abs(v) > 1e300)
        elif name == "step":
            m.time = op[2] + op[3]
        elif name in ("getst", "deser"):
            slot = self.slots.setdefault(op[2] if name == "getst" else op[3],
                                         {"bytes": None, "bm": None})
            slot["h"], src = [ra, rb], m if name == "getst" else self.slots[op[2]]["bm"]
            bad = name == "deser" and op[4] and op[4][0] in INVALID_CORRUPTIONS
            slot["m"] = None if bad or src is None else src.copy()
            if slot["m"] and name == "deser" and op[4]:
                slot["m"].taint = True
        elif name == "setst":
            new = self.slots[op[2]]["m"].copy()
            new.stop = new.stop if new.stop == m.stop else "?"   # is stopTime in the state?
            self.m = new
        elif name == "ser":
            self.slots[op[2]].update(bytes=ra, bm=self.slots[op[2]]["m"])
        elif name == "freest" and op[2] in self.slots:   # FMI sets the handles to NULL
            self.slots[op[2]]["h"][0].value = self.slots[op[2]]["h"][1].value = None

    # -- checks ----------------------------------------------------------------------
    def check(self, op, verdict, sa, ra):
        if sa == FATAL:
            return {"kind": "fatal"}
        if sa not in (OK, WARNING, DISCARD, ERROR):
            return {"kind": "bad-status", "detail": sa}
        if sa == OK and verdict == "invalid":
            return {"kind": "accepted-invalid"}
        if op[0] == "get" and op[2] == "R" and sa <= WARNING and not all(map(math.isfinite, ra)):
            return {"kind": "non-finite-output", "detail": f"fmi2OK with {list(ra)}"}

    def twin(self, op, sa, ra, sb, rb):
        if sb > WARNING:
            return {"kind": "twin-status", "detail": f"A {sa}, B {sb}: {self.msg.get('B')}"}
        if op[0] == "get" and bytes(ra) != bytes(rb):
            return {"kind": "divergence", "detail": f"values read: A {list(ra)} B {list(rb)}"}
        if op[0] == "ser" and ra != rb:
            return {"kind": "divergence", "detail": "serialized bytes of the same state"}

    def observe(self, side, full=True):
        raw, c, out = self.raw, self.cv[side], []
        for getter, arr, n, values, what in self.observed[full]:
            buf = values()
            s = getter(c, arr, n, buf)
            out.append((s, bytes(buf) if s <= WARNING else None, what))
        t = c_double()
        s = raw["fmi2GetRealStatus"](c, LAST_SUCCESSFUL_TIME, byref(t))
        out.append((s, bytes(t) if s <= WARNING else None, ("R", ["fmi2LastSuccessfulTime"])))
        h = c_void_p()
        if full and raw["fmi2GetFMUstate"](c, byref(h)) <= WARNING:
            out.append(self.serialize(c, h) + ("state",))
            raw["fmi2FreeFMUstate"](c, byref(h))
        return out

    def compare(self, full=True):
        """Outputs and time of A and B (``full``: all variables and the state) equal?"""
        if full not in self.seen:   # B only changes by calls A accepted
            self.seen[full] = self.observe(1, full)
        for (sa, va, what), (sb, vb, _) in zip(self.observe(0, full), self.seen[full]):
            if sa == sb and va == vb:
                continue
            if sa != sb:
                names = what if what == "state" else [self.by_vr.get(v, (v,))[0] for v in what[1]]
                return {"kind": "divergence", "detail": f"status A {sa} B {sb} reading {names}"}
            if what == "state":
                try:
                    where = first_diff(json.loads(va), json.loads(vb))
                except ValueError:
                    where = "(bytes differ)"
                return {"kind": "divergence", "detail": f"serialized state {where}"}
            t, vrs = what
            xa, xb = (list((self.CT[t] * len(vrs)).from_buffer_copy(x)) for x in (va, vb))
            k = next((k for k in range(len(vrs)) if repr(xa[k]) != repr(xb[k])), 0)
            name = self.by_vr[vrs[k]][0] if isinstance(vrs[k], int) else vrs[k]
            return {"kind": "divergence", "detail": f"{name}: A {xa[k]!r} != B {xb[k]!r}"}

    # -- the generator -----------------------------------------------------------------
    def gen(self, rng):
        if not self.plan:
            c = self.CUMULATIVE[self.m.st]
            self.plan.append(self.KINDS[bisect.bisect_right(c, rng.random() * c[-1])])
        kind = self.plan.pop(0)
        return kind if isinstance(kind, list) else [kind, kind] if kind in self.PLAIN else \
            getattr(self, "g_" + kind)(rng)

    def value(self, rng, row, kind=None):
        kind, d = kind or row[2], row[5]
        if kind == "R":
            return real(rng, float(d) if row[3] == "parameter" and row[2] == "R" else 0.0)
        if kind == "I":
            return pick(rng, [int(d), 0, 1, 2, 3, 8, 9, -1, -5, 2**31 - 1, -2**31, 100])
        return pick(rng, [0, 1, 0, 1, 2])

    def g_setup(self, rng):
        t0 = pick(rng, [0.0, 0.0, 0.0, 5.0, 123.456, -2.5, NAN])
        t1 = pick(rng, [None, None, None, t0 + float(rng.uniform(1, 200)), t0, t0 - 1.0, NAN, INF])
        return ["setup", "setup", t0, t1, pick(rng, [None, None, 1e-6])]

    def g_setin(self, rng):
        if not self.of["input"]:
            return self.g_setpar(rng)
        rows = [pick(rng, self.of["input"]) for _ in range(int(rng.integers(1, 4)))]
        return ["set", "set:input", "R", [r[1] for r in rows], [self.value(rng, r) for r in rows]]

    def g_setpar(self, rng):
        r = pick(rng, self.of["parameter"])
        rows = [r] + [x for x in self.of["parameter"] if x[2] == r[2] and rng.random() < 0.05]
        return ["set", "set:parameter", r[2], [x[1] for x in rows], [self.value(rng, x) for x in rows]]

    def g_setbad(self, rng):
        v, unknown = int(rng.integers(5)), pick(rng, [self.nvr, self.nvr + 7, 2**32 - 1])
        ins = self.of["input"] or [r for r in self.of["parameter"] if r[2] == "R"]
        r = pick(rng, ins)
        if v == 0 and self.of["output"]:
            return ["set", "set:output", "R", [pick(rng, self.of["output"])[1]], [real(rng)]]
        if v == 1:
            return ["set", "set:unknown", "R", [unknown], [0.5]]
        if v == 2:
            r = pick(rng, self.rows)
            t = pick(rng, [k for k in "RIB" if k != r[2]])
            return ["set", "set:wrong-type", t, [r[1]], [self.value(rng, r, t)]]
        if v == 3:
            return ["set", "set:mixed-unknown", "R", [r[1], unknown], [float(rng.normal())] * 2]
        return ["set", "set:mixed-nan", "R", [r[1], pick(rng, ins)[1]],
                [float(rng.normal()), pick(rng, [NAN, INF, -INF])]]

    def g_get(self, rng):
        v = rng.random()
        if v < 0.5 and self.of["output"]:
            return ["get", "get:outputs", "R", [r[1] for r in self.of["output"]]]
        r = pick(rng, self.rows)
        if v < 0.85:
            rows = [x for x in self.rows if x[2] == r[2] and x is not r and rng.random() < 0.3]
            return ["get", "get:variables", r[2], [r[1]] + [x[1] for x in rows]]
        if v < 0.93:
            return ["get", "get:wrong-type", pick(rng, [k for k in "RIB" if k != r[2]]), [r[1]]]
        return ["get", "get:unknown", "R", [pick(rng, [self.nvr, 2**32 - 1])]]

    def g_step(self, rng):
        m, v = self.m, rng.random()
        t, h, stop = m.time, float(10 ** rng.uniform(-2, math.log10(50))), m.stop
        if v < 0.55:
            return ["step", "step", t, h]
        if v < 0.70 and isinstance(stop, float) and math.isfinite(stop):
            if v < 0.62 and stop > t:
                return ["step", "step:to-stop", t, stop - t]
            return ["step", "step:past-stop", t, max(stop - t, 0.0) + pick(rng, [0.5, 1e-3, 10.0])]
        if v < 0.80:
            d = pick(rng, [0.5, -0.5, 1e-3, -1e-3, 1e-6, 3e-9]) * max(1.0, abs(t))
            return ["step", "step:wrong-time", t + d, pick(rng, [h, h, 1e9, 1e308])]
        if v < 0.88:
            return ["step", "step:bad-h", t, pick(rng, [0.0, -0.0, -1.0, NAN, INF, -INF])]
        if v < 0.95:
            return ["step", "step:huge-h", t, pick(rng, [1e308, 1e9, 1e15, 5e-324])]
        return ["step", "step:bad-time", pick(rng, [NAN, INF, -INF]), h]

    def g_getst(self, rng):
        if self.slots and rng.random() < 0.3:
            return ["getst", "getst:overwrite", pick(rng, list(self.slots))]
        self.nslot += 1
        return ["getst", "getst", self.nslot - 1]

    def g_setst(self, rng, name="setst"):
        if not self.slots or rng.random() < 0.1:
            return [name, f"{name}:null", -1]
        return [name, name, pick(rng, list(self.slots))]

    def g_freest(self, rng):
        return self.g_setst(rng, "freest")

    def g_ser(self, rng):
        return self.g_setst(rng, "ser") if self.slots else self.g_getst(rng)

    def g_deser(self, rng):
        sources = [k for k, s in self.slots.items() if s["bytes"]]
        if not sources:
            return self.g_ser(rng)
        k = pick(rng, sources)
        dst = pick(rng, list(self.slots)) if rng.random() < 0.3 else self.g_getst(rng)[2]
        corr = None if rng.random() < 0.4 else self.corruption(rng, self.slots[k]["bytes"])
        if rng.random() < 0.6:      # and restore it next
            self.plan.append(["setst", "setst:deserialized", dst])
        return ["deser", "deser:" + (corr[0] if corr else "valid"), k, dst, corr]

    def corruption(self, rng, data):
        import native_state
        if native_state.is_native(data) and rng.random() < 0.75:   # past the checksum
            try:
                return native_state.random_corruption(rng, data, pick)
            except (IndexError, ValueError, struct.error):
                return ["trunc", 0]
        try:
            obj = json.loads(data)
        except ValueError:
            obj = None
        kind = pick(rng, ["trunc", "byte"] + ["utf8", "nan", "drop-key", "drop-item", "type",
                                               "perturb"] * (2 if obj is not None else 0))
        if kind in ("trunc", "utf8", "byte"):
            return [kind, int(rng.integers(len(data))), 0xFF if kind == "utf8" else int(rng.integers(256))]
        want = {"drop-key": lambda p, v: isinstance(p[-1], str),
                "drop-item": lambda p, v: isinstance(p[-1], int),
                "nan": lambda p, v: type(v) in (int, float), "type": lambda p, v: True}
        cands = [(p, v) for p, v in nodes(obj) if want.get(kind, want["nan"])(p, v)]
        if not cands:
            return ["trunc", 0]
        path, old = pick(rng, cands)
        if kind == "nan":
            return [kind, list(path), pick(rng, [NAN, INF, -INF])]
        if kind == "perturb":
            return [kind, list(path), pick(rng, [-1, 0, 2**53, 10**9, -10**9]) if type(old) is int
                    else pick(rng, [-1.0, 0.0, 1e308, -1e308, 1e9, old * 2 + 1])]
        if kind == "type":
            return [kind, list(path), 7 if isinstance(old, str) else [] if isinstance(old, dict) else "x"]
        return [kind, list(path)]


class Run3(Run):
    """One sequence on an FMI 3.0 Co-Simulation FMU: the FMI 3 calls, and what differs.

    The set-up comes with fmi3EnterInitializationMode; fmi3Terminate is invalid
    outside Step Mode; a wrong ``nValues`` is invalid; setting the independent
    variable is invalid; every call in tests/fmi3_fuzz_calls.py's ``UNSUPPORTED``
    and every getter or setter of a type without variables (known or unknown
    value references) is invalid, and so is every instantiation but the plain one
    and one with earlyReturnAllowed (which must give an instance, freed at once). After a successful
    fmi3DoStep its out-arguments say no event, no termination, no early return,
    and lastSuccessfulTime is t + h. There is no fmi2LastSuccessfulTime: after
    every call the outputs and the independent variable of A and B are compared,
    and the independent variable is the model's time unless the state is
    perturbed. A restored state keeps the instance's own stop time (DESIGN 14).
    """
    KINDS, CUMULATIVE, PLAIN = KINDS3, CUMULATIVE3, PLAIN3
    CT = {"R": c_double, "I": c_int32, "B": c_bool}
    TERMINATE_IN_INIT = False
    SERIALIZE = ("fmi3SerializedFMUStateSize", "fmi3SerializeFMUState")
    RAW = ("fmi3GetFloat64", "fmi3GetInt32", "fmi3GetBoolean", "fmi3GetFMUState",
           "fmi3FreeFMUState", *SERIALIZE)

    def __init__(self, server, fd):
        self.calls, self.time_seen = server.calls, None
        super().__init__(server, fd)

    @classmethod
    def layout(cls, server):
        """As FMI 2, with the independent variable read with the outputs (and alone while
        they cannot be read) and with the other Float64 variables."""
        times = [r[1] for r in server.rows if r[3] == "independent"]
        groups, types = {}, server.calls.VALUE_TYPES
        for r in server.rows:
            if r[3] != "independent":
                groups.setdefault((r[2], r[3] == "output"), []).append(r[1])
        groups.setdefault(("R", False), []).extend(times)

        def spec(t, vrs):   # getter, references, count, values, what, index of the time
            return (server.raw[f"fmi3Get{types[t][0]}"], (c_uint * len(vrs))(*vrs), c_size_t(len(vrs)),
                    types[t][1] * len(vrs), (t, vrs), vrs.index(times[0]) if times and
                    times[0] in vrs else -1)
        outputs = groups.get(("R", True), [])
        by_vr = {r[1]: r for r in server.rows}
        flags, last = (c_bool * 3)(), c_double()          # fmi3DoStep's out-arguments
        return {"by_vr": by_vr, "nvr": max(by_vr) + 1,
                "of": {c: [r for r in server.rows if r[3] == c]
                       for c in ("input", "output", "parameter")},
                "time_vr": times[0] if times else None,
                "accessors": {(what, t): (server.f[f"fmi3{what.title()}{name}"], ctype)
                              for what in ("get", "set") for t, (name, ctype) in types.items()},
                "step_out": (flags, last, (byref(flags, 0), byref(flags, 1), byref(flags, 2),
                                           byref(last))),
                "observed": ([spec("R", outputs + times)],
                             [spec(t, vrs) for (t, _), vrs in sorted(groups.items())]),
                "time_alone": spec("R", times) if times else None}

    def instantiate(self, server):
        self.token, self.resources = server.md.guid.encode(), \
            (str(Path(server.unzipdir) / "resources") + os.sep).encode()
        self.cb = self.calls.LOGGER(lambda env, status, cat, msg: self.msg.__setitem__(
            ENVIRONMENTS.get(env, "X"), msg.decode(errors="replace") if msg else ""))
        self.c = [self.f["fmi3InstantiateCoSimulation"](
            name, self.token, self.resources, False, False, False, False, None, 0, env, self.cb,
            None) for name, env in ((b"A", 1), (b"B", 2))]
        if not all(self.c):
            raise RuntimeError(f"fmi3InstantiateCoSimulation returned NULL: {self.msg}")

    def initial_plan(self, rng):
        if rng.random() < 0.75:
            return ["setpar"] * int(rng.integers(0, 2)) + ["enter"] + \
                ["setpar"] * int(rng.integers(0, 4)) + ["exit"]
        return []

    # -- FMI calls -----------------------------------------------------------------
    def call(self, side, op, data=None):
        f, c, name = self.f, self.c[side], op[0]
        if name == "step":
            flags, last, pointers = self.step_out
            flags[:], last.value = (True, True, True), NAN   # the FMU must write them
            return f["fmi3DoStep"](c, op[2], op[3], False, *pointers), (*flags, last.value)
        if name == "set" or name == "get":
            t, vrs = op[2], op[3]
            n = op[5] if len(op) > 5 else len(vrs)
            function, ctype = self.accessors[name, t]
            values = (ctype * max(1, n, len(vrs)))(*(op[4] if name == "set" else ()))
            return function(c, (c_uint * max(1, len(vrs)))(*vrs), len(vrs), values, n), values
        if name == "enter":
            t0, t1, tl = op[2:5]
            return f["fmi3EnterInitializationMode"](c, tl is not None, tl or 0.0, t0,
                                                    t1 is not None, 0.0 if t1 is None else t1), None
        if name in PLAIN3:
            return f[PLAIN3[name]](c), None
        if name == "other":
            return f[f"fmi3{op[3].title()}{op[2]}"](c, *self.calls.other_args(
                op[2], op[3] == "get", op[4], op[5])), None
        if name == "unsup":
            return f[op[2]](c, *self.calls.unsupported_args(self.calls.UNSUPPORTED[op[2]],
                                                            op[3], op[4])), None
        if name == "inst":
            return self.instantiate_other(op[2]), None
        if name == "debug":
            return f["fmi3SetDebugLogging"](c, op[2], 0, None), None
        slot = self.slots.get(op[3] if name == "deser" else op[2])
        h = slot["h"][side] if slot else c_void_p()
        if name == "setst":
            return f["fmi3SetFMUState"](c, h), None
        if name == "ser":
            return self.serialize(self.cv[side], h)
        if name == "deser":
            return f["fmi3DeserializeFMUState"](c, data, len(data), byref(h)), h
        return f["fmi3GetFMUState" if name == "getst" else "fmi3FreeFMUState"](c, byref(h)), h

    def instantiate_other(self, variant):
        """OK if the instantiation ``variant`` gave an instance (freed at once), else ERROR."""
        function, event_mode, early_return, token = self.calls.INSTANTIATIONS[variant]
        token = self.token if token is None else None if token is False else b"{not-the-token}"
        args = (b"X", token, self.resources, False, False)
        if function == "fmi3InstantiateCoSimulation":
            args += (event_mode, early_return, None, 0, 3, self.cb, None)
        else:
            args += (3, self.cb) + ((None, None, None) if "Scheduled" in function else ())
        c = self.f[function](*args)
        if c:
            self.f["fmi3FreeInstance"](c)
        return OK if c else ERROR

    # -- the validity model --------------------------------------------------------
    def judge(self, op):
        m, name = self.m, op[0]
        if name == "step":
            return ("invalid", "fmi3DoStep outside Step Mode") if m.st != "S" else super().judge(op)
        if name == "set" or name == "get":
            return ("invalid", "nValues is not the number of values") \
                if len(op) > 5 and op[5] != len(op[3]) else self.judge_values(op)
        if name == "enter":
            t0, t1, tl = op[2:5]
            return ("invalid", "fmi3EnterInitializationMode outside Instantiated") \
                if m.st != "I" else \
                ("invalid", "non-finite startTime") if not math.isfinite(t0) else \
                ("invalid", "stopTime before startTime") if t1 is not None and not t1 >= t0 else \
                ("valid" if (tl is None or tl > 0) and (t1 is None or t1 < INF)
                 and not (m.dirty or m.taint) else "unsure", "")
        if name == "other":
            what, vrs, n = op[3:6]
            if n != len(vrs):
                return "invalid", "nValues is not the number of values"
            if vrs:
                return "invalid", "unknown value reference" \
                    if any(vr not in self.by_vr for vr in vrs) else "wrong type for the value reference"
            if what == "set":
                return ("invalid", "value set after fmi3Terminate") if m.st == "T" else ("valid", "")
            return ("unsure" if m.st == "I" else "valid"), ""
        if name == "unsup":
            return "invalid", f"{op[2]} is not supported by this FMU"
        if name == "inst":
            return ("valid", "") if op[2] in self.calls.VALID_INSTANTIATIONS else \
                ("invalid", f"instantiation {op[2]}")
        if name == "debug":
            return "valid", ""
        if name == "deser" and op[4] is None:   # as restoring it: a state with extreme values
            src = self.slots[op[2]]["bm"]         # may be refused (its loader checks more)
            return ("valid" if src and not (src.dirty or src.taint) else "unsure"), ""
        return super().judge(op)

    def apply(self, op, ra, rb):
        m, name = self.m, op[0]
        if name == "enter":
            m.start = m.time = op[2]
            m.stop, m.st = op[3], "N"
        elif name == "setst":      # the instance keeps its own stop time (DESIGN 14)
            self.m = self.slots[op[2]]["m"].copy()
            self.m.stop = m.stop
        elif name not in ("other", "unsup", "inst", "debug"):
            super().apply(op, ra, rb)

    # -- checks ----------------------------------------------------------------------
    def check(self, op, verdict, sa, ra):
        fail = super().check(op, verdict, sa, ra)
        if fail is None and op[0] == "step" and sa <= WARNING:
            *flags, last = ra
            if any(flags):
                return {"kind": "step-flags", "detail": "fmi3DoStep accepted with eventHandling"
                        f"Needed, terminateSimulation, earlyReturn = {flags}"}
            if last != op[2] + op[3]:
                return {"kind": "last-successful-time", "detail": f"fmi3DoStep accepted from "
                        f"{op[2]!r} by {op[3]!r} with lastSuccessfulTime {last!r}"}
        return fail

    def twin(self, op, sa, ra, sb, rb):
        fail = super().twin(op, sa, ra, sb, rb)
        if fail is None and op[0] == "step" and ra != rb:   # checked: no NaN in them
            return {"kind": "divergence", "detail": f"fmi3DoStep's out-arguments: A {ra} B {rb}"}
        return fail

    def observe(self, side, full=True):
        raw, c, out, now = self.raw, self.cv[side], [], None
        alone = self.time_alone   # the time alone, if the outputs cannot be read (yet)
        for spec in self.observed[full] if full or not alone else self.observed[full] + [alone]:
            if spec is alone and out[0][0] <= WARNING:
                break
            getter, arr, n, values, what, at = spec
            buf = values()
            s = getter(c, arr, n, buf, n)
            data = bytes(buf) if s <= WARNING else None
            out.append((s, data, what))
            if at >= 0 and data is not None:
                now = UNPACK_DOUBLE_AT(data, 8 * at)[0]
        if side == 0:
            self.time_seen = now
        h = c_void_p()
        if full and raw["fmi3GetFMUState"](c, byref(h)) <= WARNING:
            out.append(self.serialize(c, h) + ("state",))
            raw["fmi3FreeFMUState"](c, byref(h))
        return out

    def compare(self, full=True):
        """As FMI 2, and A's independent variable is the model's time."""
        fail = super().compare(full)
        m = self.m
        if fail is None and not m.taint and self.time_seen is not None and \
                self.time_seen != m.time:
            return {"kind": "time", "detail": f"the FMU's time is {self.time_seen!r}, the "
                                              f"model's {m.time!r}"}
        return fail

    # -- the generator -----------------------------------------------------------------
    def g_enter(self, rng):
        t0 = pick(rng, [0.0, 0.0, 0.0, 5.0, 123.456, -2.5, NAN])
        t1 = pick(rng, [None, None, None, t0 + float(rng.uniform(1, 200)), t0, t0 - 1.0, NAN, INF])
        return ["enter", "enter", t0, t1, pick(rng, [None, None, 1e-6, 0.0, -1.0, NAN])]

    def g_setbad(self, rng):
        if self.time_vr is not None and rng.random() < 0.15:
            return ["set", "set:independent", "R", [self.time_vr], [real(rng)]]
        return super().g_setbad(rng)

    def g_nvalues(self, rng):
        """A getter or setter of the FMU's types with a wrong nValues, or with no values."""
        r, get = pick(rng, self.rows), rng.random() < 0.5
        rows = [r] + [x for x in self.rows if x[2] == r[2] and x is not r and rng.random() < 0.2]
        if rng.random() < 0.25:
            rows, n, label = [], 0, "empty"
        else:
            n, label = pick(rng, [0, len(rows) - 1, len(rows) + 1, len(rows) + 5]), "nvalues"
        values = None if get else [self.value(rng, x) for x in rows]
        return ["get" if get else "set", f"{'get' if get else 'set'}:{label}", r[2],
                [x[1] for x in rows], values, n]

    def g_other(self, rng):
        type_name, what, v = pick(rng, list(self.calls.OTHER_TYPES)), pick(rng, ["get", "set"]), \
            rng.random()
        if v < 0.6:
            vrs, label = [pick(rng, self.rows)[1] for _ in range(int(rng.integers(1, 3)))], "known"
        elif v < 0.8:
            vrs, label = [pick(rng, [self.nvr, 2**32 - 1])], "unknown"
        else:
            vrs, label = [], "empty"
        n = len(vrs) + (rng.random() < 0.15)
        return ["other", f"other:{what}{type_name}:{label}", type_name, what, vrs, n]

    def g_unsup(self, rng):
        name = pick(rng, list(self.calls.UNSUPPORTED))
        letters = self.calls.UNSUPPORTED[name]
        size = int(rng.integers(0, 3))
        vrs = [pick(rng, self.rows)[1] for _ in range(size)] if "V" in letters or "v" in letters \
            else [0] * size
        return ["unsup", f"unsup:{name}", name, vrs, pick(rng, [0.0, 1.0, self.m.time, NAN])]

    def g_inst(self, rng):
        variant = pick(rng, list(self.calls.INSTANTIATIONS))
        return ["inst", f"inst:{variant}", variant]

    def g_debug(self, rng):
        return ["debug", "debug", bool(rng.random() < 0.5)]


class Server:
    """Fork server: loads the FMU library once, forks one child per batch of sequences."""

    def __init__(self, model, unzipdir, seed=1, timeout=60.0):
        from components.cosim.session import FmuSession
        warnings.simplefilter("ignore")   # numpy warnings of the FMUs' Python
        self.model, self.unzipdir, self.seed, self.timeout = model, str(unzipdir), seed, timeout
        self.md, self.rows = variables(unzipdir, model)
        self.version = 3 if str(self.md.fmiVersion).startswith("3") else 2
        self.bound = call_bound(model)
        # instantiating imports the FMU's Python once, before any fork
        self.session = FmuSession(self.unzipdir, self.md, "warm")  # keeps its callbacks alive
        self.lib = self.session.fmu
        if self.version == 3:
            import fmi3_fuzz_calls
            self.calls, self.Run, warmup = fmi3_fuzz_calls, Run3, WARMUP3
            self.f = fmi3_fuzz_calls.bind(self.lib.dll)   # prototypes of its own
            self.free = self.f["fmi3FreeInstance"]
        else:
            self.calls, self.Run, warmup = None, Run, WARMUP
            self.f = self.lib._functions                   # FMPy's
            self.free = self.f["fmi2FreeInstance"]
        # the functions the checks call after every call, without argument types: a call
        # with ctypes objects alone skips their conversion (about 1 us a call here)
        self.raw = {name: self.lib.dll[name] for name in self.Run.RAW}   # objects of their own
        for function in self.raw.values():
            function.restype = c_int
        self.work = self.lib.dll["idobfuzzy_work"]   # work units of an instance (issue 22)
        self.work.restype = c_ulonglong
        self.layout = self.Run.layout(self)
        inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.feedthrough = {d.name for o in self.md.outputs   # no list: all inputs (FMI 2)
                            for d in (o.dependencies if o.dependencies is not None else [])} \
            | {n for o in self.md.outputs if o.dependencies is None for n in inputs}
        for _ in range(2):    # runs its lazy imports and specialises the bytecode once
            warm = self.run_one(ops=warmup, fork=False)
            if warm["fail"] and warm["fail"]["kind"] == "harness":   # FMU bugs: left to the runs
                raise RuntimeError(f"{model}: the warm-up sequence fails: {warm['fail']}")
        gc.freeze()                       # children do not copy pages for the collector
        threads = len(os.listdir("/proc/self/task"))
        if threads != 1:
            raise RuntimeError(f"the fork server runs {threads} threads; it may not fork")

    def run_one(self, index=None, ops=None, fork=True):
        """Sequence ``index`` (or the call list ``ops``) in a child of its own: its result."""
        return self.run_batch([index], ops, fork)[0]

    def run_batch(self, indices, ops=None, fork=True):
        """Sequences ``indices`` one after the other in one child: the results of those run.

        Each sequence has its own instances A and B, freed when it ends. The batch
        stops after a failing sequence; a crash or a hang (a call silent for
        ``timeout`` seconds) is charged to the sequence running then.
        """
        rfd, wfd = os.pipe()
        pid = os.fork() if fork else None
        if not pid:
            code = 0
            if fork:
                gc.disable()
            # (the child's frames hold no int above 256 when it exits or forks: frames live
            # in memory LeakSanitizer does not scan, so such an int would be a leak to it)
            since = 0         # sequences since the last collection
            try:
                for index in indices:
                    os.write(wfd, (json.dumps({"seq": index}) + "\n").encode())
                    rng = None if ops else default_rng([self.seed, MODELS.index(self.model), index])
                    run = self.Run(self, wfd)
                    failed = run.run(rng, ops)
                    for c in run.c:
                        self.free(c)
                    if failed:
                        break
                    since += 1
                    if fork and since == COLLECT:
                        since = 0
                        gc.collect()   # the sequences' cycles: a long batch's memory stays flat
            except BaseException:
                code = 3
                os.write(wfd, (json.dumps({"error": traceback.format_exc()}) + "\n").encode())
            if fork:
                if SANITIZED:   # LeakSanitizer checks at exit (the C library's, not Python's)
                    # the warm instance is freed (its handle is a Python int, which
                    # LeakSanitizer cannot see), and so is the sequences' garbage
                    self.free(self.lib.component)
                    gc.collect()
                    ctypes.CDLL(None).exit(code)
                os._exit(code)
        os.close(wfd)
        chunks, hung = [], False
        while True:           # every call reports before and after: a silence is one call
            if not select.select([rfd], [], [], self.timeout)[0]:
                os.kill(pid, signal.SIGKILL)
                hung = True
                break
            chunk = os.read(rfd, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
            if fork and len(chunk) < 1 << 14:   # let the reports gather: a wake-up per
                time.sleep(READ_PAUSE)           # few KiB, not per call (2 cores, 2 jobs)
        os.close(rfd)
        status = os.waitpid(pid, 0)[1] if fork else 0
        runs = []
        for rec in records_of(b"".join(chunks).decode(errors="replace")):
            if "seq" in rec:
                runs.append((rec["seq"], []))
            elif runs:
                runs[-1][1].append(rec)
        if not runs:      # the child died before its first sequence
            runs = [(indices[0], [])]
        results = [self._result(index, records, hung, status) for index, records in runs]
        last = results[-1]
        if SANITIZED and status and not last["fail"]:   # a report at exit: in the worker's stderr
            last["fail"] = {"kind": "sanitizer", "detail": (
                f"the child ended with exit status {os.WEXITSTATUS(status)} after its "
                f"sequences (a LeakSanitizer or UBSan report: see the worker's stderr)"
                if os.WIFEXITED(status) else f"the child ended by signal {os.WTERMSIG(status)}")}
        return results

    def _result(self, index, records, hung, status):
        """The result record of one sequence from what its child reported."""
        res = {"index": index, "log": [], "fail": None, "end": False}
        for rec in records:
            if "c" in rec and not rec.get("skip"):
                res["log"].append({"op": rec["c"], "v": rec["v"], "r": rec["r"]})
            elif "s" in rec:
                res["log"][-1].update(s=rec["s"], m=rec["m"], d=rec.get("d", 0.0),
                                      w=rec.get("w", 0))
            res["fail"] = rec.get("fail", res["fail"])
            if "error" in rec:
                res["fail"] = {"kind": "harness", "detail": rec["error"]}
            res["end"] = res["end"] or "end" in rec
        if res["fail"] is None and not res["end"]:
            res["fail"] = {"kind": "hang" if hung else "crash", "detail": (
                f"a call gave no answer in {self.timeout} s" if hung else
                f"signal {signal.Signals(os.WTERMSIG(status)).name}" if os.WIFSIGNALED(status)
                else f"exit status {os.WEXITSTATUS(status)}")}
        if res["fail"] and res["log"]:
            last = res["log"][-1]
            late = res["fail"]["kind"] in ("hang", "crash") and "s" in last
            res["fail"].update(call=len(res["log"]) - 1, op=last["op"], message=last.get("m"),
                               reason="in B's call or the twin check" if late else last["r"])
        res["ops"] = [e["op"] for e in res["log"]]
        timed = [(e["d"], k) for k, e in enumerate(res["log"]) if "d" in e]
        seconds, k = max(timed) if timed else (0.0, None)
        res["slowest"] = {"seconds": seconds, "index": index, "call": k,
                          "op": res["log"][k]["op"][1] if k is not None else None}
        res["work"] = max((e["w"] for e in res["log"] if "w" in e), default=0)
        res["calls"] = sum("s" in e for e in res["log"])
        res["refused"] = sum(e.get("s", 0) > WARNING for e in res["log"])
        res["refused_valid"] = [e["op"][1] for e in res["log"]
                                if e.get("s", 0) > WARNING and e["v"] == "valid"]
        res["parsed"] = sum(map(past_checksum, res["log"]))
        return res

    def first_failing(self, indices):
        """The first of ``indices`` from which on a child running them fails (its exit: a
        LeakSanitizer report), found by bisection over the prefixes of ``indices``, the
        whole of which fails. The prefixes are lists, not lengths: see run_batch."""
        good, bad = [], list(indices)
        while len(bad) > len(good) + 1:
            trial = bad[:(len(good) + len(bad)) // 2]
            results = self.run_batch(trial)
            if len(results) < len(trial) or any(r["fail"] for r in results):
                bad = trial
            else:
                good = trial
        return bad[-1]

    def shrink(self, ops, key, budget=20.0):
        """A shorter call list failing with the same key (complement-only ddmin)."""
        deadline, n = time.monotonic() + budget, 2
        while len(ops) >= 2 and time.monotonic() < deadline:
            chunk = max(1, len(ops) // n)
            for start in range(0, len(ops), chunk):
                trial = ops[:start] + ops[start + chunk:]
                if key_of(self.run_one(ops=trial)) == key:
                    ops, n = trial, max(n - 1, 2)
                    break
            else:
                if chunk == 1:
                    break
                n = min(2 * n, len(ops))
        return ops


def records_of(text):
    """The JSON records of a child's report, one a line (a line cut short by a crash is left
    out): parsed at once as one list, line by line only if that fails."""
    lines = text.splitlines()
    try:
        return json.loads("[" + ",".join(lines) + "]")
    except ValueError:
        pass
    records = []
    for line in lines:
        try:
            records.append(json.loads(line))
        except ValueError:
            continue
    return records


def past_checksum(entry):
    """True if ``entry`` deserialized a corrupted native state that got past its checksum."""
    op = entry["op"]
    if op[0] != "deser" or not op[4] or op[4][0] not in NATIVE_CORRUPTIONS or "s" not in entry:
        return False
    from native_state import BEFORE_CHECKSUM
    return entry["s"] <= WARNING or not any(f in (entry["m"] or "") for f in BEFORE_CHECKSUM)


def key_of(res):
    """The failure class of a result: kind, FMI call and the model's reason."""
    f = res["fail"]
    return f and " | ".join(x for x in (f["kind"], (f.get("op") or ["-"])[0], f.get("reason")) if x)


#: sequences one child runs one after the other at most: a worker's share in one child, as
#: a child's own cost dominates (a fork's copied pages, some 15 ms; under the sanitizers
#: LeakSanitizer's check of the whole heap at its exit, about 0.6 s)
BATCH = 1000
#: a child collects its garbage (the cycles of the sequences' runs) after every COLLECT
#: sequences (it runs with the collector off otherwise)
COLLECT = 25
#: seconds the fork server waits after a short read of its child's reports (the child
#: writes some 10 KiB in that time, well below a pipe's 64 KiB)
READ_PAUSE = 0.002


def work(model, unzipdir, seed, indices, timeout=60.0, shrink=20.0):
    """Run the sequences ``indices`` in one fork server; the summary as a dict.

    The sequences run in batches of :data:`BATCH` per child. A sequence that
    fails after others in its child is run again alone: if it passes then,
    the failure is reported as ``interference`` (a sequence's result depends
    on the sequences before it in the process). A failure at the exit of a child
    (a LeakSanitizer report) is charged to the first sequence from which on the
    child fails (:meth:`Server.first_failing`), run alone the same way.
    """
    server, t0 = Server(model, unzipdir, seed, timeout), time.monotonic()
    out = {"model": model, "fmi": f"{server.version}.0", "seed": seed, "sequences": 0,
           "calls": 0, "refused": 0, "parsed": 0, "refused_valid": {}, "classes": {},
           "slowest": {"seconds": 0.0}, "work": 0, "bound": call_bound(model)}
    pending = list(indices)
    while pending:
        batch = server.run_batch(pending[:BATCH])
        pending = pending[len(batch):]
        previous = None   # (no position counter: see run_batch on the ints of the frames)
        for res in batch:
            index = res["index"]
            if res["fail"] and previous is not None and res["fail"]["kind"] == "sanitizer":
                # a report at the exit of a child that ran more sequences: after which one?
                first = server.first_failing([r["index"] for r in batch])
                if first != index:
                    alone = server.run_one(index=first)
                    res = dict(res, fail=dict(alone["fail"] or res["fail"], detail=(
                        f"the child that ran sequences {batch[0]['index']} to {index} fails "
                        f"at its exit from sequence {first} on, "
                        + ("which fails alone too: " if alone["fail"] else
                           "which passes alone (interference): ")
                        + (alone["fail"] or res["fail"]).get("detail", "")),
                        kind=alone["fail"]["kind"] if alone["fail"] else "interference"),
                        ops=alone["ops"])
                    index = first
                    previous = None     # charged: the rule below is for the last sequence
            if res["fail"] and previous is not None:
                alone = server.run_one(index=index)
                if not alone["fail"]:
                    res["fail"] = dict(res["fail"], kind="interference", detail=(
                        f"fails only after sequences {batch[0]['index']} to "
                        f"{previous['index']} in the same process, not alone: "
                        f"{res['fail'].get('detail', '')}"))
                else:
                    res = alone
            previous = res
            for k in ("calls", "refused", "parsed"):
                out[k] += res[k]
            out["work"] = max(out["work"], res["work"])
            out["slowest"] = max(out["slowest"], res["slowest"], key=lambda d: d["seconds"])
            out["sequences"] += 1
            for label in res["refused_valid"]:
                out["refused_valid"][label] = out["refused_valid"].get(label, 0) + 1
            key = key_of(res)
            if key:
                cls = out["classes"].setdefault(key, {"count": 0, "first": dict(
                    res["fail"], index=index, ops=res["ops"])})
                cls["count"] += 1
    for key, cls in out["classes"].items():   # ``shrink`` seconds in all, shared by the classes
        ops = cls["first"]["ops"]
        budget = shrink / len(out["classes"])
        cls["minimal"] = server.shrink(ops, key, budget) if shrink > 0 else ops
    out["seconds"] = time.monotonic() - t0
    return out


def fair_jobs(at_most=None):
    """Processes one test may run at once: the cores this process may use, shared with
    the other pytest-xdist workers of the run (``PYTEST_XDIST_WORKER_COUNT``); at least 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    jobs = max(1, cores // max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT") or 1)))
    return min(jobs, at_most) if at_most else jobs


def fuzz(model, unzipdir, seed=1, sequences=500, jobs=2, timeout=60.0, shrink=20.0):
    """``sequences`` sequences split over ``jobs`` fork-server processes; merged summary."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    with tempfile.TemporaryDirectory(prefix="fmi_fuzz_") as tmp:
        errs = [open(Path(tmp) / f"{k}.err", "wb") for k in range(jobs)]
        procs = [subprocess.Popen(
            [sys.executable, __file__, "--worker", str(Path(tmp) / f"{k}.json"), "--model", model,
             "--dir", str(unzipdir), "--seed", str(seed), "--sequences", str(sequences),
             "--jobs", str(jobs), "--offset", str(k), "--timeout", str(timeout),
             "--shrink", str(shrink)], env=env, stdout=subprocess.DEVNULL,
            stderr=errs[k], cwd=str(ROOT)) for k in range(jobs)]
        parts, stderr = [], []
        for k, p in enumerate(procs):
            errs[k].close()
            status = p.wait()
            err = (Path(tmp) / f"{k}.err").read_text(errors="replace")
            if status != 0:
                raise RuntimeError(f"fuzz worker {k} of {model} failed:\n{err[-3000:]}")
            parts.append(json.loads((Path(tmp) / f"{k}.json").read_text()))
            if parts[-1]["classes"] and err.strip():   # e.g. the sanitizers' reports
                stderr.append(f"worker {k}: {err[-3000:]}")
    out = dict(parts[0], classes={}, refused_valid={})
    for key in ("sequences", "calls", "refused", "parsed"):
        out[key] = sum(p[key] for p in parts)
    out["seconds"] = max(p["seconds"] for p in parts)
    out["work"] = max(p["work"] for p in parts)
    out["slowest"] = max((p["slowest"] for p in parts), key=lambda d: d["seconds"])
    for p in parts:
        for label, k in p["refused_valid"].items():
            out["refused_valid"][label] = out["refused_valid"].get(label, 0) + k
        for key, cls in p["classes"].items():
            old = out["classes"].setdefault(key, cls)
            if old is not cls:
                count = old["count"] + cls["count"]
                out["classes"][key] = min(old, cls, key=lambda c: len(c["minimal"]))
                out["classes"][key]["count"] = count
    out["failures"] = sum(c["count"] for c in out["classes"].values())
    out["stderr"] = "\n".join(stderr)
    return out


def report(out):
    """The summary as text: counts, then one minimal reproducer per failure class."""
    lines = [f"{out['model']} (FMI {out.get('fmi', '2.0')}, seed {out['seed']}): "
             f"{out['sequences']} sequences, "
             f"{out['calls']} calls, {out['refused']} refused, {out['failures']} failing "
             f"sequences in {len(out['classes'])} classes, {out['seconds']:.1f} s; "
             f"{out['parsed']} corrupted native states got past the checksum",
             f"  refused although valid to the model: {out['refused_valid'] or 'none'}",
             f"  slowest call: {out['slowest']['seconds']:.3f} s ({out['slowest'].get('op')}, "
             f"sequence {out['slowest'].get('index')}, call {out['slowest'].get('call')}); most "
             f"work in one call: {out['work']} units (bound {out['bound']})"]
    for key, cls in sorted(out["classes"].items()):
        f = cls["first"]
        lines.append(f"  [{cls['count']}x] {key}: {f.get('detail', '')}\n    first: sequence "
                     f"{f['index']}, call {f.get('call')}; FMU said: {f.get('message') or '-'}; "
                     f"minimal call list:")
        lines += [f"      {json.dumps(op)}" for op in cls["minimal"]]
    if out.get("stderr"):
        lines.append("  the failing workers' stderr (its end):\n" + out["stderr"])
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=MODELS, required=True)
    ap.add_argument("--fmus", type=Path, default=ROOT / "fmus", help="folder with <model>.fmu")
    ap.add_argument("--dir", type=Path, help="an extracted FMU (instead of --fmus)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sequences", type=int, default=500)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--offset", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="seconds one call may take before it counts as a hang")
    ap.add_argument("--shrink", type=float, default=30.0,
                    help="seconds per worker to shrink the failing call lists")
    ap.add_argument("--replay", type=int, help="print sequence REPLAY call by call")
    ap.add_argument("--ops", type=Path, help="replay the JSON call list in this file")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="fmi_fuzz_") as tmp:
        if args.dir is None:
            from fmpy import extract
            args.dir = Path(extract(str(args.fmus / f"{args.model}.fmu"), unzipdir=tmp))
        return command(args)


def command(args):
    """What ``main`` does once the FMU is extracted."""
    if args.worker:
        args.worker.write_text(json.dumps(work(
            args.model, args.dir, args.seed, range(args.offset, args.sequences, args.jobs),
            args.timeout, args.shrink)))
        if SANITIZED:   # the children were leak-checked; the fork server holds its warm instance
            os._exit(0)
        return 0
    if args.replay is not None or args.ops:
        server = Server(args.model, args.dir, args.seed, args.timeout)
        res = server.run_one(args.replay, json.loads(args.ops.read_text()) if args.ops else None)
        for e in res["log"]:
            print(f"{json.dumps(e['op'])} -> {e.get('s', '?')} (model: {e['v']} {e['r']})"
                  + (f": {e['m']}" if e.get("m") else ""))
        print(json.dumps(res["fail"], indent=1) if res["fail"] else "no failure")
        return 1 if res["fail"] else 0
    out = fuzz(args.model, args.dir, args.seed, args.sequences, args.jobs, args.timeout,
               args.shrink)
    print(report(out))
    return 1 if out["failures"] else 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    sys.exit(main())
