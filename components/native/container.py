"""The whole IDOB-FUZZY loop as one FMU: ``IdobFuzzyLoop.fmu`` (issue 12, deliverable 4).

A container FMU, built with FMPy's container (:func:`fmpy.container_fmu.cli.create_container_fmu`),
of the six native instances of :data:`components.system.FUZZY_LOOP` (excitation, plant,
fuzzy1, fuzzy2, idob1, idob2). FMPy's container runtime (a Rust library shipped in FMPy for
linux64, win64 and darwin64) loads the nested native FMUs from ``resources/``, so the loop
needs no Python either. Chosen over ``fmu_manipulation_toolbox`` because it is already a
dependency, it is the one the issue names first and its FMI 2.0 runtime does all this loop needs.
One limit of FMPy 0.3.32: for FMI 2.0 it copies both of its macOS builds to
``binaries/darwin64/``, the x86_64 one last, so the container's darwin64 binary is x86_64
only (Apple silicon runs it in an x86_64 host, under Rosetta).

Interface, as a vendor-tool user drops it in:

- inputs ``r1, r2`` (set points, to ``fuzzy<i>.r``) and ``d_in1, d_in2, d_out1, d_out2``
  (disturbances, to the plant's inputs of the same names);
- outputs ``y1, y2`` (the plant's true outputs), ``u1, u2`` (the Idobs' ``u``, the plant
  inputs) and ``d_hat1, d_hat2``;
- parameters ``alpha1, alpha2``, the fuzzy gains ``GE1, GCE1, GU1, GE2, GCE2, GU2``, the
  nominal model each Idob is designed on (``nominal_g11_K`` ... ``nominal_g22_delay``) and
  the measurement noise ``n1_noise_std, n2_noise_std``. Start values are those of
  :func:`components.system.loop_parameters` (the paper's case).

The Excitation instance stays inside, but only as the loop's sensor: its noise outputs
``n1, n2`` feed the plant. Its set point and disturbance outputs are left unconnected, since
a container input and a connection cannot drive the same input.

How the runtime steps (FMPy's ``container-fmu/src/lib.rs``): ``doStep`` steps every instance
over ``[t, t + H]`` with the inputs they hold, then runs the connections one by one in the
order of ``container.json`` (get the source, set the target). The connections are written in
the Gauss-Seidel order of :func:`components.schedule.gauss_seidel_schedule`, so each one
reads outputs already updated by the ones before it: inside the container the loop is the
master's ``"gauss-seidel"`` mode. A container input is set straight into its instance and
is not propagated further until the next ``doStep``. The declared output dependencies say
so: ``y<i>`` depends on ``d_out<i>`` (the plant feeds it through), the rest on no input.
So an input that changes feeds the fuzzy block and the Idob one step later than in the master
(``r`` through ``fuzzy.u0 -> idob.u0``, ``d_out`` through ``y_meas``). ``d_in`` goes into the
plant's state only, so the paper's Fig. 6 case is exactly the Gauss-Seidel master.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import uuid
from pathlib import Path

import attrs

from ..atomic import atomic_path
from ..system import FUZZY_LOOP, loop_parameters

__all__ = ["MODEL_NAME", "STEP_SIZE", "INPUTS", "OUTPUTS", "parameter_map", "internal_connections",
           "build_container"]

MODEL_NAME = "IdobFuzzyLoop"
#: the container's fixed internal step (the loop's communication step H, in s)
STEP_SIZE = 0.1
#: container input -> the instance inputs it drives
INPUTS = {"r1": ("fuzzy1.r",), "r2": ("fuzzy2.r",),
          **{f"{d}{i}": (f"plant.{d}{i}",) for d in ("d_in", "d_out") for i in (1, 2)}}
#: container output -> the instance output it reads
OUTPUTS = {"y1": "plant.y1", "y2": "plant.y2", "u1": "idob1.u", "u2": "idob2.u",
           "d_hat1": "idob1.d_hat", "d_hat2": "idob2.d_hat"}
#: loop connections kept inside the container (the Excitation drives only the noise)
KEPT_FROM_EXCITATION = ("excitation.n1", "excitation.n2")


def parameter_map() -> dict[str, tuple[str, float]]:
    """Container parameter -> (``"instance.parameter"``, start value from :func:`loop_parameters`)."""
    values = loop_parameters()
    out = {}
    for i in (1, 2):
        out[f"alpha{i}"] = (f"idob{i}.alpha", values[f"idob{i}"]["alpha"])
        for gain in ("GE", "GCE", "GU"):
            out[f"{gain}{i}"] = (f"fuzzy{i}.{gain}", values[f"fuzzy{i}"][gain])
    for i in (1, 2):
        for field in ("K", "zero", "T1", "T2", "delay"):
            out[f"nominal_g{i}{i}_{field}"] = (f"idob{i}.{field}", values[f"idob{i}"][field])
    for i in (1, 2):
        out[f"n{i}_noise_std"] = (f"excitation.n{i}_noise_std", 0.0)
    return out


def _dependencies(md) -> dict[str, list[str]]:
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    return {u.variable.name: (list(inputs) if u.dependencies is None else
                              [d.name for d in u.dependencies if d.causality == "input"])
            for u in md.outputs}


def internal_connections(descriptions: dict) -> list[tuple[str, str]]:
    """The loop's connections kept inside the container, in Gauss-Seidel order.

    Parameters
    ----------
    descriptions : dict
        instance name -> its FMPy ``ModelDescription``.
    """
    from ..schedule import gauss_seidel_schedule
    kept = [(s, t) for s, t in FUZZY_LOOP.connections
            if not s.startswith("excitation.") or s in KEPT_FROM_EXCITATION]
    names = list(FUZZY_LOOP.instances)
    schedule = gauss_seidel_schedule(
        names, {n: _dependencies(descriptions[n]) for n in names},
        {n: [v.name for v in descriptions[n].modelVariables if v.causality == "input"]
         for n in names}, kept)
    ordered = [(source, f"{a.instance}.{variable}") for a in schedule if a.kind == "set"
               for variable, source in zip(a.variables, a.sources)]
    assert sorted(ordered) == sorted(kept), "every kept connection is scheduled once"
    return ordered


def _model_description(descriptions: dict, token: str):
    """The container's ``ModelDescription`` and its variable -> [(instance, variable)] mappings."""
    from fmpy.model_description import (CoSimulation, DefaultExperiment, ModelDescription,
                                        ModelVariable, Unknown)

    def find(path):
        instance, name = path.split(".", 1)
        return instance, next(v for v in descriptions[instance].modelVariables if v.name == name)

    # value reference 0 is the container's time (FMPy's runtime answers it itself)
    variables = [ModelVariable(name="time", type="Real", causality="independent",
                               variability="continuous", description="simulation time in s")]
    mappings = []
    for name, (target, start) in parameter_map().items():
        instance, v = find(target)
        variables.append(ModelVariable(
            name=name, type="Real", causality="parameter", variability=v.variability,
            initial="exact", start=repr(float(start)),
            description=f"{instance}.{v.name}: {v.description}"))
        mappings.append((variables[-1], [find(target)]))
    for name, targets in INPUTS.items():
        instance, v = find(targets[0])
        variables.append(ModelVariable(name=name, type="Real", causality="input",
                                       variability="continuous", start="0.0",
                                       description=f"to {', '.join(targets)}: {v.description}"))
        mappings.append((variables[-1], [find(t) for t in targets]))
    outputs = []
    for name, source in OUTPUTS.items():
        instance, v = find(source)
        variables.append(ModelVariable(name=name, type="Real", causality="output",
                                       variability="continuous", initial="calculated",
                                       description=f"{source}: {v.description}"))
        mappings.append((variables[-1], [(instance, v)]))
        fed = _dependencies(descriptions[instance])[v.name]
        outputs.append((variables[-1], [w for w in variables if w.causality == "input"
                                        and any(t == f"{instance}.{f}" for f in fed
                                                for t in INPUTS[w.name])]))
    md = ModelDescription(
        fmiVersion="2.0", modelName=MODEL_NAME, instantiationToken=token,
        description="The IDOB-FUZZY closed loop of the grinding circuit (six native FMUs in "
                    "FMPy's container)", generationTool="IDOB-FUZZY-cosim (fmpy.container_fmu)",
        variableNamingConvention="flat",
        coSimulation=CoSimulation(modelIdentifier="container_fmu", needsExecutionTool=False,
                                  canHandleVariableCommunicationStepSize=True,
                                  fixedInternalStepSize=STEP_SIZE),
        defaultExperiment=DefaultExperiment(startTime="0.0", stopTime="1000.0",
                                            stepSize=repr(STEP_SIZE)))
    md.modelVariables.extend(variables)
    md.outputs.extend(Unknown(variable=v, dependencies=deps, dependenciesKind=None)
                      for v, deps in outputs)
    md.initialUnknowns.extend(Unknown(variable=v, dependencies=deps) for v, deps in outputs)
    return md, mappings


