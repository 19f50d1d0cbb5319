"""The control surface ``dU = f(E, DE)`` of each fuzzy PI mode (DESIGN section 6), as PNGs.

One figure per combination of ``output_span`` (1, 2) and ``inference``
(0 = min-max, 1 = product-sum): the surface over ``[-1, 1]^2`` and its cut
``f(E, 0)`` through the origin with the slope there (:func:`fuzzy_gradient`),
written atomically to ``results/fuzzy_surfaces/<mode>.png`` (mode names from
:func:`~components.runtime.fuzzy_rules.mode_name`, e.g. ``span2_product-sum``).

Run ``python -m scenarios.paper.fuzzy_surfaces [--out results] [--points 41]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from components.analysis.sampled_loop import fuzzy_gradient
from components.atomic import atomic_path
from components.commands import Parser, quiet
from components.runtime.fuzzy_engine import INFERENCES
from components.runtime.fuzzy_rules import PI_SYSTEMS, mode_name, pi_system

from ..api import DEFAULT_RESULTS
from ..plots import pyplot

__all__ = ["MODES", "surface", "draw", "write_all", "main"]

#: (output_span, inference) of every mode, in the order drawn
MODES = tuple(sorted(PI_SYSTEMS))


def surface(output_span: int, inference: int, points: int = 41):
    """``(E, DE, F)`` on a ``points x points`` grid of ``[-1, 1]^2`` (``F[i, j] = f(E[i, j], DE[i, j])``)."""
    system = pi_system(output_span, inference)
    axis = np.linspace(-1.0, 1.0, points)
    E, DE = np.meshgrid(axis, axis, indexing="ij")
    F = np.array([[system(e, de) for e, de in zip(row_e, row_de)] for row_e, row_de in zip(E, DE)])
    return E, DE, F


def draw(output_span: int, inference: int, path, points: int = 41) -> Path:
    """Draw one mode's surface and its cut ``f(E, 0)`` into the PNG ``path`` (atomically)."""
    E, DE, F = surface(output_span, inference, points)
    system = pi_system(output_span, inference)
    slope = fuzzy_gradient(system)[0]
    plt = pyplot()
    fig = plt.figure(figsize=(11, 4.6))
    fig.suptitle(f"fuzzy PI surface: output_span {output_span}, inference {inference} "
                 f"({INFERENCES[inference]})")
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot_surface(E, DE, F, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("E")
    ax.set_ylabel("DE")
    ax.set_zlabel("dU")
    cut = fig.add_subplot(1, 2, 2)
    e = np.linspace(-1.0, 1.0, 401)
    cut.plot(e, [system(x, 0.0) for x in e], label="f(E, 0)")
    cut.plot(e, slope * e, "k--", lw=0.9, label=f"slope at the origin {slope:.4g}")
    cut.set_xlabel("E")
    cut.set_ylabel("dU")
    cut.set_ylim(-1.1, 1.1)
    cut.grid(True, alpha=0.3)
    cut.legend(loc="best", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100)
    finally:
        plt.close(fig)
    return path


def write_all(out: Path = DEFAULT_RESULTS, points: int = 41) -> list[Path]:
    """Write ``<out>/fuzzy_surfaces/<mode>.png`` for every mode; returns the paths."""
    folder = Path(out) / "fuzzy_surfaces"
    return [draw(span, inference, folder / f"{mode_name(span, inference)}.png", points)
            for span, inference in MODES]


def main(argv=None, prog: str = "python -m scenarios.paper.fuzzy_surfaces") -> int:
    parser = Parser(prog, "control surfaces of the fuzzy PI modes", f"{prog} --points 81")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS, help="results folder")
    parser.add_argument("--points", type=int, default=41, help="grid points per axis")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    for path in write_all(args.out, args.points):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
