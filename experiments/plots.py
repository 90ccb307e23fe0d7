"""Plots of a walk: planned vs simulated (matplotlib, Agg).

* ``com.png``: CoM x, y, z against time, planned and simulated, double support shaded;
* ``feet.png``: sole heights against time and the footholds seen from above, planned vs realised;
* ``phase.png``: sagittal (x, xdot) and lateral (y, ydot) phase portraits, plan and physics
  overlaid (the paper's Figs. 3-4 with MuJoCo on top);
* ``contact.png``: friction-cone margins (MuJoCo's contacts and the QP's forces) and stance-foot
  slip speed over time;
* ``footholds.png`` (only when the controller replanned a foothold): each foothold planned, where
  the replanning sent the foot and where it landed, seen from above, and the lateral shift per step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from experiments.metrics import Touchdown
from experiments.walklog import REPORTED_SHIFT
from planner.plan import Plan
from planner.plots import save_figure
from planner.side import Side

_COLOR = {Side.LEFT: "tab:blue", Side.RIGHT: "tab:red"}


def _shade(ax: plt.Axes, plan: Plan) -> None:
    for w in plan.double_support:
        ax.axvspan(w.start, w.end, color="tab:green", alpha=0.12, lw=0)


def plot_walk(
    plan: Plan, log: Mapping[str, np.ndarray], out_dir: str | Path, touchdowns: Sequence[Touchdown] = ()
) -> list[Path]:
    """Write the walk's figures into ``out_dir``; returns their paths.

    ``touchdowns`` (the run's landings) add ``footholds.png`` when any was replanned.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = log["t"]
    paths = []

    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, "xyz", strict=True)):
        ax.plot(t, log["com_plan"][:, i], "k--", lw=1, label="plan")
        ax.plot(t, log["com_sim"][:, i], "tab:orange", lw=1, label="MuJoCo")
        _shade(ax, plan)
        ax.set_ylabel(f"CoM {name} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    paths.append(save_figure(fig, out / "com.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 7))
    for s in Side:
        p = s.value
        ax1.plot(t, log[f"{p}_foot_plan"][:, 2], "--", color=_COLOR[s], lw=1, label=f"{p} plan")
        ax1.plot(t, log[f"{p}_foot_sim"][:, 2], color=_COLOR[s], lw=1, label=f"{p} MuJoCo")
        ax2.plot(log[f"{p}_foot_sim"][:, 0], log[f"{p}_foot_sim"][:, 1], ".", color=_COLOR[s], ms=0.5)
    for f in plan.footholds:
        ax2.plot(f.position[0], f.position[1], "s", mfc="none", color=_COLOR[f.foot], ms=8)
    ax2.plot(log["com_sim"][:, 0], log["com_sim"][:, 1], color="tab:orange", lw=1, label="CoM (MuJoCo)")
    ax2.plot(log["com_plan"][:, 0], log["com_plan"][:, 1], "k--", lw=0.8, label="CoM (plan)")
    ax1.set(xlabel="t (s)", ylabel="sole height (m)")
    ax2.set(xlabel="x (m)", ylabel="y (m)", title="top view: planned footholds (squares), soles, CoM")
    ax2.set_aspect("equal", adjustable="datalim")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    paths.append(save_figure(fig, out / "feet.png"))

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    ax1.plot(log["com_plan"][:, 0], log["com_velocity_plan"][:, 0], "k--", lw=1, label="plan")
    ax1.plot(log["com_sim"][:, 0], log["com_velocity_sim"][:, 0], "tab:orange", lw=1, label="MuJoCo")
    ax1.set(xlabel="x (m)", ylabel="xdot (m/s)", title="sagittal phase portrait")
    ax2.plot(log["com_plan"][:, 1], log["com_velocity_plan"][:, 1], "k--", lw=1, label="plan")
    ax2.plot(log["com_sim"][:, 1], log["com_velocity_sim"][:, 1], "tab:orange", lw=1, label="MuJoCo")
    ax2.set(xlabel="y (m)", ylabel="ydot (m/s)", title="lateral phase portrait")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    paths.append(save_figure(fig, out / "phase.png"))

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    margins = np.asarray(log["margins"], float)
    with np.errstate(all="ignore"):
        mmin = np.where(
            np.isfinite(margins).any(axis=1), np.nanmin(np.where(np.isfinite(margins), margins, np.inf), axis=1), np.nan
        )
    ax1.plot(t, mmin, lw=0.8, label="MuJoCo contacts (min)")
    ax1.plot(t, log["qp_margin_min"], lw=0.8, label="QP forces (min)")
    ax1.axhline(0.0, color="k", lw=0.8)
    ax1.set(ylabel="1 - |f_t|/(mu f_n)", title="friction-cone margin")
    for s in Side:
        ax2.plot(t, log[f"{s.value}_slip_speed"] * 1e3, color=_COLOR[s], lw=0.8, label=s.value)
    ax2.set(xlabel="t (s)", ylabel="slip speed (mm/s)", title="stance-foot slip")
    for ax in (ax1, ax2):
        _shade(ax, plan)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    paths.append(save_figure(fig, out / "contact.png"))
    if any(td.target_position is not None for td in touchdowns):
        paths.append(_plot_footholds(plan, log, touchdowns, out / "footholds.png"))
    return paths


def _plot_footholds(plan: Plan, log: Mapping[str, np.ndarray], touchdowns: Sequence[Touchdown], path: Path) -> Path:
    """Footholds planned (squares), replanned (crosses, an arrow from the plan) and landed (dots)."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 7))
    for f in plan.footholds:
        ax1.plot(f.position[0], f.position[1], "s", mfc="none", color=_COLOR[f.foot], ms=9)
    for td in touchdowns:
        c = _COLOR[td.side]
        (px, py, _), (tx, ty, _), (lx, ly, _) = td.planned_position, td.target, td.position
        if td.shift >= REPORTED_SHIFT:
            ax1.annotate("", (tx, ty), (px, py), arrowprops={"arrowstyle": "->", "color": c, "lw": 0.8})
            ax1.plot(tx, ty, "x", color=c, ms=8)
        ax1.plot(lx, ly, ".", color=c, ms=6)
    ax1.plot(log["com_sim"][:, 0], log["com_sim"][:, 1], color="tab:orange", lw=1, label="CoM (MuJoCo)")
    ax1.plot(log["com_plan"][:, 0], log["com_plan"][:, 1], "k--", lw=0.8, label="CoM (plan)")
    ax1.set(xlabel="x (m)", ylabel="y (m)", title="footholds: planned (squares), replanned (crosses), landed (dots)")
    ax1.set_aspect("equal", adjustable="datalim")
    steps = np.array([td.foothold for td in touchdowns], dtype=float)
    for offset, axis, name, color in ((-0.2, 0, "sagittal (x)", "tab:olive"), (0.2, 1, "lateral (y)", "tab:gray")):
        shift = [(td.target[axis] - td.planned_position[axis]) * 1e3 for td in touchdowns]
        ax2.bar(steps + offset, shift, width=0.4, color=color, label=name)
    ax2.set(xlabel="foothold", ylabel="shift by replanning (mm)")
    ax2.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7)
    return save_figure(fig, path)
