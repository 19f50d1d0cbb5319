"""Figures of the scenarios, laid out like the paper's (matplotlib, Agg backend).

Every panel plots one signal against time with its name and the unit of
the deviation variable on the axis, one line per scheme, and a legend.
The paper prints no units; ours are the usual ones of the grinding-circuit
model (% for particle size, t/h for loads and ore feed, m^3/h for water). A plant
file's own process is labelled by its signals' names and units
(:attr:`scenarios.plant_setup.PlantSetup.labels`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from components.atomic import atomic_path

from .schemes import SCHEMES, scheme_of

__all__ = ["pyplot", "by_scheme", "disturbance_figures", "tracking_figures", "save"]

TIME_LABEL = "time (s)"


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, imported when the first figure is drawn.

    Importing matplotlib costs about a second; the runs, the metrics and the report
    of a process that draws nothing (a test, a worker of a study) do not pay it.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _panel_pair(title: str):
    fig, axes = pyplot().subplots(2, 1, figsize=(9, 6.5), sharex=True)
    fig.suptitle(title)
    axes[1].set_xlabel(TIME_LABEL)
    return fig, axes


def _finish(fig, axes):
    # fixed margins: what tight_layout finds for these panels, without its extra draw
    # (half of a figure's time)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.subplots_adjust(left=0.09, right=0.985, top=0.885, bottom=0.075, hspace=0.1)
    return fig


def _usable(results):
    return [r for r in results if len(r.data)]


def rejection_figure(title: str, results, labels: dict, reference=None):
    """(a) ``y1``, ``y2`` of every case; ``reference`` adds the set point."""
    fig, axes = _panel_pair(title)
    for i, ax in enumerate(axes, start=1):
        for r in _usable(results):
            ax.plot(r.data["time"], r.data[f"plant.y{i}"], label=r.case.label, lw=1.1)
        if reference is not None:
            ax.plot(reference["time"], reference[f"excitation.r{i}"], "k--", lw=0.9,
                    label=f"set point r{i}")
        ax.set_ylabel(labels[f"y{i}"])
    return _finish(fig, axes)


def estimation_figure(title: str, results, labels: dict, actual: dict):
    """(b) ``d_hat`` of the Idob cases against the actual disturbance ``actual[i]``."""
    fig, axes = _panel_pair(title)
    for i, ax in enumerate(axes, start=1):
        label, (t, values) = actual[i]
        ax.plot(t, values, "k--", lw=1.0, label=label)
        for r in _usable(results):
            if r.case.idob:
                ax.plot(r.data["time"], r.data[f"idob{i}.d_hat"],
                        label=f"d_hat{i}, {r.case.label}", lw=1.1)
        ax.set_ylabel(labels[f"d{i}"])
    return _finish(fig, axes)


def manipulated_figure(title: str, results, labels: dict):
    """The manipulated variables ``u1``, ``u2`` sent to the plant."""
    fig, axes = _panel_pair(title)
    for i, ax in enumerate(axes, start=1):
        for r in _usable(results):
            ax.plot(r.data["time"], r.data[f"idob{i}.u"], label=r.case.label, lw=1.0)
        ax.set_ylabel(labels[f"u{i}"])
    return _finish(fig, axes)


def by_scheme(results) -> dict:
    """``(file prefix, title suffix) -> results`` of each scheme, in the order they come.

    The paper's IDOB-FUZZY / FUZZY figures keep the scenario's own names;
    the other schemes' files get the scheme in their name (``..._mpc_a_rejection.png``).
    """
    groups: dict = {}
    for r in results:
        scheme = scheme_of(r.case.key)
        key = ("", "") if scheme == "fuzzy" else (f"_{scheme}", f", {SCHEMES[scheme].label}")
        groups.setdefault(key, []).append(r)
    return groups


def disturbance_figures(scenario, results, actual: dict) -> dict:
    """Fig. 4 / Fig. 6 layout per scheme: (a) rejection, (b) estimation, manipulated variables."""
    figures, labels = {}, scenario.plant.labels
    for (suffix, scheme), group in by_scheme(results).items():
        head, stem = scenario.title + scheme, scenario.name + suffix
        figures.update({
            f"{stem}_a_rejection.png": rejection_figure(f"{head}\n(a) disturbance rejection",
                                                        group, labels),
            f"{stem}_b_estimation.png": estimation_figure(
                f"{head}\n(b) disturbance estimation", group, labels, actual),
            f"{stem}_u.png": manipulated_figure(f"{head}\nmanipulated variables", group,
                                                labels)})
    return figures


def tracking_figures(scenario, results) -> dict:
    """Set-point tracking per scheme: outputs with the set point, and the manipulated variables."""
    reference = _usable(results)[0].data if _usable(results) else None
    figures, labels = {}, scenario.plant.labels
    for (suffix, scheme), group in by_scheme(results).items():
        head, stem = scenario.title + scheme, scenario.name + suffix
        figures.update({
            f"{stem}_a_tracking.png": rejection_figure(f"{head}\n(a) set-point tracking", group,
                                                       labels, reference),
            f"{stem}_u.png": manipulated_figure(f"{head}\nmanipulated variables", group,
                                                labels)})
    return figures


def save(figures: dict, folder: Path) -> list[Path]:
    """Write each figure as PNG into ``folder`` and close it."""
    paths = []
    for name, fig in figures.items():
        path = Path(folder) / name
        try:
            with atomic_path(path) as tmp:
                fig.savefig(tmp, dpi=110, format="png")
        finally:
            pyplot().close(fig)
        paths.append(path)
    return paths


def input_equivalent(data: np.ndarray, gain_matrix: np.ndarray) -> dict:
    """Steady-state input-equivalent of output disturbances: ``G(0)^-1 d_out``.

    At steady state each Idob's estimate equals the input disturbance that
    would cause the same outputs, which is what panel (b) compares it to.
    """
    d_out = np.vstack([data["excitation.d_out1"], data["excitation.d_out2"]])
    equivalent = np.linalg.solve(gain_matrix, d_out)
    return {i: (f"G(0)^-1 d_out, channel {i}", (data["time"], equivalent[i - 1]))
            for i in (1, 2)}
