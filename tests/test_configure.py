"""The configured loops of a plant file (issue 16: ``idobfuzzy design --configure``).

- The paper's plant: the fuzzy loop at its recommended alphas with ``DEFAULT_GAINS``,
  every parameter in the table, an archive per FMU set.
- Wood-Berry: the MPC loop's Idobs and MPC model are its nominal elements at the MPC
  loop's recommendation; the fuzzy loop is written only with gains tuned on that plant
  (a file naming another plant, or with a GU against the loop direction, is refused).
- A written archive reruns in libcosim as in the master, within 1e-9.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from components import design
from components.analysis.recommend import recommend_alpha
from components.configure import ConfigureError, check_excitation, read_parameter_table
from components.cosim import libcosim
from components.cosim.description import loop_system
from components.cosim.master import simulate
from components.plant_file import DEFAULT_PLANT, PLANTS, load_plant
from components.runtime.fuzzy_pi import DEFAULT_GAINS
from components.runtime.plant import ELEMENTS, FIELDS
from components.system import MPC_LOOP

WOOD_BERRY = PLANTS / "wood_berry.toml"


def _table(path) -> dict[tuple[str, str], str]:
    with open(path, newline="") as handle:
        return {(row["instance"], row["parameter"]): row["value"] for row in csv.DictReader(handle)}


@pytest.fixture(scope="module")
def wood_berry_mpc(tmp_path_factory, fmu_dir):
    """``design plants/wood_berry.toml --configure DIR --outer mpc``: (status, DIR)."""
    folder = tmp_path_factory.mktemp("wb")
    return design.main([str(WOOD_BERRY), "--outer", "mpc", "--configure", str(folder),
                        "--fmus", str(fmu_dir)]), folder


def _gains_file(folder, plant="wood_berry", gu=(0.01, -0.01), ge=1.0, **changes):
    """A tune_gains result for Wood-Berry (its nominal model, span 1, min-max), changed."""
    nominal = load_plant(WOOD_BERRY).paper_parameters("nominal")
    data = {"plant": plant, "gains": {"1": [ge, 2.0, gu[0]], "2": [3.0, 4.0, gu[1]]},
            "output_span": 1, "inference": 0,
            "nominal": {n: [float(getattr(p, f)) for f in FIELDS] for n, p in nominal.items()},
            **changes}
    path = folder / "gains.json"
    path.write_text(json.dumps(data))
    return path


def test_the_paper_plant_gets_its_fuzzy_loop_with_its_own_gains(fmu_dir, tmp_path, capsys,
                                                                recommendation):
    status = design.main([str(DEFAULT_PLANT), "--outer", "fuzzy", "--configure",
                          str(tmp_path), "--fmus", str(fmu_dir)])
    assert status == 0, capsys.readouterr().out
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"grinding_circuit_idob_fuzzy_{k}"
                     for k in ("native.ssp", "parameters.csv", "python.ssp")]
    fuzzy = _table(tmp_path / "grinding_circuit_idob_fuzzy_parameters.csv")
    for i, row in enumerate(recommendation("fuzzy", False), start=1):
        assert float(fuzzy[(f"idob{i}", "alpha")]) == row.alpha
        assert tuple(float(fuzzy[(f"fuzzy{i}", k)]) for k in ("GE", "GCE", "GU")) == \
            DEFAULT_GAINS[i]
    assert float(fuzzy[("excitation", "r2_step_time")]) == 750.0
    assert "DEFAULT_GAINS (tuned on it)" in capsys.readouterr().out


def test_wood_berry_s_mpc_loop_is_designed_on_its_nominal_model(wood_berry_mpc, capsys):
    status, folder = wood_berry_mpc
    assert status == 0
    table = _table(folder / "wood_berry_idob_mpc_parameters.csv")
    plant = load_plant(WOOD_BERRY).paper_parameters("nominal")
    recommended = recommend_alpha(plant=plant, nominal=plant, outer="mpc",
                                  family=load_plant(WOOD_BERRY).robust_family())
    for i, row in enumerate(recommended, start=1):
        assert float(table[(f"idob{i}", "alpha")]) == row.alpha
        assert float(table[(f"idob{i}", "K")]) == plant[f"g{i}{i}"].K
    for name in ELEMENTS:
        for field in ("K", "T1", "delay"):
            value = getattr(plant[name], field)
            assert float(table[("mpc", f"{name}_{field}")]) == value          # the model
            assert float(table[("plant", f"{name}_{field}")]) == value        # no [real]


def test_wood_berry_s_fuzzy_loop_needs_gains_tuned_on_it(tmp_path, capsys, fmu_dir):
    status = design.main([str(WOOD_BERRY), "--outer", "fuzzy", "--configure", str(tmp_path),
                          "--fmus", str(fmu_dir)])
    assert status == design.NOT_ANALYSED
    said = capsys.readouterr().out.replace("\n", " ")
    assert "tune --plant" in said and "wood_berry.toml --output gains.json" in said
    assert not list(tmp_path.iterdir())


def test_tuned_gains_of_the_plant_configure_its_fuzzy_loop(tmp_path, fmu_dir):
    out = tmp_path / "out"
    assert design.main([str(WOOD_BERRY), "--outer", "fuzzy", "--configure", str(out),
                        "--gains", str(_gains_file(tmp_path)), "--fmus", str(fmu_dir)]) == 0
    table = _table(out / "wood_berry_idob_fuzzy_parameters.csv")
    assert float(table[("fuzzy2", "GCE")]) == 4.0 and float(table[("fuzzy1", "GU")]) == 0.01


@pytest.mark.parametrize("changes, refusal", [
    ({"plant": "grinding_circuit"}, "tuned on the plant 'grinding_circuit', not on 'wood_berry'"),
    ({"gu": (-0.01, -0.01)}, "GU of loop 1 is -0.01, but the loop direction of wood_berry is +1"),
    ({"gu": (float("nan"), -0.01)}, "the gains must be finite and GE, GCE > 0"),
    ({"ge": -1.0}, "loop 1 has GE = -1.0"),
    ({"output_span": 2}, "tuned for the fuzzy block with {'output_span': 2, 'inference': 0}"),
    ({"nominal": {}}, "tuned on another nominal g11 (None)"),
    ({"gains": {"1": [1.0, 2.0]}}, "not a result of idobfuzzy tune --output"),
    ({"output_span": True}, "tuned for the fuzzy block with {'output_span': True"),
    ({"nominal": None}, "not a result of idobfuzzy tune --output"),
])
def test_gains_not_tuned_on_the_plant_as_it_is_are_refused(tmp_path, capsys, changes, refusal):
    out = tmp_path / "out"
    with pytest.raises(SystemExit):
        design.main([str(WOOD_BERRY), "--outer", "fuzzy", "--configure", str(out), "--gains",
                     str(_gains_file(tmp_path, **changes))])
    assert refusal in capsys.readouterr().err
    assert not out.exists()


def test_a_gains_file_of_an_older_tune_is_refused_with_what_to_do(tmp_path, capsys):
    path = _gains_file(tmp_path)
    data = json.loads(path.read_text())
    del data["nominal"], data["output_span"], data["inference"]
    path.write_text(json.dumps(data))
    with pytest.raises(SystemExit):
        design.main([str(WOOD_BERRY), "--outer", "fuzzy", "--configure", str(tmp_path / "o"),
                     "--gains", str(path)])
    said = capsys.readouterr().err
    assert "written by an older idobfuzzy tune (no 'nominal')" in said and "again" in said


def test_gains_for_the_mpc_loop_alone_and_missing_fmus_are_refused(tmp_path, capsys, fmu_dir):
    gains = str(_gains_file(tmp_path))
    with pytest.raises(SystemExit):
        design.main([str(WOOD_BERRY), "--outer", "mpc", "--configure", str(tmp_path / "a"),
                     "--gains", gains])
    assert "--gains belongs to --configure of the fuzzy loop" in capsys.readouterr().err
    python_only = tmp_path / "python_only"                  # no native/ folder
    python_only.mkdir()
    for fmu in fmu_dir.glob("*.fmu"):
        (python_only / fmu.name).symlink_to(fmu)
    with pytest.raises(SystemExit, match="nothing written: FMUs not found"):
        design.main([str(WOOD_BERRY), "--outer", "mpc", "--configure", str(tmp_path / "b"),
                     "--fmus", str(python_only)])
    assert not (tmp_path / "b").exists()


def test_a_coefficient_form_plant_s_mpc_loop_is_configured_and_its_fuzzy_loop_not(
        tmp_path, capsys, fmu_dir):
    plant = PLANTS / "complex_rhp_third_order.toml"
    folder = tmp_path / "out"
    status = design.main([str(plant), "--configure", str(folder), "--fmus", str(fmu_dir)])
    out = " ".join(capsys.readouterr().out.split())
    assert status == design.NOT_ANALYSED         # the fuzzy loop, asked for by default
    assert "the IDOB-FUZZY loop of complex_rhp_third_order is not configured: its fuzzy " \
        "gains must be tuned on this plant" in out
    stem = "complex_rhp_third_order_idob_mpc"
    assert sorted(p.name for p in folder.iterdir()) == [f"{stem}_native.ssp",
                                                        f"{stem}_parameters.csv",
                                                        f"{stem}_python.ssp"]
    table = read_parameter_table(folder / f"{stem}_parameters.csv")
    nominal = load_plant(plant).nominal
    for name in ("g11", "g22"):                  # the MPC's model: the file's coefficients
        for i, c in enumerate(nominal[name].den[::-1]):
            assert table["mpc"][f"{name}_den[{9 - i}]"] == table["plant"][f"{name}_den[{9 - i}]"] \
                == c
    runs = [simulate(loop_system(fmu_dir / sub, table, MPC_LOOP), 0.1, 200.0, progress=False)
            for sub in ("", "native")]
    assert np.ptp(runs[0]["plant.y1"]) > 0.05
    for name in runs[0].dtype.names:
        assert np.max(np.abs(runs[1][name] - runs[0][name])) <= 1e-9, name
    gains = _gains_file(tmp_path, plant=load_plant(plant).name)   # Wood-Berry's model
    with pytest.raises(SystemExit):
        design.main([str(plant), "--outer", "fuzzy", "--configure", str(tmp_path / "b"),
                     "--gains", str(gains)])
    assert "the gains were tuned on another nominal g11" in capsys.readouterr().err


def test_a_written_archive_reruns_in_libcosim_as_in_the_master(wood_berry_mpc, native_dir):
    pytest.importorskip("libcosimpy")
    _, folder = wood_berry_mpc
    signals = ["plant.y1", "plant.y2", "idob1.u"]
    stop = 800.0                                     # past the r2 step at 750 s
    cosim = libcosim.run_ssp(folder / "wood_berry_idob_mpc_native.ssp", 0.1, stop, signals,
                             isolated=True)
    written = read_parameter_table(folder / "wood_berry_idob_mpc_parameters.csv")
    assert written["excitation"] == check_excitation()
    assert written["idob1"]["enabled"] is True and isinstance(written["mpc"]["g11_K"], float)
    master = simulate(loop_system(native_dir, written, MPC_LOOP), 0.1, stop, mode="jacobi",
                      progress=False)
    for name in signals:
        assert np.max(np.abs(cosim[name] - master[name][1:])) <= 1e-9, name
    assert np.ptp(cosim["plant.y2"]) > 0.05


@pytest.mark.parametrize("text, reason", [
    ("instance,parameter\nidob1,alpha\n", "KeyError"),
    ("instance,fmu,parameter,value,description\nidob1,Idob,alpha\n", "AttributeError"),
    ("instance,fmu,parameter,value,description\nidob1,Idob,alpha,nan,x\n", "not finite"),
    ("instance,fmu,parameter,value,description\nidob1,Idob,alpha,2,x\nidob1,Idob,alpha,3,x\n",
     "row 3: idob1.alpha is given twice"),
])
def test_a_file_that_is_no_parameter_table_is_refused_by_name(tmp_path, text, reason):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    with pytest.raises(ConfigureError, match="bad.csv: not a parameter table") as refused:
        read_parameter_table(bad)
    assert reason in str(refused.value)
