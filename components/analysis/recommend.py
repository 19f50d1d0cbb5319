"""A recommended alpha per loop, with the reasons, as a short table.

Three requirements, each giving a lower bound on alpha for loop i:

- robust stability against the real element (SISO, small gain) with a
  margin: ``||q Delta||_inf <= 1 - margin`` (:mod:`.robustness`);
- stability of the coupled sampled loop along the ray through the two
  loops' own bounds, times a safety factor: the IDOB-FUZZY loop of
  :mod:`.sampled_loop` or the IDOB-MPC loop of :mod:`.mpc_loop` (``outer``);
- a noise gain ``max_w |F_y(jw)|`` (measurement noise to u) no larger than
  ``noise_gain_limit``.

The recommendation is the largest of the three bounds. The fuzzy PI enters
only through its linearisation at the origin, which is zero for the paper's
rule base: large signals (steps of 0.1) need more, see the alpha sweep. The
unconstrained MPC is linear, so its coupled bound holds at any amplitude.

    python -m components.analysis.recommend      # both outer loops' tables
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime.idob_design import design_for
from ..runtime.plant import NOMINAL, REAL
from . import mpc_loop, sampled_loop
from .bisection import boundary
from .robustness import FREQUENCIES, robust_alpha_min

__all__ = ["OUTER_LOOPS", "Recommendation", "recommend_alpha", "format_table",
           "print_recommendations", "print_plant_recommendations"]

#: outer loop -> the spectral radius of its sampled loop, ``f(alpha, step, **kwargs)``
OUTER_LOOPS = {"fuzzy": sampled_loop.spectral_radius, "mpc": mpc_loop.spectral_radius}


@dataclass(frozen=True)
class Recommendation:
    loop: int
    robust_bound: float       # smallest alpha with ||q Delta|| <= 1 - margin
    coupled_bound: float      # alpha_i where the coupled sampled loop turns stable (on the ray)
    noise_bound: float        # smallest alpha with noise gain <= the limit
    alpha: float
    noise_gain: float         # max |F_y(jw)| at the recommended alpha
    reason: str


def noise_gain(nominal, alpha: float, order=None) -> float:
    """``max_w |F_y(jw)|``: how much of the measurement noise reaches u."""
    d = design_for(nominal, alpha, order)
    s = 1j * FREQUENCIES
    return float(np.max(np.abs(np.polyval(d.fy_num, s) / np.polyval(d.fy_den, s))))


def recommend_alpha(step: float = 0.1, plant=REAL, nominal=NOMINAL, margin: float = 0.5,
                    safety: float = 1.5, noise_gain_limit: float = 5.0,
                    outer: str = "fuzzy", equal: bool = False,
                    family=None) -> list[Recommendation]:
    """One :class:`Recommendation` per loop.

    First each loop's own bounds (robust stability with ``margin``, noise
    gain); then the coupled sampled loop of the ``outer`` loop (a key of
    :data:`OUTER_LOOPS`: ``"fuzzy"`` or ``"mpc"``) is checked along the ray
    through that pair: its stability boundary on the ray, times ``safety``,
    is the coupled bound. The recommendation is the largest bound of each loop.
    With ``equal`` both loops share one alpha: the coupled loop is checked on
    the diagonal ``(c, c)`` instead (its bound is then that loop's
    ``predicted_alpha_min``) and the shared value is the larger of the two
    recommendations. ``family`` (loop -> elements) takes each loop's robust bound against
    those elements instead of the real ``g_ii`` (a plant file's stated spread,
    :meth:`components.plant_file.Plant.robust_family`).

    Raises
    ------
    ValueError
        If ``outer`` is not a key of :data:`OUTER_LOOPS`.
    """
    if outer not in OUTER_LOOPS:
        raise ValueError(f"outer must be one of {sorted(OUTER_LOOPS)}, got {outer!r}")
    spectral_radius = OUTER_LOOPS[outer]
    own, robust, noise = {}, {}, {}
    for i in (1, 2):
        g_n = nominal[f"g{i}{i}"]
        try:
            robust[i] = robust_alpha_min(g_n, plants=_robust_plants(plant, family, i),
                                         bound=1.0 - margin)
        except ValueError as error:
            raise ValueError(f"loop {i}: the robust bound with margin {margin:g}: {error}"
                             + ("" if family is None else " (against the corners of a "
                                "stated spread: a smaller spread or a [real] table may do)")
                             ) from None
        def noisy(a, g_n=g_n):
            return noise_gain(g_n, a) > noise_gain_limit
        noise[i] = boundary(noisy, 1e-3, 1e4) if noisy(1e-3) else 0.0
        own[i] = max(robust[i], noise[i], 1e-3)

    ray = {1: 1.0, 2: 1.0} if equal else own

    def coupled_unsafe(c):
        return spectral_radius((c * ray[1], c * ray[2]), step, plant=plant,
                               nominal=nominal) >= 1.0

    scale = boundary(coupled_unsafe, 1e-3, 1e4) if coupled_unsafe(1e-3) else 0.0
    out = []
    for i in (1, 2):
        coupled = scale * ray[i]
        bounds = {f"robust stability, margin {margin:g}": robust[i],
                  f"coupled loop stability x {safety:g}": safety * coupled,
                  f"noise gain <= {noise_gain_limit:g}": noise[i]}
        reason, alpha = max(bounds.items(), key=lambda kv: kv[1])
        out.append(Recommendation(i, robust[i], coupled, noise[i], alpha,
                                  noise_gain(nominal[f"g{i}{i}"], alpha), reason))
    return out


def format_table(recommendations) -> str:
    """The recommendations as a fixed-width text table."""
    lines = [f"{'loop':>4} {'robust':>9} {'coupled':>9} {'noise':>9} {'alpha':>9} "
             f"{'|F_y|max':>9}  reason",
             f"{'':>4} {'bound':>9} {'bound':>9} {'bound':>9} {'(s)':>9} {'':>9}"]
    for r in recommendations:
        lines.append(f"{r.loop:>4} {r.robust_bound:9.3g} {r.coupled_bound:9.3g} "
                     f"{r.noise_bound:9.3g} {r.alpha:9.3g} {r.noise_gain:9.3g}  {r.reason}")
    return "\n".join(lines)


def print_recommendations(outers=("fuzzy", "mpc"), plant=REAL, nominal=NOMINAL,
                          family=None) -> dict[str, list[Recommendation]]:
    """Print the SISO robust bounds and each outer loop's table (default the paper's plant).

    Parameters
    ----------
    outers : sequence of str
        Keys of :data:`OUTER_LOOPS`; each table is followed by the one alpha both loops
        may share.
    plant, nominal : mapping of str to ElementParameters or RationalElement
        The real plant and the nominal model (:func:`recommend_alpha`).
    family : mapping, optional
        Loop -> the elements of the robust bounds (:func:`recommend_alpha`).

    Returns
    -------
    dict of str to list of Recommendation
        Each outer loop's table, in the order of ``outers``.
    """
    bounds = [robust_alpha_min(nominal[f"g{i}{i}"], plants=_robust_plants(plant, family, i))
              for i in (1, 2)]
    print("SISO robust bounds without margin: " + ", ".join(f"{b:.3g} s" for b in bounds))
    tables = {}
    for name in outers:
        title = {"fuzzy": "IDOB-FUZZY", "mpc": "IDOB-MPC"}[name]
        print(f"\n{title} (outer = {name!r}), H = 0.1 s")
        tables[name] = recommend_alpha(plant=plant, nominal=nominal, outer=name, family=family)
        print(format_table(tables[name]))
        shared = recommend_alpha(plant=plant, nominal=nominal, outer=name, equal=True,
                                 family=family)
        print(f"one alpha for both loops (coupled bound on the diagonal "
              f"{shared[0].coupled_bound:.3g} s): {max(r.alpha for r in shared):.3g} s")
    return tables


def _robust_plants(plant, family, loop: int) -> list:
    """The elements loop ``loop``'s robust bound is taken against: ``family``'s, else the
    real ``g_ii``."""
    return [plant[f"g{loop}{loop}"]] if family is None else list(family[loop])


def print_plant_recommendations(outers, plant) -> dict[str, list[Recommendation]]:
    """:func:`print_recommendations` on a plant file (its real and nominal matrices, and the
    robust family of :meth:`~components.plant_file.Plant.robust_family`)."""
    return print_recommendations(outers, plant=plant.elements("real"),
                                 nominal=plant.elements("nominal"), family=plant.robust_family())


def main(argv=None, prog: str = "python -m components.analysis.recommend") -> int:
    """Print the recommended alpha of both loops under both outer loops (``--plant``: on
    a plant file's process, as ``idobfuzzy design`` takes it)."""
    from pathlib import Path

    from components.commands import Parser, quiet
    from components.plant_file import PlantFileError, load_plant
    parser = Parser(prog, "the recommended Idob alpha of each loop, with its reason",
                    f"{prog} --outer mpc --plant plants/wood_berry.toml")
    parser.add_argument("--outer", nargs="+", choices=("fuzzy", "mpc"), default=["fuzzy", "mpc"],
                        help="the outer loops (default both)")
    parser.add_argument("--plant", type=Path, metavar="PLANT.toml",
                        help="the plant file (default: the paper's matrices)")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    if args.plant is None:
        print_recommendations(args.outer)
        return 0
    try:
        plant = load_plant(args.plant)
        print(f"{plant.title} ({plant.path}): {plant.robust_source()}")
        print_plant_recommendations(args.outer, plant)
    except (PlantFileError, ValueError) as error:
        parser.error(str(error))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
