"""Plant files (components/plant_file.py) and the design command (components/design.py):
the shipped plants read as published, both element forms give one model, every bad file
is refused naming the file, the key and the rule, and the paper's plant gives today's
recommendation table while another plant's loop analysis is said to be missing."""

from __future__ import annotations

import numpy as np
import pytest

from components.design import main, polynomial
from components.plant_file import PLANTS, PlantFileError, load_plant
from components.runtime.idob_design import design_eq1, design_idob
from components.runtime.plant import NOMINAL, REAL

#: Wood and Berry (1973), as the issue states it: K, T1, delay per element
WOOD_BERRY = {"g11": (12.8, 16.7, 1.0), "g12": (-18.9, 21.0, 3.0),
              "g21": (6.6, 10.9, 7.0), "g22": (-19.4, 14.4, 3.0)}


def test_the_grinding_circuit_file_is_the_papers_two_matrices():
    plant = load_plant(PLANTS / "grinding_circuit.toml")
    assert plant.paper_parameters("nominal") == NOMINAL
    assert plant.paper_parameters("real") == REAL
    assert plant.spread == 0.1 and plant.name == "grinding_circuit"


@pytest.mark.parametrize("element, values", WOOD_BERRY.items())
def test_the_wood_berry_file_is_the_published_column(element, values):
    K, T1, delay = values
    e = load_plant(PLANTS / "wood_berry.toml").nominal[element]
    assert (e.num, e.den, e.delay) == ((K,), (T1, 1.0), delay)
    assert e.gain == K


def test_the_third_file_needs_the_coefficient_form():
    plant = load_plant(PLANTS / "complex_rhp_third_order.toml")
    g11, g22 = plant.nominal["g11"], plant.nominal["g22"]
    assert g11.parameters is None and g22.parameters is None
    zeros = np.roots(g11.num)
    assert np.all(zeros.real > 0) and np.all(zeros.imag != 0)         # a complex RHP pair
    assert len(g11.den) == len(g22.den) == 4                             # third-order lags
    assert np.all(np.roots(g22.den).real < 0) and np.any(np.roots(g22.den).imag != 0)


@pytest.mark.parametrize("name", ["g11", "g22"])
def test_both_forms_of_the_papers_elements_give_the_same_filters(tmp_path, name):
    p = NOMINAL[name]
    num = np.polymul([p.K * p.zero, p.K], [1.0])
    den = np.polymul([p.T1, 1.0], [p.T2, 1.0])
    text = (PLANTS / "grinding_circuit.toml").read_text()
    start = text.index(f"[nominal.{name}]")
    end = text.index("\n\n", start)
    text = text[:start] + (f"[nominal.{name}]\nnum = {num.tolist()}\nden = {den.tolist()}\n"
                           f"delay = {p.delay}") + text[end:]
    (tmp_path / "coefficients.toml").write_text(text)
    e = load_plant(tmp_path / "coefficients.toml").nominal[name]
    a = design_eq1(e.num, e.den, e.delay, 7.0)
    b = design_idob(p.K, p.zero, p.T1, p.T2, p.delay, 7.0)
    for field in ("fy_num", "fy_den", "fu_num", "fu_den"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=1e-12, atol=0)


GOOD = (PLANTS / "wood_berry.toml").read_text()


