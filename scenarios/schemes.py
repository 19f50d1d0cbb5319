"""The schemes every paper scenario compares, and the cases that run them.

Three outer loops, each with and without the Idobs:

============  ================================  ====================================
scheme        cases (keys)                      what runs
============  ================================  ====================================
fuzzy         ``idob_fuzzy_alpha<a>``, ``fuzzy``  the paper's fuzzy PI (span 1, min-max,
                                                :data:`~components.runtime.fuzzy_pi.DEFAULT_GAINS`)
mpc           ``idob_mpc_alpha<a>``, ``mpc``      the 2x2 MpcPrefilter (DESIGN 6b, the
                                                seed's defaults) on :data:`MPC_LOOP`
fuzzy_span2   ``idob_fuzzy_span2_alpha<a>``,     the fuzzy PI with full output triangles
              ``fuzzy_span2``                   (``output_span = 2``) and its own gains
                                                :data:`~components.runtime.fuzzy_pi.SPAN2_GAINS`
============  ================================  ====================================

The Idob alphas are :data:`ALPHAS` (15 and 40 s) for both paper schemes;
the MPC loop adds the alpha the design analysis recommends for it
(:data:`MPC_RECOMMENDED_ALPHA`, pinned against
:func:`components.analysis.recommend.recommend_alpha` by a test); the
span-2 variant runs at the default alpha only. These are the settings of the paper's
plant (:data:`~scenarios.plant_setup.PAPER_SETUP`); on the process of a plant file the
cases take that plant's own (``setup``, :func:`scenarios.plant_setup.setup_for`).
"""

from __future__ import annotations

from dataclasses import dataclass

from components.loops import IDOB_MPC_ALPHA
from components.runtime.idob import DEFAULT_ALPHA
from components.system import FUZZY_LOOP, MPC_LOOP, Topology, loop_parameters

from .plant_setup import PAPER_SETUP, PlantSetup
from .runner import Case

__all__ = ["Scheme", "SCHEMES", "ALPHAS", "MPC_RECOMMENDED_ALPHA", "scheme_cases",
           "paper_cases", "scheme_of"]

#: the Idob time constants every paper scenario runs (both loops alike)
ALPHAS = (15.0, 40.0)
#: the IDOB-MPC loop's recommended alpha (:data:`components.loops.IDOB_MPC_ALPHA`, the
#: loop FMU's default too); tests/test_schemes.py checks it against recommend_alpha
MPC_RECOMMENDED_ALPHA = IDOB_MPC_ALPHA


@dataclass(frozen=True)
class Scheme:
    """An outer loop, with the Idobs (``idob_<key>_alpha<a>``) and without (``<key>``).

    Attributes
    ----------
    key : str
        ``"fuzzy"``, ``"mpc"`` or ``"fuzzy_span2"``: the baseline case key.
    label, baseline_label : str
        Legend names with and without the Idobs (``"IDOB-MPC"``, ``"MPC"``).
    topology : Topology
    alphas : tuple of float
        The Idob alphas the paper scenarios run.
    """

    key: str
    label: str
    baseline_label: str
    topology: Topology
    alphas: tuple[float, ...]

    def idob_key(self, alpha: float) -> str:
        """The case key of this scheme with the Idobs at ``alpha``."""
        return f"idob_{self.key}_alpha{alpha:g}"

    def idob_keys(self, keys) -> list[str]:
        """The keys among ``keys`` that run this scheme with the Idobs."""
        prefix = f"idob_{self.key}_alpha"
        return [k for k in keys if k.startswith(prefix) and k[len(prefix):].replace(".", "").isdigit()]

    def parameters(self, **kwargs) -> dict:
        """:func:`~components.system.loop_parameters` of this scheme (keyword arguments passed on)."""
        if self.key == "fuzzy_span2":
            from components.runtime.fuzzy_pi import SPAN2_GAINS
            kwargs.setdefault("gains", SPAN2_GAINS)
            kwargs["fuzzy_extra"] = {"output_span": 2, "inference": 0,
                                     **(kwargs.get("fuzzy_extra") or {})}
        return loop_parameters(topology=self.topology, **kwargs)


SCHEMES = {
    "fuzzy": Scheme("fuzzy", "IDOB-FUZZY", "FUZZY", FUZZY_LOOP, ALPHAS),
    "mpc": Scheme("mpc", "IDOB-MPC", "MPC", MPC_LOOP,
                  tuple(sorted(set(ALPHAS) | {MPC_RECOMMENDED_ALPHA}))),
    "fuzzy_span2": Scheme("fuzzy_span2", "IDOB-FUZZY span 2", "FUZZY span 2", FUZZY_LOOP,
                          (DEFAULT_ALPHA,)),
}


def scheme_cases(scheme: Scheme, excitation: dict, alphas=None, with_baseline: bool = True,
                 setup: PlantSetup = PAPER_SETUP, **kwargs) -> list[Case]:
    """The cases of ``scheme``: with the Idobs at each alpha, then without.

    Parameters
    ----------
    scheme : Scheme
    excitation : dict
        Excitation parameters of the scenario.
    alphas : sequence of float, optional
        Default: the setup's alphas of the scheme (:meth:`PlantSetup.alphas`).
    with_baseline : bool
        Add the case without the Idobs (key ``scheme.key``).
    setup : PlantSetup
        The plant and the scheme's settings on it (default the paper's).
    **kwargs
        Further :func:`~components.system.loop_parameters` arguments (``plant_elements`` ...),
        over the setup's.

    Raises
    ------
    ValueError
        If the scheme does not run on the setup's plant (the reason is in the message).
    """
    alphas = setup.alphas(scheme) if alphas is None else alphas
    kwargs = {**setup.loop_kwargs(scheme.key), **kwargs}
    out = [Case(scheme.idob_key(a), f"{scheme.label}, alpha = {a:g} s",
                scheme.parameters(alpha=(a, a), excitation=excitation, **kwargs),
                topology=scheme.topology) for a in alphas]
    if with_baseline:
        out.append(Case(scheme.key, scheme.baseline_label,
                        scheme.parameters(idob_enabled=False, excitation=excitation, **kwargs),
                        idob=False, topology=scheme.topology))
    return out


def paper_cases(excitation: dict, setup: PlantSetup = PAPER_SETUP) -> list[Case]:
    """Every scheme of :data:`SCHEMES` that runs on the setup's plant, with its alphas and
    its baseline, on the real plant."""
    return [c for scheme in SCHEMES.values() if setup.runs(scheme.key)
            for c in scheme_cases(scheme, excitation, setup=setup)]


def scheme_of(key: str) -> str:
    """The scheme key (``"fuzzy"``, ``"mpc"``, ``"fuzzy_span2"``) a case key belongs to.

    Keys carry their scheme as a word: ``idob_mpc_alpha15``, ``nominal_mpc``,
    ``real_idob_fuzzy``, ``fuzzy_span2``; ``ValueError`` for any other key.
    """
    words = key.split("_")
    if "span2" in words:
        return "fuzzy_span2"
    for name in ("mpc", "fuzzy"):
        if name in words:
            return name
    raise ValueError(f"case key {key!r} names no scheme of {sorted(SCHEMES)}")
