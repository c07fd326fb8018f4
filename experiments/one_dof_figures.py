"""One PNG per experiment of ``coupled_dmp.experiments.one_dof``, on matplotlib's Agg canvas.

Every function takes the dict an experiment returns with ``series=True`` and a path. Figures
are built on ``matplotlib.figure.Figure`` with an Agg canvas, so importing this module neither
needs a display nor changes pyplot's global backend.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupled_dmp.experiments.plotting import (
    DESIRED_COLOUR,
    EPOCH_COLOUR,
    FINAL_COLOUR,
    save_figure,
)

SCHEME_COLOURS = {
    "velocity": "tab:red",
    "velocity_acceleration": "tab:blue",
    "acceleration": "tab:orange",
}
SCHEME_LABELS = {
    "velocity": "velocity level (Eq. 9)",
    "velocity_acceleration": "velocity + acceleration (Eqs. 11-13)",
    "acceleration": "acceleration level only (Eq. 6)",
}


def _series(result: dict[str, Any], name: str) -> dict[str, Any]:
    if "series" not in result:
        raise ValueError(f"result of {name} has no 'series'; run the experiment with series=True")
    return result["series"]


def _epoch_lines(axes, t, curves, label, colour=EPOCH_COLOUR, final_colour=FINAL_COLOUR):
    """Every epoch in ``colour``, fading in with the epoch; the final one dotted."""
    n_epochs = len(curves)
    for epoch, curve in enumerate(curves[:-1]):
        alpha = 0.3 + 0.7 * epoch / max(n_epochs - 1, 1)
        axes.plot(t, curve, color=colour, alpha=alpha, lw=1.0,
                  label=f"{label}, epochs 1-{n_epochs - 1}" if epoch == 0 else None)
    axes.plot(t, curves[-1], color=final_colour, ls=":", lw=2.0,
              label=f"{label}, epoch {n_epochs} (final)")


def plot_fig1(result: dict[str, Any], path: Path | str) -> Path:
    """Fig. 1: the motion with the external limit of Eq. (8), and without it."""
    series = _series(result, "fig1")
    figure = Figure(figsize=(7.0, 4.0), layout="constrained")
    axes = figure.add_subplot()
    axes.plot(series["t"], series["y_uncoupled"], color="tab:gray", ls="--", label="without limit")
    axes.plot(series["t"], series["y"], color=FINAL_COLOUR,
              label=f"with limit, gamma = {result['gamma']:.0e}")
    axes.axhline(result["limit_m"], color="k", ls="-.", lw=1.0, label="limit y_L")
    axes.set(xlabel="time t (s)", ylabel="position y (m)",
             title=f"Fig. 1: external limit, stops {1000 * result['gap_m']:.1f} mm short")
    axes.legend()
    return save_figure(figure, path)


def plot_fig2(result: dict[str, Any], path: Path | str) -> Path:
    """Fig. 2: position and force against the obstacle for the three coupling levels."""
    series = _series(result, "fig2")
    t = series["t"]
    window = t >= 2.5
    figure = Figure(figsize=(7.5, 8.5), layout="constrained")
    top, middle, bottom = figure.subplots(3, 1, sharex=True)
    for scheme, colour in SCHEME_COLOURS.items():
        top.plot(t[window], series[scheme]["y"][window], color=colour, label=SCHEME_LABELS[scheme])
        axes = bottom if scheme == "acceleration" else middle
        axes.plot(t[window], series[scheme]["force"][window], color=colour,
                  label=f"{SCHEME_LABELS[scheme]}: peak {result[scheme]['peak_force_N']:.3g} N, "
                        f"overshoot {result[scheme]['overshoot_N']:.3g} N")
    top.axhline(result["obstacle_m"], color="k", ls="-.", lw=1.0, label="obstacle surface")
    top.set(ylabel="position y (m)",
            title=f"Fig. 2: force coupling, k = {result['stiffness_N_per_m']:g} N/m, "
                  f"c = {result['c']:g} m/N, c2 = {result['c2']:g} s")
    top.legend(fontsize=8)
    middle.set(ylabel="contact force F (N)")
    middle.legend(fontsize=8)
    bottom.set(xlabel="time t (s)", ylabel="contact force F (N)")
    bottom.legend(fontsize=8)
    return save_figure(figure, path)


def plot_fig11(result: dict[str, Any], path: Path | str) -> Path:
    """Fig. 11: root loci of the acceleration-only and the velocity + acceleration schemes."""
    series = _series(result, "fig11")
    figure = Figure(figsize=(10.0, 4.5), layout="constrained")
    left, right = figure.subplots(1, 2)
    panels = (
        (left, series["velocity_acceleration"], "velocity + acceleration levels"),
        (right, series["acceleration"], "acceleration level only"),
    )
    for axes, poles, title in panels:
        for index, colour in ((0, "tab:red"), (1, "tab:green")):
            axes.plot(poles[:, index].real, poles[:, index].imag, color=colour, lw=1.5,
                      label=f"pole {index + 1}")
            axes.plot(poles[0, index].real, poles[0, index].imag, "o", color=colour, ms=8,
                      label="c k = 0" if index == 0 else None)
            axes.plot(poles[-1, index].real, poles[-1, index].imag, "o", mfc="none", color=colour,
                      ms=8, label=f"c k = {result['ck_max']:g}" if index == 0 else None)
        axes.set(xlabel="real part (1/s)", ylabel="imaginary part (rad/s)", title=title)
        axes.axhline(0.0, color="k", lw=0.5)
        axes.legend(fontsize=8)
    paper = series["velocity_acceleration_paper"]
    left.plot(paper[:, 0].real, paper[:, 0].imag, "k:", lw=1.0, label="Eq. (27) as printed")
    left.plot(paper[:, 1].real, paper[:, 1].imag, "k:", lw=1.0)
    left.set_xscale("symlog", linthresh=10.0)
    left.legend(fontsize=8)
    figure.suptitle(f"Fig. 11: root locus, c2 = {result['c2']:g} s, tau = {result['tau_s']:g} s")
    return save_figure(figure, path)


def plot_ilc_contact(result: dict[str, Any], path: Path | str) -> Path:
    """Fig. 3: trajectories and contact forces per epoch, and the peak force per epoch."""
    series = _series(result, "ilc_contact")
    t = series["t"]
    window = t >= 8.0
    figure = Figure(figsize=(8.0, 9.0), layout="constrained")
    top, middle, bottom = figure.subplots(3, 1)
    top.plot(t[window], series["y_desired"][window], color=DESIRED_COLOUR, lw=2.0,
             label="original (minimum jerk)")
    _epoch_lines(top, t[window], series["clean"]["y"][:, window], "performed")
    top.axhline(result["surface_m"], color="k", ls="-.", lw=1.0, label="box surface")
    top.set(xlabel="time t (s)", ylabel="position y (m)",
            title="Fig. 3: ILC against the box, F_d = 0 N")
    top.legend(fontsize=8)
    _epoch_lines(middle, t[window], series["clean"]["force"][:, window], "force")
    middle.axhline(0.0, color="k", ls=":", lw=1.0, label="desired force")
    middle.set(xlabel="time t (s)", ylabel="contact force F (N)")
    middle.legend(fontsize=8)
    epochs = np.arange(1, len(result["peak_force_N"]) + 1)
    bottom.plot(epochs, result["peak_force_N"], "o-", color=EPOCH_COLOUR,
                label="error update (P-type, one sample ahead)")
    bottom.plot(epochs, result["peak_force_noisy_N"], "s-", color="tab:purple",
                label=f"error update, {result['noise_sigma_N']:g} N force noise")
    bottom.plot(epochs, np.maximum(result["peak_force_derivative_N"], 1e-3), "^--",
                color="tab:orange",
                label="derivative update (Eq. 23 as printed; no contact drawn at 1e-3 N)")
    bottom.set(xlabel="epoch", ylabel="peak contact force (N)", yscale="log")
    bottom.legend(fontsize=8)
    return save_figure(figure, path)


def plot_ilc_desired_force(result: dict[str, Any], path: Path | str) -> Path:
    """Fig. 5: learning to press with the desired force once in contact."""
    series = _series(result, "ilc_desired_force")
    t = series["t"]
    window = t >= 8.0
    figure = Figure(figsize=(8.0, 6.5), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    top.plot(t[window], series["y_desired"][window], color=DESIRED_COLOUR, lw=2.0,
             label="original (minimum jerk)")
    _epoch_lines(top, t[window], series["y"][:, window], "performed")
    top.set(ylabel="position y (m)",
            title=f"Fig. 5: ILC to F_d = {result['desired_force_N']:g} N after contact")
    top.legend(fontsize=8)
    _epoch_lines(bottom, t[window], series["force"][:, window], "force")
    bottom.plot(t[window], series["desired_force"][window], "k:", lw=1.5, label="desired force")
    bottom.set(xlabel="time t (s)", ylabel="contact force F (N)")
    bottom.legend(fontsize=8)
    return save_figure(figure, path)


def plot_cooperative(result: dict[str, Any], path: Path | str) -> Path:
    """Fig. 7 analogue: both DMPs per epoch and their distance error, for lf = (1, 1), (0, 1)."""
    series = _series(result, "cooperative")
    t = series["t"]
    figure = Figure(figsize=(11.0, 7.0), layout="constrained")
    grid = figure.subplots(2, 2, sharex=True)
    for column, (name, title) in enumerate(
        (("lf_1_1", "both adapt, l_f = (1, 1)"), ("lf_0_1", "DMP 1 leads, l_f = (0, 1)"))
    ):
        top, bottom = grid[0, column], grid[1, column]
        top.plot(t, series["y_1_uncoupled"], "k:", lw=1.0, label="uncoupled DMP 1 and DMP 2")
        top.plot(t, series["y_2_uncoupled"], "k:", lw=1.0)
        _epoch_lines(top, t, series[name]["y_1"], "DMP 1")
        _epoch_lines(top, t, series[name]["y_2"], "DMP 2", "tab:green", "tab:purple")
        top.set(ylabel="position y (m)", title=title)
        top.legend(fontsize=7)
        distance = series[name]["y_1"] - series[name]["y_2"] - result["desired_distance_m"]
        _epoch_lines(bottom, t, 1000.0 * distance, "y1 - y2 - d_d")
        bottom.set(xlabel="time t (s)", ylabel="distance error (mm)")
        bottom.legend(fontsize=7)
    figure.suptitle(
        f"Cooperative DMPs with ILC, k = {result['stiffness_N_per_m']:g} N/m, desired distance "
        f"{result['desired_distance_m']:g} m"
    )
    return save_figure(figure, path)


PLOTS: dict[str, Callable[[dict[str, Any], Path | str], Path]] = {
    "fig1": plot_fig1,
    "fig2": plot_fig2,
    "fig11": plot_fig11,
    "ilc_contact": plot_ilc_contact,
    "ilc_desired_force": plot_ilc_desired_force,
    "cooperative": plot_cooperative,
}
"""Plot function per experiment key; the PNG is named ``<key>.png``."""


def draw_all(results: dict[str, dict[str, Any]], out_dir: Path | str) -> dict[str, Path]:
    """Write ``<key>.png`` into ``out_dir`` for every result (with series) in ``results``."""
    unknown = sorted(set(results) - set(PLOTS))
    if unknown:
        raise ValueError(f"results has keys without a plot: {unknown}; known: {sorted(PLOTS)}")
    out_dir = Path(out_dir)
    return {name: PLOTS[name](result, out_dir / f"{name}.png") for name, result in results.items()}
