"""Headless plots of a plan (matplotlib, Agg): the paper's Figs. 2-5 for any spec.

* ``phase_sagittal.png``: x vs xdot per step, transitions marked (Fig. 3b / 4b);
* ``phase_lateral.png``: y vs ydot, lateral footholds and transitions marked (Fig. 3d);
* ``time_profiles.png``: CoM position, velocity and acceleration over time, double-support
  windows shaded (Fig. 4c-h);
* ``top_view.png``: footholds, the CoM path and the swing-foot paths seen from above;
* ``side_view.png``: terrain under the footholds (y = 0 and at each foothold), CoM surface, CoM
  and feet heights (Fig. 5b).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from planner.atomic import atomic_path
from planner.plan import Plan
from planner.side import Side

_COLORS = {Side.LEFT: "tab:blue", Side.RIGHT: "tab:red"}
_DPI = 110


def _single_support_masks(plan: Plan) -> list[tuple[int, np.ndarray]]:
    assert plan.trajectory is not None
    t = plan.trajectory.t
    out = []
    lo = plan.start.junction_time if plan.start else t[0]
    for k, _ in enumerate(plan.steps):
        hi = (
            plan.double_support[k].start
            if k < len(plan.double_support)
            else (plan.stop.junction_time if plan.stop else t[-1])
        )
        out.append((k, (t >= lo) & (t < hi)))
        if k < len(plan.double_support):
            lo = plan.double_support[k].end
    return out


def plot_plan(plan: Plan, out_dir: str | Path) -> list[Path]:
    """Write the plan's figures into ``out_dir``; returns their paths."""
    if plan.trajectory is None:
        raise ValueError("plan has no trajectory to plot (it is incomplete)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tr = plan.trajectory
    t, com, vel, acc = tr.t, tr.com, tr.com_velocity, tr.com_acceleration
    paths = []
    masks = _single_support_masks(plan)
    ds = np.zeros(len(t), dtype=bool)
    for w in plan.double_support:
        ds |= (t >= w.start) & (t < w.end)

    # sagittal phase portrait
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, m in masks:
        ax.plot(com[m, 0], vel[m, 0], color=_COLORS[plan.steps[k].foot], lw=1.5)
    ax.plot(com[ds, 0], vel[ds, 0], ".", color="tab:green", ms=1.5, label="multi-contact (quintic)")
    ax.plot(com[~ds, 0], vel[~ds, 0], color="0.6", lw=0.5, zorder=0)
    ax.plot(
        [tt.com[0] for tt in plan.transitions],
        [tt.velocity[0] for tt in plan.transitions],
        "ks",
        ms=5,
        label="transitions",
    )
    ax.plot([s.cop[0] for s in plan.steps], [s.apex_velocity[0] for s in plan.steps], "k^", ms=5, label="apexes")
    ax.set(xlabel="x (m)", ylabel="xdot (m/s)", title=f"{plan.spec.name}: sagittal phase portrait")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(save_figure(fig, out / "phase_sagittal.png"))

    # lateral phase portrait
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for k, m in masks:
        ax.plot(com[m, 1], vel[m, 1], color=_COLORS[plan.steps[k].foot], lw=1.5)
    ax.plot(com[:, 1], vel[:, 1], color="0.6", lw=0.5, zorder=0)
    ax.plot(
        [tt.com[1] for tt in plan.transitions],
        [tt.velocity[1] for tt in plan.transitions],
        "ks",
        ms=5,
        label="transitions",
    )
    for s in plan.steps:
        ax.axvline(s.cop[1], color=_COLORS[s.foot], lw=0.6, ls=":")
    ax.set(xlabel="y (m)", ylabel="ydot (m/s)", title="lateral phase portrait (dotted: lateral footholds)")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(save_figure(fig, out / "phase_lateral.png"))

    # time profiles
    fig, axes = plt.subplots(3, 3, figsize=(12, 8), sharex=True)
    for j, (name, data) in enumerate((("position (m)", com), ("velocity (m/s)", vel), ("acceleration (m/s²)", acc))):
        for i, axis in enumerate("xyz"):
            ax = axes[j, i]
            ax.plot(t, data[:, i], lw=1)
            for w in plan.double_support:
                ax.axvspan(w.start, w.end, color="tab:green", alpha=0.15, lw=0)
            if j == 0:
                ax.set_title(f"CoM {axis}")
            if i == 0:
                ax.set_ylabel(name)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    paths.append(save_figure(fig, out / "time_profiles.png"))

    # top view
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(com[:, 0], com[:, 1], "k-", lw=1, label="CoM")
    for side, foot in tr.feet.items():
        ax.plot(foot.position[~foot.contact, 0], foot.position[~foot.contact, 1], ".", color=_COLORS[side], ms=0.8)
    length, width = plan.spec.swing.sole_length, plan.spec.swing.sole_width
    for f in plan.footholds:
        corner = (f.position[0] - length / 2, f.position[1] - width / 2)
        ax.add_patch(plt.Rectangle(corner, length, width, fill=False, color=_COLORS[f.foot]))
        ax.plot(f.position[0], f.position[1], "o", color=_COLORS[f.foot], ms=3)
    ax.set(xlabel="x (m)", ylabel="y (m)", title="top view: footholds (swing clearance soles), CoM and swing paths")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    paths.append(save_figure(fig, out / "top_view.png"))

    # side view
    fig, ax = plt.subplots(figsize=(10, 4))
    x0, x1, _, _ = plan.terrain.bounds()
    xs = np.linspace(x0, x1, 2000)
    ax.plot(xs, plan.terrain.height(xs, 0.0), color="0.4", lw=1, label="terrain at y = 0")
    ax.plot(xs, plan.surface.z(xs), color="tab:orange", lw=1, ls="--", label="CoM surface")
    ax.plot(com[:, 0], com[:, 2], "k-", lw=1, label="CoM")
    for side, foot in tr.feet.items():
        ax.plot(foot.position[:, 0], foot.position[:, 2], color=_COLORS[side], lw=0.8, label=f"{side.value} foot")
    ax.set(xlabel="x (m)", ylabel="z (m)", title="side view")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(save_figure(fig, out / "side_view.png"))
    return paths


def save_figure(fig: plt.Figure, path: Path) -> Path:
    """Lay out, write (atomically, :mod:`planner.atomic`) and close a figure."""
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=_DPI)
    finally:
        plt.close(fig)
    return path