def _swap(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


#: a bad file (an edit of wood_berry.toml) -> what the message must name
BAD = [
    ("unstable pole", _swap("K = 12.8\nT1 = 16.7", "num = [12.8]\nden = [-16.7, 1.0]"),
     ["[nominal.g11]", "unstable pole s = 0.0598802 (right half-plane)"]),
    ("imaginary-axis zero", _swap("K = 12.8\nT1 = 16.7", "num = [1.0, 0.0, 4.0]\nden = [1.0, 3.0, 3.0, 1.0]"),
     ["[nominal.g11]", "imaginary axis"]),
    ("zero at the origin", _swap("K = 12.8\nT1 = 16.7", "num = [12.8, 0.0]\nden = [16.7, 1.0, 1.0]"),
     ["[nominal.g11]", "imaginary axis"]),
    ("an integer beyond a double", _swap("K = 12.8", "K = 1" + "0" * 400), ["[nominal.g11] K", "finite"]),
    ("a title that is a number", _swap('title = "Wood-Berry distillation column"', "title = 42"),
     ["title", "must be a string"]),
    ("two inputs of one name", _swap('name = "S"', 'name = "R"'), ["[signals] inputs", "both are named"]),
    ("missing element", _swap("[nominal.g21]\nK = 6.6\nT1 = 10.9\ndelay = 7.0\n", ""),
     ["[nominal]", "'g21' is missing"]),
    ("wrong top-level key", "colour = 'red'\n" + GOOD, ["unknown key 'colour'"]),
    ("wrong element key", _swap("K = 12.8\nT1 = 16.7", "K = 12.8\nT3 = 16.7"),
     ["[nominal.g11]", "unknown key 'T3'"]),
    ("unknown element", GOOD + "\n[nominal.g33]\nK = 1.0\n", ["unknown element 'g33'"]),
    ("both forms", _swap("K = 12.8\nT1 = 16.7", "K = 12.8\nT1 = 16.7\nnum = [12.8]"),
     ["[nominal.g11]", "'K'", "'num'", "both"]),
    ("num without den", _swap("K = 12.8\nT1 = 16.7", "num = [12.8]"),
     ["[nominal.g11]", "'den' is missing"]),
    ("zero diagonal element", _swap("K = 12.8\nT1 = 16.7", "K = 0.0\nT1 = 16.7"),
     ["[nominal.g11]", "must not be zero"]),
    ("relative degree 0 without delay",
     _swap("K = 6.6\nT1 = 10.9\ndelay = 7.0", "num = [1.0, 1.0]\nden = [2.0, 1.0]"),
     ["[nominal.g21]", "relative degree 0"]),
    ("degree above 8", _swap("K = 12.8\nT1 = 16.7", "num = [1.0]\nden = " + str([1.0] * 10)),
     ["[nominal.g11]", "deg D <= 8"]),
    ("a zero element over an unstable den",
     _swap("K = 6.6\nT1 = 10.9\ndelay = 7.0", "num = [0.0]\nden = [2.0, -1.0]"),
     ["[nominal.g21]", "unstable pole s = 0.5"]),     # the plant FMU realises it too
    ("a repeated pole pair on the axis",
     _swap("K = 12.8\nT1 = 16.7", "num = [1.0]\nden = [1.0, 1.0, 2.0, 2.0, 1.0, 1.0]"),
     ["[nominal.g11]", "lies on the imaginary axis"]),  # (s^2 + 1)^2 (s + 1)
    ("negative time constant", _swap("T1 = 16.7", "T1 = -16.7"), ["[nominal.g11] T1", ">= 0"]),
    ("spread of 1", _swap("spread = 0.1", "spread = 1.0"), ["[monte_carlo] spread"]),
    ("a name with a slash", _swap('name = "wood_berry"', 'name = "../x"'), ["name"]),
    ("not TOML", GOOD + "\n[[[", ["not a TOML file"]),
]


@pytest.mark.parametrize("what, text, named", BAD, ids=[b[0] for b in BAD])
def test_a_bad_plant_file_is_refused_naming_the_file_and_the_key(tmp_path, what, text, named):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(PlantFileError) as info:
        load_plant(path)
    message = str(info.value)
    assert str(path) in message, message
    for part in named:
        assert part in message, (what, message)


def test_a_missing_plant_file_is_named(tmp_path):
    with pytest.raises(PlantFileError, match="no such plant file"):
        load_plant(tmp_path / "absent.toml")


@pytest.mark.parametrize("coefficients, text", [
    ([24.0, 21.2, 1.0], "24 s^2 + 21.2 s + 1"), ([1.1, -0.5], "1.1 s - 0.5"),
    ([-6.0, 0.0, 1.5], "-6 s^2 + 1.5"), ([1.0, 0.0], "s"), ([12.8], "12.8"), ([0.0], "0")])
def test_polynomials_print_as_written(coefficients, text):
    assert polynomial(coefficients) == text


def test_the_papers_plant_gives_todays_recommendation_table(capsys, recommendation):
    from components.analysis.recommend import format_table
    assert main([str(PLANTS / "grinding_circuit.toml"), "--outer", "fuzzy"]) == 0
    out = capsys.readouterr().out
    table = recommendation("fuzzy", False)
    assert format_table(table) in out
    assert f"at alpha = {table[0].alpha:.4g} s (recommended for the fuzzy outer loop)" in out
    assert "RHP zeros: 0.454545; relative degree 1; order 1" in out     # g11: 1/2.2


def test_a_coefficient_form_plant_gets_its_idob_design_and_its_own_analysis(capsys):
    """Both outer loops' analyses run on the file's own elements (the MPC's model too, in
    coefficient form), none borrowed."""
    from components.analysis.recommend import format_table, recommend_alpha
    assert main([str(PLANTS / "complex_rhp_third_order.toml")]) == 0
    out = capsys.readouterr().out
    plant = load_plant(PLANTS / "complex_rhp_third_order.toml")
    elements = plant.elements()
    tables = {outer: recommend_alpha(plant=elements, nominal=elements, outer=outer)
              for outer in ("fuzzy", "mpc")}
    for table in tables.values():
        assert format_table(table) in out                # its own table, not the paper's
    text = " ".join(out.split())
    assert "RHP zeros: 0.1+0.2j, 0.1-0.2j; relative degree 1; order 1" in text
    assert "RHP zeros: 0.25; relative degree 2; order 2" in text
    assert f"at alpha = {tables['fuzzy'][0].alpha:.4g} s (recommended for the fuzzy outer " \
        "loop)" in text


def test_wood_berry_is_analysed_on_its_own_model_and_says_what_it_took(capsys):
    """The table is recommend_alpha's on the file's own matrix (the MPC's model follows it:
    tests/test_mpc_analysis.py), its robust bounds against the corners of the file's spread
    (no [real] table), and the command says which settings it took."""
    from components.analysis.recommend import format_table, recommend_alpha
    from components.analysis.robustness import robust_alpha_min
    from components.spread import corners
    assert main([str(PLANTS / "wood_berry.toml"), "--outer", "fuzzy"]) == 0
    out = capsys.readouterr().out
    file = load_plant(PLANTS / "wood_berry.toml")
    column = file.paper_parameters()
    table = recommend_alpha(plant=column, nominal=column, outer="fuzzy",
                            family=file.robust_family())
    assert format_table(table) in out
    for i, row in enumerate(table, start=1):    # margin 0.5 against the eight corners
        g = column[f"g{i}{i}"]
        assert len(corners(g, 0.1)) == 8        # K, T1, delay: zero = T2 = 0 stay 0
        assert row.robust_bound == robust_alpha_min(g, plants=corners(g, 0.1), bound=0.5) > 0
    text = " ".join(out.split())
    assert "the MPC's model is this plant's nominal matrix" in text
    assert "No [real] table: the real plant is the nominal one, and the robust bound is " \
        "taken against the corners of the stated spread" in text
    for i, delay in ((1, 1.0), (2, 3.0)):       # minimum phase, first order: delay + alpha/2
        assert f"predicted ISE of a unit output step: {delay + table[i - 1].alpha / 2:.6g}" \
            in text


@pytest.mark.parametrize("outer", ["fuzzy", "mpc"])
def test_the_coupled_bound_of_a_coefficient_form_plant_separates_the_co_simulations(
        native_dir, outer):
    """On plants/complex_rhp_third_order.toml (its nominal plant, Idobs and MPC model in
    coefficient form, the native FMUs): below the predicted coupled bound (both loops at
    one alpha) the small-signal loop diverges, above it the loop settles, for both outer
    loops."""
    from components.analysis.recommend import recommend_alpha
    from components.cosim.description import loop_system
    from components.cosim.master import simulate
    from components.configure import mpc_model_values
    from components.system import FUZZY_LOOP, MPC_LOOP, loop_parameters
    elements = load_plant(PLANTS / "complex_rhp_third_order.toml").elements()
    bound = recommend_alpha(plant=elements, nominal=elements, outer=outer,
                            equal=True)[0].coupled_bound
    topology = {"fuzzy": FUZZY_LOOP, "mpc": MPC_LOOP}[outer]
    steps = {f"d_out{i}_step_{k}": v for i in (1, 2)
             for k, v in (("amplitude", 0.001), ("time", 10.0))}
    late = {}
    for factor in (0.8, 1.3):
        alpha = factor * bound
        run = simulate(loop_system(native_dir, loop_parameters(
            alpha=(alpha, alpha), nominal=elements, plant_elements=elements,
            excitation=steps, topology=topology, mpc_extra=mpc_model_values(elements)),
            topology), 0.1, 400.0, progress=False)
        late[factor] = max(np.max(np.abs(run[f"plant.y{i}"][-500:])) for i in (1, 2))
    assert late[0.8] > 1.0 and late[1.3] < 1e-3, (bound, late)


def test_the_corners_of_a_spread_are_the_box_of_each_form():
    from components.runtime.plant import RationalElement
    from components.spread import corners, perturbed
    column = load_plant(PLANTS / "wood_berry.toml").paper_parameters()
    g = column["g11"]
    assert perturbed(g, [1.0] * 5) == g
    for corner in corners(g, 0.1):
        assert {round(corner.K / g.K, 12), round(corner.T1 / g.T1, 12),
                round(corner.delay / g.delay, 12)} <= {0.9, 1.1}
        assert corner.zero == corner.T2 == 0.0
    rational = load_plant(PLANTS / "complex_rhp_third_order.toml").nominal["g22"].runtime
    assert isinstance(rational, RationalElement)
    found = corners(rational, 0.1)
    assert len(found) == 8
    for corner in found:                        # the gain, the time scale, the delay
        gain = (corner.num[-1] / corner.den[-1]) / (rational.num[-1] / rational.den[-1])
        scale = corner.den[-2] / rational.den[-2]     # the s coefficient: times f
        assert {round(gain, 12), round(scale, 12), round(corner.delay / rational.delay, 12)} \
            <= {0.9, 1.1}


def test_a_spread_no_alpha_is_robust_against_is_refused_naming_it(tmp_path, capsys):
    text = (PLANTS / "wood_berry.toml").read_text().replace("spread = 0.1", "spread = 0.6")
    wide = tmp_path / "wide.toml"
    wide.write_text(text)
    with pytest.raises(SystemExit):
        main([str(wide), "--outer", "mpc"])
    message = " ".join(capsys.readouterr().err.split())
    assert f"{wide}: loop 1: the robust bound with margin 0.5: |Delta| = 0.6" in message
    assert "against the corners of a stated spread" in message