def build_container(native_dir: Path, dest: Path | None = None, validate: bool = True,
                    verbose: bool = True) -> Path:
    """Build ``IdobFuzzyLoop.fmu`` from the native FMUs in ``native_dir``.

    Parameters
    ----------
    native_dir : Path
        Folder with ``Excitation.fmu``, ``GrindingCircuit.fmu``, ``FuzzyPrefilter.fmu`` and
        ``Idob.fmu`` (native).
    dest : Path, optional
        The container's path; ``<native_dir>/IdobFuzzyLoop.fmu`` by default.
    validate : bool
        Run ``fmpy.validation.validate_fmu`` on it.
    verbose : bool
        Print one line.

    Returns
    -------
    Path
        The container, written atomically.

    Raises
    ------
    FileNotFoundError
        If a native FMU is missing.
    RuntimeError
        If ``validate_fmu`` reports a problem.
    """
    from fmpy import read_model_description
    from fmpy.container_fmu import Configuration
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Connection

    native_dir = Path(native_dir)
    dest = Path(dest) if dest is not None else native_dir / f"{MODEL_NAME}.fmu"
    fmus = {n: native_dir / f"{kind}.fmu" for n, kind in FUZZY_LOOP.instances.items()}
    missing = sorted(str(p) for p in fmus.values() if not p.is_file())
    if missing:
        raise FileNotFoundError(f"native FMUs not found: {missing}")
    descriptions = {n: read_model_description(str(p)) for n, p in fmus.items()}
    digest = hashlib.sha256()
    for n, p in fmus.items():
        digest.update(n.encode() + p.read_bytes())
    digest.update(Path(__file__).read_bytes())
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, digest.hexdigest())) + "}"
    md, mappings = _model_description(descriptions, token)
    components = {n: Component(name=n, filename=p, modelDescription=descriptions[n])
                  for n, p in fmus.items()}

    def variable(path):
        instance, name = path.split(".", 1)
        v = next(v for v in descriptions[instance].modelVariables if v.name == name)
        # FMPy 0.3.32 writes a connection's type as given, and its runtime wants "Float64"
        return components[instance], attrs.evolve(v, type="Float64")

    connections = []
    for source, target in internal_connections(descriptions):
        (src, src_v), (dst, dst_v) = variable(source), variable(target)
        connections.append(Connection(startElement=src, startConnectors=[src_v],
                                      endElement=dst, endConnectors=[dst_v]))
    config = Configuration(
        parallelDoStep=False, modelDescription=md, components=list(components.values()),
        connections=connections,
        variableMappings=_Mappings([(v, [(components[i], w) for i, w in targets])
                                    for v, targets in mappings]))
    with tempfile.TemporaryDirectory(prefix="idobfuzzy_container_") as tmp:
        unzipdir = Path(tmp) / "unzipped"
        unzipdir.mkdir()
        built = Path(tmp) / f"{MODEL_NAME}.fmu"
        create_container_fmu(config, unzipdir, built)
        if validate:
            from fmpy.validation import validate_fmu
            problems = validate_fmu(str(built))
            if problems:
                raise RuntimeError(f"validate_fmu found problems in {MODEL_NAME}.fmu:\n"
                                   + "\n".join(problems))
        with atomic_path(dest) as part:
            shutil.copyfile(built, part)
    if verbose:
        print(f"built {dest} (FMPy container of {len(fmus)} native instances; "
              f"validate_fmu: {'no problem' if validate else 'skipped'})")
    return dest


class _Mappings:
    """An ordered container variable -> mappings table (``write_configuration`` calls ``items``)."""

    def __init__(self, pairs):
        self._pairs = list(pairs)

    def items(self):
        return iter(self._pairs)
