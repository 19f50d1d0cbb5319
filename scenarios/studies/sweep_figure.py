"""The alpha sweep's figure of one outer loop: IAE, settling time and total variation of u
against alpha, with the predicted bound (:mod:`scenarios.studies.alpha_sweep`)."""

from __future__ import annotations

from pathlib import Path

from components.atomic import atomic_path

from ..schemes import SCHEMES

__all__ = ["plot"]


def plot(runs: list[dict], predicted: float, folder: Path, outer: str = "fuzzy",
         plant: str = "real plant", amplitudes=(0.001, 0.1), name: str = "alpha_sweep") -> Path:
    """The figure of one outer loop: ``<name>.png`` (fuzzy), ``<name>_<outer>.png``.

    ``plant`` names what the points ran on, ``amplitudes`` are the (small, large) steps.
    """
    from ..plots import pyplot
    small, large = amplitudes
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    fig.suptitle(f"alpha sweep: {plant}, {SCHEMES[outer].label}, step output disturbances")
    panels = [("IAE", "IAE of y1 + y2"), ("settling_time", "settling time (s)"),
              ("total_variation_u", "total variation of u1 + u2")]
    for ax, (key, label) in zip(axes, panels):
        for amplitude, style, color in ((small, "o-", "C0"), (large, "s-", "C1")):
            rows = sorted((r for r in runs if r["amplitude"] == amplitude),
                          key=lambda r: r["alpha"])
            if not rows:
                continue
            scale = 1.0 if key == "settling_time" else 1.0 / amplitude
            stable = [(r["alpha"], r[key] * scale) for r in rows
                      if r["stable"] and r.get(key) is not None]
            if stable:
                ax.plot(*zip(*stable), style, ms=4, color=color,
                        label=f"steps {amplitude:g}" + ("" if scale == 1 else " (per unit step)"))
            unstable = [r["alpha"] for r in rows if not r["stable"]]
            if unstable:
                top = max((v for _, v in stable), default=1.0)
                ax.plot(unstable, [top * (1.05 if amplitude == small else 1.12)] * len(unstable),
                        "x", color=color, label=f"unstable or not settled, steps {amplitude:g}")
        ax.axvline(predicted, color="k", ls="--", label=f"predicted bound {predicted:.3g} s")
        ax.set_ylabel(label)
        ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1].set_xlabel("alpha, both loops (s)")
    # fixed margins: what tight_layout finds for these panels, without its extra draw
    fig.subplots_adjust(left=0.1, right=0.98, top=0.95, bottom=0.06, hspace=0.08)
    path = folder / (f"{name}.png" if outer == "fuzzy" else f"{name}_{outer}.png")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path
