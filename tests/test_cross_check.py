"""The FMI cross-check package (issue 12, deliverable 5; issue 18, item 7b): its FMI 2.0 and
FMI 3.0 trees valid by FMPy's own checkers, and every reference reproduced by the import
check, which alone writes ``passed``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import fmpy
import pytest
from fmpy.cross_check.validate_vendor_repo import (validate_cross_check_result, validate_repo,
                                                   validate_test_fmu)

from scenarios import cross_check

ROOT = Path(__file__).resolve().parents[1]
#: FMPy's band check imports scipy.ndimage.filters (deprecated); not ours to fix
pytestmark = pytest.mark.filterwarnings("ignore:Please import:DeprecationWarning")
BLOCKS = ["Excitation", "GrindingCircuit", "FuzzyPrefilter", "Idob", "MpcPrefilter"]
#: FMI version -> the models of its tree (the loop FMUs are FMI 2.0 only)
MODELS = {"2.0": BLOCKS + ["IdobFuzzyLoop", "IdobMpcLoop"], "3.0": BLOCKS}
PLATFORM = {"2.0": "linux64", "3.0": "x86_64-linux"}


def _tamper(ref: Path, column: str) -> None:
    """Add 1e-6 to every value of ``column`` in the reference ``ref``: not what the FMU gives."""
    header, *rows = ref.read_text().splitlines()
    index = header.split(",").index(column)
    tampered = []
    for row in rows:
        values = row.split(",")
        values[index] = repr(float(values[index]) + 1e-6)
        tampered.append(",".join(values))
    ref.write_text("\n".join([header] + tampered) + "\n")


def test_package_valid_and_every_model_passed(native_dir, fmi3_dir, tmp_path):
    out = tmp_path / "cross-check"
    result = subprocess.run([sys.executable, "-m", "scenarios.cross_check", "--fmus",
                             str(native_dir), "--fmi3", str(fmi3_dir), "--out", str(out)],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    # FMPy's walk counts the folders of both trees but reads only the FMI 2.0 ones
    fmu_count, result_count, problems = validate_repo(str(out))
    assert problems == []
    assert fmu_count == result_count == len(MODELS["2.0"]) + len(MODELS["3.0"])
    assert cross_check.validate(out) == []
    for fmi, source in (("2.0", native_dir), ("3.0", fmi3_dir)):
        exported = cross_check.model_dirs(out, fmi=fmi)
        results = cross_check.model_dirs(out, "results", fmi)
        # every FMU of the folder, and no other
        assert sorted(exported) == sorted(p.stem for p in source.glob("*.fmu")) \
            == sorted(MODELS[fmi])
        for model in MODELS[fmi]:
            folder = exported[model]
            assert folder.parts[-6:] == (fmi, "cs", PLATFORM[fmi], "IDOB-FUZZY-cosim", "0.1.0",
                                         model)
            assert results[model].parts[-8:] == (fmi, "cs", PLATFORM[fmi], "FMPy",
                                                 fmpy.__version__, "IDOB-FUZZY-cosim", "0.1.0",
                                                 model)
            for suffix in (".fmu", "_ref.csv", "_ref.opt"):
                assert (folder / f"{model}{suffix}").is_file()
            assert (folder / "ReadMe.md").is_file()
            assert (folder / f"{model}_in.csv").is_file() == (model != "Excitation")
            assert (folder / f"{model}.fmu").read_bytes() == (source / f"{model}.fmu").read_bytes()
            assert (results[model] / "passed").is_file()
            assert (results[model] / f"{model}_out.csv").is_file()
            if fmi == "3.0":             # the validators the walk would call for it
                assert validate_test_fmu(str(folder)) == []
                assert validate_cross_check_result(str(results[model])) == []
                # the FMI 3.0 edition runs the same model code on the same inputs
                twin = cross_check.model_dirs(out)[model]
                assert (folder / f"{model}_ref.csv").read_text() \
                    == (twin / f"{model}_ref.csv").read_text()


def test_fmi3_tree_read_by_folder_validators_not_by_the_walk(fmi3_dir, tmp_path):
    """Why the FMI 3.0 tree is validated per folder: FMPy's walk passes a broken one."""
    out = tmp_path / "cross-check"
    cross_check.export(fmi3_dir, out, verbose=False, fmi="3.0")
    ref = cross_check.model_dirs(out, fmi="3.0")["Idob"] / "Idob_ref.csv"
    header, rest = ref.read_text().split("\n", 1)
    ref.write_text(header.replace("d_hat", "no_such_variable") + "\n" + rest)
    assert validate_repo(str(out))[2] == []
    problems = cross_check.validate(out)
    assert len(problems) == 1 and "no_such_variable" in problems[0] and str(ref) in problems[0]


def test_passed_only_when_reproduced(native_dir, fmi3_dir, tmp_path):
    out = tmp_path / "cross-check"
    cross_check.export(native_dir, out, verbose=False)
    cross_check.export(fmi3_dir, out, verbose=False, fmi="3.0")
    assert all(cross_check.import_check(out, verbose=False).values())   # every passed written
    _tamper(cross_check.model_dirs(out)["Idob"] / "Idob_ref.csv", "u")
    _tamper(cross_check.model_dirs(out, fmi="3.0")["MpcPrefilter"] / "MpcPrefilter_ref.csv", "u02")
    outcome = cross_check.import_check(out, verbose=False)
    tampered = [("2.0", "Idob"), ("3.0", "MpcPrefilter")]
    assert sorted(outcome) == sorted((fmi, m) for fmi, models in MODELS.items() for m in models)
    assert [key for key, ok in outcome.items() if not ok] == tampered
    for fmi, models in MODELS.items():
        results = cross_check.model_dirs(out, "results", fmi)
        for model in models:             # the stale passed of a tampered one is gone
            assert (results[model] / "passed").is_file() == ((fmi, model) not in tampered)


def test_missing_fmu_named_before_anything_is_written(native_dir, fmi3_dir, tmp_path):
    partial = tmp_path / "fmi3"
    partial.mkdir()
    for model in BLOCKS[:-1]:
        (partial / f"{model}.fmu").symlink_to(fmi3_dir / f"{model}.fmu")
    out = tmp_path / "cross-check"
    result = subprocess.run([sys.executable, "-m", "scenarios.cross_check", "--fmus",
                             str(native_dir), "--fmi3", str(partial), "--out", str(out)],
                            capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr == (f"python -m scenarios.cross_check: {partial / 'MpcPrefilter.fmu'} "
                             f"not found; run python build_fmus.py\n")
    assert not out.exists()
