"""What the paper's scenarios run on: the paper's plant, or the process of a plant file.

A :class:`PlantSetup` holds the plant, the nominal model the Idobs and the MPC's model are
designed on, the fuzzy gains, and the alphas the cases run. :data:`PAPER_SETUP` is the
paper's plant with today's settings (every scenario's default, so the golden report is
unchanged). :func:`setup_for` derives the settings of any plant file, never taking
another plant's (issue 16, DESIGN 13):

- the Idobs: the file's nominal ``g11`` and ``g22``; the plant: its real matrix (its
  nominal one without a ``[real]`` table);
- the alphas: for each outer loop the one alpha both loops share that the design
  analysis recommends (:func:`components.analysis.recommend.recommend_alpha`,
  ``equal=True``), rounded up to two significant digits; the measurement-noise
  scenario's alpha "below the bound" is half that loop's predicted coupled bound,
  rounded down;
- the MPC's model: the nominal matrix, each element in its own form; its T, horizons and
  weights are the paper's;
- the fuzzy gains: only gains tuned on this plant (``--gains``, a result of ``idobfuzzy
  tune --plant``, checked by :func:`components.configure.read_gains`); without them the
  IDOB-FUZZY schemes do not run. The span-2 fuzzy PI never runs on another plant (its
  gains were tuned on the paper's).

A scheme that does not run is named in :attr:`PlantSetup.not_run` with the reason, which
the command prints and the plant's report states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

import numpy as np

from components.loops import IDOB_MPC_ALPHA
from components.runtime.fuzzy_pi import DEFAULT_GAINS
from components.runtime.idob import DEFAULT_ALPHA
from components.runtime.plant import NOMINAL, REAL, element_transfer_function

__all__ = ["PlantSetup", "PAPER_SETUP", "setup_for", "round_up", "round_down",
           "signal_labels", "add_plant_options", "plant_setup_of"]


@dataclass(frozen=True)
class PlantSetup:
    """The plant a scenario runs on and the settings of its schemes (module docstring).

    Attributes
    ----------
    name, title : str
        The plant's name (``results/<name>/`` under ``--plant``) and title.
    paper : bool
        Whether this is the paper's plant (only then are the paper's claims checked).
    nominal : mapping
        ``g11 .. g22`` -> the nominal elements (the Idobs take the diagonal).
    real : mapping or None
        The plant's elements; ``None``: the plant FMU's defaults (the paper's real plant).
    gains : mapping or None
        The fuzzy gains; ``None`` with ``"fuzzy"`` in :attr:`not_run`.
    recommended : mapping
        ``"fuzzy"``, ``"mpc"`` -> the one alpha of the set-point scenario's cases, and on a
        plant other than the paper's the one alpha every case runs (:meth:`alphas`).
    below_bound : mapping
        ``"fuzzy"``, ``"mpc"`` -> the measurement-noise scenario's alpha below the bound.
    mpc_model : mapping or None
        The MpcPrefilter's model parameters; ``None``: its defaults (the paper's nominal).
    not_run : mapping
        Scheme key -> why it does not run on this plant.
    settings : tuple of str
        Where each setting came from, as sentences.
    labels : mapping
        ``y1 y2 u1 u2 d1 d2`` -> the figures' axis labels (:func:`signal_labels`).
    analysis : mapping
        ``"fuzzy"``, ``"mpc"`` -> the design analysis's table of the one shared alpha
        (:func:`components.analysis.recommend.format_table`), for the plant's report.
    spread : float
        The Monte Carlo study's default spread (the plant file's ``[monte_carlo]``, else 0.1).
    bounds : mapping
        ``"fuzzy"``, ``"mpc"`` -> the coupled loop's predicted bound with one alpha for both
        loops (the alpha sweep's prediction); empty for the paper's plant, whose sweep
        computes its own.
    """

    name: str
    title: str
    paper: bool
    nominal: Mapping
    real: Mapping | None
    gains: Mapping | None
    recommended: Mapping[str, float] = field(default_factory=dict)
    below_bound: Mapping[str, float] = field(default_factory=dict)
    mpc_model: Mapping | None = None
    not_run: Mapping[str, str] = field(default_factory=dict)
    settings: tuple[str, ...] = ()
    labels: Mapping[str, str] = field(default_factory=dict)
    analysis: Mapping[str, str] = field(default_factory=dict)
    spread: float = 0.1
    bounds: Mapping[str, float] = field(default_factory=dict)

    def alphas(self, scheme) -> tuple[float, ...]:
        """The Idob alphas the cases of ``scheme`` (a :class:`scenarios.schemes.Scheme`) run:
        the paper's own on the paper's plant, else the plant's recommended alpha."""
        return scheme.alphas if self.paper else (self.recommended[scheme.key],)

    def runs(self, scheme: str) -> bool:
        """Whether the scheme ``scheme`` (a key of :data:`scenarios.schemes.SCHEMES`) runs."""
        return scheme not in self.not_run

    def check_runs(self, schemes) -> None:
        """Raise ``ValueError`` naming the first of ``schemes`` that does not run here, and
        why."""
        refused = [scheme for scheme in schemes if not self.runs(scheme)]
        if refused:
            raise ValueError(f"{refused[0]} does not run on {self.name}: "
                             f"{self.not_run[refused[0]]}")

    def loop_kwargs(self, scheme: str, plant: str = "real") -> dict:
        """The :func:`~components.system.loop_parameters` arguments of ``scheme`` on the
        ``plant`` (``"real"`` or ``"nominal"``) matrix.

        Raises
        ------
        ValueError
            If ``scheme`` does not run on this plant (the reason is in the message).
        """
        self.check_runs([scheme])
        elements = {"real": self.real, "nominal": self.nominal}[plant]
        kwargs = {"nominal": self.nominal, "plant_elements": elements}
        if scheme == "fuzzy":
            kwargs["gains"] = self.gains
        if scheme == "mpc" and self.mpc_model is not None:
            kwargs["mpc_extra"] = dict(self.mpc_model)
        return kwargs

    def static_gain(self) -> np.ndarray:
        """``G(0)`` of the real plant, as the scenarios' input equivalents take it."""
        real = REAL if self.real is None else self.real
        gain = {}
        for name, element in real.items():
            num, den, _ = element_transfer_function(element)
            gain[name] = float(num[-1] / den[-1])
        return np.array([[gain["g11"], gain["g12"]], [gain["g21"], gain["g22"]]])


def signal_labels(inputs, outputs) -> dict[str, str]:
    """The axis labels of a process's signals: ``"y1 <name> deviation (<unit>)"`` ...

    Parameters
    ----------
    inputs, outputs : two :class:`components.plant_file.Signal` each
    """
    labels = {}
    for kind, signals in (("u", inputs), ("y", outputs)):
        for i, signal in enumerate(signals, start=1):
            unit = f" ({signal.unit})" if signal.unit else ""
            labels[f"{kind}{i}"] = f"{kind}{i} {signal.name} deviation{unit}"
            if kind == "u":
                labels[f"d{i}"] = f"disturbance in the u{i} channel{unit}"
    return labels


#: the paper's plant with the settings every scenario ran before plant files (its units
#: are the usual ones of the grinding-circuit model: the paper prints none)
PAPER_SETUP = PlantSetup("grinding_circuit", "the paper's ball-mill grinding circuit", True,
                         NOMINAL, None, DEFAULT_GAINS,
                         recommended={"fuzzy": DEFAULT_ALPHA, "mpc": IDOB_MPC_ALPHA},
                         below_bound={"fuzzy": 4.0, "mpc": 4.0},
                         settings=("the paper's plant and settings (section 5)",),
                         labels={"y1": "y1 product particle size deviation (%)",
                                 "y2": "y2 circulating load deviation (t/h)",
                                 "u1": "u1 fresh ore feed rate deviation (t/h)",
                                 "u2": "u2 dilution water flow deviation (m³/h)",
                                 "d1": "disturbance in the u1 channel (t/h)",
                                 "d2": "disturbance in the u2 channel (m³/h)"})


def round_up(value: float, digits: int = 2) -> float:
    """``value > 0`` rounded up to ``digits`` significant digits (2.99 -> 3.0, 0.261 -> 0.27)."""
    scale = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return float(round(math.ceil(round(value / scale, 9)) * scale, 12))


def round_down(value: float, digits: int = 2) -> float:
    """``value > 0`` rounded down to ``digits`` significant digits (0.995 -> 0.99)."""
    scale = 10.0 ** (math.floor(math.log10(value)) - digits + 1)
    return float(round(math.floor(round(value / scale, 9)) * scale, 12))


def setup_for(plant, gains: Mapping | None = None) -> PlantSetup:
    """The settings of the scenarios on the process of a plant file (module docstring).

    Parameters
    ----------
    plant : components.plant_file.Plant
    gains : mapping, optional
        Fuzzy gains tuned on ``plant`` (:func:`components.configure.read_gains`).

    Returns
    -------
    PlantSetup
        For the paper's plant :data:`PAPER_SETUP` (named after the file, with ``gains``
        if given); otherwise the derived settings.
    """
    from components.analysis.recommend import format_table, recommend_alpha
    from components.configure import fuzzy_gains_missing, mpc_model_values
    from components.design import is_paper_plant
    if is_paper_plant(plant):
        return replace(PAPER_SETUP, name=plant.name, title=plant.title,
                       gains=DEFAULT_GAINS if gains is None else gains)
    nominal, real = plant.elements("nominal"), plant.elements("real")
    not_run = {"fuzzy_span2": "its gains (SPAN2_GAINS) were tuned on the paper's plant"}
    if gains is None:
        not_run["fuzzy"] = fuzzy_gains_missing(plant)
    settings = [f"the Idobs' and the MPC's model: the nominal matrix of {plant.path}",
                plant.robust_source()]
    recommended, below, analysis, bounds = {}, {}, {}, {}
    family = plant.robust_family()
    for outer in ("fuzzy", "mpc"):
        if outer in not_run:
            continue
        try:
            table = recommend_alpha(plant=real, nominal=nominal, outer=outer, equal=True,
                                    family=family)
        except ValueError as error:
            raise ValueError(f"the design analysis of {plant.name} ({plant.path}): "
                             f"{error}") from None
        analysis[outer] = format_table(table)
        if not max(r.alpha for r in table) > 0.0:
            raise ValueError(f"the design analysis of {plant.name} ({plant.path}) bounds "
                             f"alpha from below by nothing for the {outer} outer loop (every "
                             "bound is 0), so no alpha is recommended: choose it yourself "
                             "with idobfuzzy design --configure and your own table")
        recommended[outer] = round_up(max(r.alpha for r in table))
        bounds[outer] = min(r.coupled_bound for r in table)     # the diagonal's: both equal
        if bounds[outer] > 0.0:        # else the coupled loop is stable at every alpha tried
            below[outer] = round_down(bounds[outer] / 2)
        settings.append(f"{outer}: alpha {recommended[outer]:g} s, the design analysis's one "
                        "alpha for both loops rounded up; " +
                        (f"below the bound: {below[outer]:g} s, half its coupled bound"
                         if outer in below else "no coupled bound, so no case below it"))
    settings.append("the fuzzy gains: tuned on this plant (--gains)" if gains is not None else
                    "the fuzzy gains: none tuned on this plant, so no IDOB-FUZZY scheme runs")
    return PlantSetup(plant.name, plant.title, False, nominal, real, gains, recommended,
                      below, mpc_model_values(nominal), not_run, tuple(settings),
                      signal_labels(plant.inputs, plant.outputs), analysis,
                      0.1 if plant.spread is None else plant.spread, bounds)


def add_plant_options(parser) -> None:
    """``--plant`` and ``--gains`` on a study's parser."""
    parser.add_argument("--plant", type=Path, metavar="PLANT.toml",
                        help="run on this plant file's process (results under <out>/<its "
                             "name>/; settings derived for it: scenarios/plant_setup.py)")
    parser.add_argument("--gains", type=Path, metavar="JSON",
                        help="fuzzy gains tuned on that plant (idobfuzzy tune --plant "
                             "--output); without them no IDOB-FUZZY scheme runs on it")


def plant_setup_of(parser, args) -> PlantSetup:
    """The setup that ``args.plant`` and ``args.gains`` name, checked and announced.

    Without ``--plant`` it is :data:`PAPER_SETUP` and ``args.out`` stays; with it
    ``args.out`` becomes ``<out>/<plant name>`` and the settings and the schemes that do
    not run are printed (the MPC schemes run on every plant). A bad file, bad gains,
    ``--gains`` without ``--plant`` or ``--plant`` with ``--plant-fmu`` end the command
    through ``parser.error``.
    """
    from components.configure import ConfigureError, read_gains
    from components.plant_file import PlantFileError, load_plant
    if args.plant is None:
        if args.gains is not None:
            parser.error("--gains belongs to --plant")
        return PAPER_SETUP
    if getattr(args, "plant_fmu", None) is not None:
        parser.error("--plant and --plant-fmu together are not supported yet: check a "
                     "design against a plant FMU with idobfuzzy design --configure")
    try:
        plant = load_plant(args.plant)
        gains = None if args.gains is None else read_gains(args.gains, plant)
        setup = setup_for(plant, gains)
    except (PlantFileError, ConfigureError, ValueError) as error:
        parser.error(str(error))
    args.out = args.out / setup.name
    print(f"plant: {setup.title} ({plant.path}); " + "; ".join(setup.settings))
    for scheme, why in setup.not_run.items():
        print(f"  not run on {setup.name}: {scheme} ({why})")
    return setup
