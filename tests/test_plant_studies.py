"""The paper's scenarios on the process of a plant file (issue 16, "every study on any
plant"; scenarios/plant_setup.py).

Known answers: Wood-Berry's settings are its own (the analysis's alpha rounded up, its
nominal matrix in the Idobs, the plant and the MPC's model, no fuzzy scheme without
gains tuned on it); the paper's plant file gives exactly the paper's cases; ``run_all
--plant plants/wood_berry.toml`` writes ``wood_berry/REPORT.md`` without the paper's
claims, with the alpha sweep (whose predicted bound separates the grid's unstable points
from its stable ones) and the Monte Carlo study around Wood-Berry's own nominal model, and
every archive it kept reruns to its CSV in the master and like the Jacobi master in
libcosim, within 1e-9.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from components.analysis.recommend import recommend_alpha
from components.gains import recorded_model
from components.plant_file import DEFAULT_PLANT, PLANTS, load_plant
from components.runtime.plant import ELEMENTS
from components.system import MPC_LOOP
from scenarios import run_all
from scenarios.paper import (measurement_noise, setpoint_tracking,
                             sinusoidal_input_disturbance, step_output_disturbance)
from scenarios.plant_setup import PAPER_SETUP, round_down, round_up, setup_for
from scenarios.studies import alpha_sweep, monte_carlo

WOOD_BERRY = PLANTS / "wood_berry.toml"
COMPLEX = PLANTS / "complex_rhp_third_order.toml"
SCENARIOS = (step_output_disturbance, sinusoidal_input_disturbance, setpoint_tracking,
             measurement_noise)


@pytest.fixture(scope="module")
def wood_berry():
    return setup_for(load_plant(WOOD_BERRY))


@pytest.mark.parametrize("value, up, down", [
    (2.99, 3.0, 2.9), (0.261, 0.27, 0.26), (23.0, 23.0, 23.0), (0.995, 1.0, 0.99),
    (1234.5, 1300.0, 1200.0)])
def test_rounding_to_two_significant_digits(value, up, down):
    assert round_up(value) == up and round_down(value) == down


def test_wood_berry_s_settings_are_its_own(wood_berry):
    nominal = load_plant(WOOD_BERRY).paper_parameters("nominal")
    table = recommend_alpha(plant=nominal, nominal=nominal, outer="mpc", equal=True,
                            family=load_plant(WOOD_BERRY).robust_family())
    assert wood_berry.recommended == {"mpc": round_up(max(r.alpha for r in table))} \
        == {"mpc": 3.0}
    assert wood_berry.below_bound == {"mpc": round_down(table[0].coupled_bound / 2)}
    assert wood_berry.below_bound["mpc"] < table[0].coupled_bound
    assert set(wood_berry.not_run) == {"fuzzy", "fuzzy_span2"} and not wood_berry.paper
    assert "idobfuzzy tune --plant" in wood_berry.not_run["fuzzy"]
    assert wood_berry.static_gain().tolist() == [[12.8, -18.9], [6.6, -19.4]]
    assert wood_berry.labels["y1"] == "y1 xD deviation (mol %)"
    for module in SCENARIOS:
        cases = module.build(wood_berry).cases
        assert cases and all(c.topology is MPC_LOOP for c in cases)
        for case in cases:
            p = case.parameters
            assert p["idob1"]["K"] == 12.8 and p["idob2"]["K"] == -19.4
            for name in ELEMENTS:               # the model and the plant: the file's matrix
                assert p["mpc"][f"{name}_K"] == p["plant"][f"{name}_K"] == nominal[name].K
                assert p["mpc"][f"{name}_delay"] == nominal[name].delay


def test_the_paper_s_plant_file_gives_the_paper_s_cases():
    setup = setup_for(load_plant(DEFAULT_PLANT))
    assert setup.paper and setup.name == "grinding_circuit"
    assert setup.gains == PAPER_SETUP.gains and setup.labels == PAPER_SETUP.labels
    for module in SCENARIOS:
        ours, papers = module.build(setup).cases, module.build().cases
        assert [(c.key, c.label, c.parameters) for c in ours] == \
            [(c.key, c.label, c.parameters) for c in papers]


def test_the_sweeps_take_wood_berry_s_settings_and_refuse_what_does_not_run(wood_berry,
                                                                           tmp_path):
    drawn = monte_carlo.draw_plant(1, 0, 0.1, wood_berry.nominal)
    assert all(abs(drawn[n].K / wood_berry.nominal[n].K - 1) <= 0.1 for n in ELEMENTS)
    case = monte_carlo.case(0, drawn, "idob_mpc", setup=wood_berry)
    assert case.parameters["plant"]["g11_K"] == drawn["g11"].K
    assert case.parameters["idob1"]["K"] == 12.8 and case.parameters["mpc"]["g11_K"] == 12.8
    assert case.parameters["idob1"]["alpha"] == wood_berry.recommended["mpc"] == 3.0
    point = alpha_sweep.case(2.0, 0.1, "mpc", wood_berry)
    assert point.parameters["plant"]["g22_delay"] == 3.0 and point.parameters["idob2"]["K"] \
        == -19.4
    assert alpha_sweep.predicted_bound("mpc", wood_berry) == wood_berry.bounds["mpc"]
    with pytest.raises(ValueError, match="fuzzy does not run on wood_berry: its fuzzy gains"):
        alpha_sweep.run_sweep(tmp_path, tmp_path / "no_fmus", outers=["fuzzy"],
                              setup=wood_berry)
    with pytest.raises(ValueError, match="fuzzy does not run on wood_berry: its fuzzy gains"):
        monte_carlo.run_monte_carlo(1, out=tmp_path, fmus=tmp_path / "no_fmus",
                                    schemes=("idob_fuzzy",), setup=wood_berry)
    assert not list(tmp_path.iterdir())


def test_a_coefficient_form_plant_runs_its_mpc_schemes_on_its_own_model():
    setup = setup_for(load_plant(COMPLEX))
    assert setup.runs("mpc") and not setup.runs("fuzzy") and not setup.runs("fuzzy_span2")
    assert "its fuzzy gains must be tuned on this plant" in setup.not_run["fuzzy"]
    assert setup.mpc_model["g11_den[6]"] == 100.0 and "g11_K" not in setup.mpc_model
    assert setup.mpc_model["g12_K"] == 0.3           # each element in its own form
    drawn = monte_carlo.draw_plant(1, 3, 0.1, setup.nominal)
    for name in ("g11", "g22"):                 # gain, time scale, delay: D stays stable
        p, q = setup.nominal[name], drawn[name]
        assert 0.9 <= (q.num[-1] / q.den[-1]) / (p.num[-1] / p.den[-1]) <= 1.1
        assert 0.9 <= q.delay / p.delay <= 1.1
        scale = np.roots(p.den)[0] / np.roots(q.den)[0]
        assert 0.9 <= scale.real <= 1.1 and abs(scale.imag) < 1e-9
        assert np.allclose(np.sort_complex(np.roots(q.den) * scale),
                           np.sort_complex(np.roots(p.den)), rtol=1e-9)
        assert np.allclose(np.sort_complex(np.roots(q.num) * scale),
                           np.sort_complex(np.roots(p.num)), rtol=1e-9)
    for case in setpoint_tracking.build(setup).cases:
        assert case.parameters["mpc"]["g22_num[8]"] == case.parameters["plant"][
            "g22_num[8]"] == -6.0
        assert case.parameters["idob2"]["nominal_den[6]"] == 12.0


def test_the_analysis_command_takes_the_plant(capsys):
    from components.analysis import recommend
    from components.analysis.recommend import format_table
    assert recommend.main(["--plant", str(WOOD_BERRY), "--outer", "mpc"]) == 0
    file = load_plant(WOOD_BERRY)
    table = recommend_alpha(plant=file.elements("real"), nominal=file.elements("nominal"),
                            outer="mpc", family=file.robust_family())
    assert format_table(table) in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--gains", "g.json"], "--gains belongs to --plant"),
    (["--plant", str(WOOD_BERRY), "--plant-fmu", "x.fmu"], "--plant and --plant-fmu"),
    (["--plant", "no_such.toml"], "no_such.toml"),
])
def test_a_scenario_refuses_what_it_cannot_run_on_by_name(argv, message, tmp_path, capsys):
    from scenarios.api import scenario_main
    if "--plant-fmu" in argv:
        (tmp_path / "x.fmu").write_bytes(b"")
        argv = [a if a != "x.fmu" else str(tmp_path / "x.fmu") for a in argv]
    with pytest.raises(SystemExit) as stop:
        scenario_main(step_output_disturbance.build, argv + ["--out", str(tmp_path / "r")])
    assert stop.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_run_all_on_wood_berry_writes_its_report_and_its_archives_rerun(fmu_dir, tmp_path):
    pytest.importorskip("libcosimpy")
    from components.cosim import libcosim
    from components.cosim.master import simulate
    from components.cosim.ssp_read import read_ssp
    from components.results import read_csv
    stop = 200.0
    status = run_all.main(["--plant", str(WOOD_BERRY), "--out", str(tmp_path), "--fmus",
                           str(fmu_dir), "--fmu-set", "native", "--stop-time", str(stop)])
    assert status == 0
    report = (tmp_path / "wood_berry" / "REPORT.md").read_text()
    from scenarios.paper import report as report_command      # written again from the runs
    (tmp_path / "wood_berry" / "REPORT.md").unlink()
    assert report_command.main(["--plant", str(WOOD_BERRY), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "wood_berry" / "REPORT.md").read_text() == report
    gains = tmp_path / "gains.json"             # settings the runs did not have: refused
    gains.write_text(json.dumps({
        "plant": "wood_berry", "gains": {"1": [1.0, 2.0, 0.01], "2": [3.0, 4.0, -0.01]},
        "output_span": 1, "inference": 0,
        "nominal": recorded_model(load_plant(WOOD_BERRY).elements("nominal"))}))
    with pytest.raises(SystemExit):
        report_command.main(["--plant", str(WOOD_BERRY), "--gains", str(gains), "--out",
                             str(tmp_path)])
    assert (tmp_path / "wood_berry" / "REPORT.md").read_text() == report
    assert report.startswith("# IDOB on Wood-Berry distillation column")
    assert "not run: IDOB-FUZZY and FUZZY" in report and "**IDOB-MPC against MPC**" in report
    assert "claims against our measurements" not in report
    assert "## Monte Carlo (16 plants" in report and "| IDOB-MPC (exact) |" in report
    sweep = json.loads((tmp_path / "wood_berry" / "alpha_sweep" / "metrics.json").read_text())
    predicted = sweep["mpc"]["predicted_alpha_min"]
    assert sweep["plant"] == "wood_berry" and predicted == setup_for(
        load_plant(WOOD_BERRY)).bounds["mpc"]
    for run in sweep["mpc"]["runs"]:           # the prediction is exact: the MPC is linear
        assert run["stable"] is (run["alpha"] > predicted), run
    study = json.loads((tmp_path / "wood_berry" / "monte_carlo" / "metrics.json").read_text())
    assert study["plant"] == "wood_berry" and study["schemes"] == ["idob_mpc", "mpc"]
    assert study["alphas"] == {"mpc": 3.0}
    archives = sorted((tmp_path / "wood_berry").glob("*/*.ssp"))
    assert len(archives) == 4 + 2 + 3 + 2      # setpoint, the sines, the noise, the steps
    signals = ["plant.y1", "plant.y2", "idob1.u", "idob2.u"]
    for archive in archives:
        kept = read_csv(archive.with_suffix(".csv"))
        system, experiment = read_ssp(archive, tmp_path / "x" / archive.parent.name / archive.stem)
        assert experiment.stop_time == stop
        again = simulate(system, experiment.step_size, stop, progress=False)
        for name in kept.dtype.names:
            assert np.max(np.abs(again[name] - kept[name])) <= 1e-9, (archive, name)
        jacobi = simulate(system, experiment.step_size, stop, mode="jacobi", progress=False)
        cosim = libcosim.run_ssp(archive, experiment.step_size, stop, signals, isolated=True)
        for name in signals:
            assert np.max(np.abs(cosim[name] - jacobi[name][1:])) <= 1e-9, (archive, name)
        assert np.ptp(kept["plant.y1"]) > 0.01, archive
