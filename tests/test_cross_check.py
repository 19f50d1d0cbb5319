"""The FMI cross-check package (issue 12, deliverable 5): valid by FMPy's own checker,
and every reference reproduced by the import check, which alone writes ``passed``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.cross_check.validate_vendor_repo import validate_repo

from scenarios import cross_check

ROOT = Path(__file__).resolve().parents[1]
#: FMPy's band check imports scipy.ndimage.filters (deprecated); not ours to fix
pytestmark = pytest.mark.filterwarnings("ignore:Please import:DeprecationWarning")
MODELS = ["Excitation", "GrindingCircuit", "FuzzyPrefilter", "Idob", "IdobFuzzyLoop"]


def test_package_valid_and_every_model_passed(native_dir, tmp_path):
    out = tmp_path / "cross-check"
    result = subprocess.run([sys.executable, "-m", "scenarios.cross_check", "--fmus",
                             str(native_dir), "--out", str(out)],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    fmu_count, result_count, problems = validate_repo(str(out))
    assert problems == [] and fmu_count == result_count == len(MODELS)
    exported, results = cross_check.model_dirs(out), cross_check.model_dirs(out, "results")
    assert sorted(exported) == sorted(MODELS)
    for model in MODELS:
        folder = exported[model]
        assert folder.parts[-6:] == ("2.0", "cs", "linux64", "IDOB-FUZZY-cosim", "0.1.0", model)
        for suffix in (".fmu", "_ref.csv", "_ref.opt"):
            assert (folder / f"{model}{suffix}").is_file()
        assert (folder / "ReadMe.md").is_file()
        assert (folder / f"{model}_in.csv").is_file() == (model != "Excitation")
        assert (folder / f"{model}.fmu").read_bytes() == (native_dir / f"{model}.fmu").read_bytes()
        assert (results[model] / "passed").is_file()
        assert (results[model] / f"{model}_out.csv").is_file()


def test_passed_only_when_reproduced(native_dir, tmp_path):
    out = tmp_path / "cross-check"
    cross_check.export(native_dir, out, verbose=False)
    ref = cross_check.model_dirs(out)["Idob"] / "Idob_ref.csv"
    lines = ref.read_text().splitlines()
    header, rows = lines[0], lines[1:]
    names = header.split(",")
    column = names.index("u")
    tampered = []
    for row in rows:                                  # a reference the FMU does not give
        values = row.split(",")
        values[column] = repr(float(values[column]) + 1e-6)
        tampered.append(",".join(values))
    ref.write_text("\n".join([header] + tampered) + "\n")
    outcome = cross_check.import_check(out, verbose=False)
    assert outcome.pop("Idob") is False and all(outcome.values())
    results = cross_check.model_dirs(out, "results")
    assert not (results["Idob"] / "passed").exists()
    assert (results["Excitation"] / "passed").is_file()
