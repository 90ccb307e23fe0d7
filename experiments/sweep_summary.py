"""A sweep's records summarised: ``summary.json``, ``sweep.md`` and a heat map per pair of axes.

* Success rate (a trial *survives*: no fall, no failure, every planned step completed) per axis
  value, over the other axes and the seeds, and per pair of axes; and how many trials survived
  with at most ``FEW_SLIPS`` (1) slip event.
* Per axis, in each direction from its nominal value, the largest deviation every trial at which
  survived and the smallest at which one failed; for pushes, per direction of (dvx, dvy) (to the
  nearest 45 deg) the largest magnitude survived by every trial.
* Margins across the grid: friction margin p05, CoM tracking error rms, landing error max, slip
  events (median and worst over the surviving trials), and the failures by kind.
* The baseline (every axis nominal) on the same terms, beside the perturbed trials.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from experiments.trials import PUSH_VELOCITY_AXES, push_velocity

DIRECTION_STEP = 45.0  # deg, push directions are binned to this
POSITION_AXES = ("push_step", "push_fraction")
MARGINS = ("friction_margin_p05", "com_error_rms", "landing_error_max", "slip_events")
WORST = {"friction_margin_p05": min, "com_error_rms": max, "landing_error_max": max, "slip_events": max}
FEW_SLIPS = 1  # slip events a surviving trial may have to count in ``survived_few_slips`` (issue 12's terrain target)


def value_key(v: Any) -> str:
    """One spelling per value: an axis given as 0 and its nominal 0.0 are one group."""
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        f = float(v)
        return str(int(f)) if f.is_integer() else repr(f)
    return str(v)


def _sort_values(values: Sequence[Any]) -> list[Any]:
    try:
        return sorted(values, key=float)
    except (TypeError, ValueError):
        return sorted(values, key=str)


def _rate(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(records)
    ok = sum(1 for r in records if r["survived"])
    few = sum(1 for r in records if r["survived"] and _slips(r) <= FEW_SLIPS)
    return {"trials": n, "survived": ok, "rate": ok / n if n else None, "survived_few_slips": few}


def _slips(record: Mapping[str, Any]) -> float:
    """The trial's slip events (infinite when not measured)."""
    v = (record.get("metrics") or {}).get("slip_events")
    return float(v) if isinstance(v, int | float) and math.isfinite(v) else math.inf


def _margins(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    alive = [r for r in records if r["survived"]]
    for name in MARGINS:
        values = [r["metrics"].get(name) for r in alive]
        values = [float(v) for v in values if isinstance(v, int | float) and math.isfinite(v)]
        out[name] = {
            "median": statistics.median(values) if values else None,
            "worst": WORST[name](values) if values else None,
        }
    return out


def _float(v: Any) -> float | None:
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def _extremes(records: Sequence[Mapping[str, Any]], axis: str, nominal: Any) -> dict[str, Any]:
    """Largest deviation with every trial surviving, smallest with one failing, per direction."""
    x0 = _float(nominal)
    by_value: dict[float, list[bool]] = defaultdict(list)
    for r in records:
        x = _float(r["axes"].get(axis))
        if x is not None:
            by_value[x].append(bool(r["survived"]))
    if x0 is None or not by_value:
        return {}
    out = {}
    for name, sign in (("up", 1.0), ("down", -1.0)):
        side = sorted((x for x in by_value if (x - x0) * sign > 0), key=lambda x: abs(x - x0))
        if not side:
            continue
        survived = None
        failed = None
        for x in side:
            if all(by_value[x]) and failed is None:
                survived = x
            if not all(by_value[x]) and failed is None:
                failed = x
        out[name] = {"largest_survived": survived, "smallest_failed": failed}
    return out


def _push_directions(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Per push direction, the largest |dv| every trial in that direction survived."""
    by_dir: dict[float, dict[float, list[bool]]] = defaultdict(lambda: defaultdict(list))
    for r in records:
        a = r["axes"]
        dvx, dvy = push_velocity(a)
        mag = math.hypot(dvx, dvy)
        if mag == 0:
            continue
        deg = (round(math.degrees(math.atan2(dvy, dvx)) / DIRECTION_STEP) * DIRECTION_STEP) % 360.0
        by_dir[deg][round(mag, 9)].append(bool(r["survived"]))
    out = {}
    for deg in sorted(by_dir):
        mags = sorted(by_dir[deg])
        survived, failed = None, None
        for m in mags:
            if failed is None and all(by_dir[deg][m]):
                survived = m
            elif failed is None:
                failed = m
        out[f"{deg:g}"] = {"largest_survived": survived, "smallest_failed": failed}
    return out


def summarise(records: Sequence[Mapping[str, Any]], axes: Sequence[str], nominal: Mapping[str, Any]) -> dict[str, Any]:
    """The summary of a sweep's records (module docstring)."""
    per_axis = {}
    for axis in axes:
        groups: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
        for r in records:
            groups[value_key(r["axes"].get(axis))].append(r)
        given = [r["axes"].get(axis) for r in records if r["axes"].get(axis) is not None]
        distinct = {value_key(v): v for v in given}
        values = _sort_values(list(distinct.values()))
        per_axis[axis] = {
            "values": [value_key(v) for v in values],
            "rate": {value_key(v): _rate(groups[value_key(v)]) for v in values},
            # where a push falls is not its size: no extremes for the push's step and phase
            "extremes": {} if axis in POSITION_AXES else _extremes(records, axis, nominal.get(axis)),
        }
    pairs = {}
    for i, a in enumerate(axes):
        for b in axes[i + 1 :]:
            cells: dict[tuple[str, str], list[Mapping[str, Any]]] = defaultdict(list)
            for r in records:
                cells[(value_key(r["axes"].get(a)), value_key(r["axes"].get(b)))].append(r)
            pairs[f"{a} x {b}"] = {
                "axes": [a, b],
                "rows": per_axis[a]["values"],
                "columns": per_axis[b]["values"],
                "rate": [[_rate(cells[(x, y)])["rate"] for y in per_axis[b]["values"]] for x in per_axis[a]["values"]],
            }
    baseline = [r for r in records if r.get("baseline")]
    failures = Counter((r["failure"] or {}).get("kind", "steps incomplete") for r in records if not r["survived"])
    return {
        "trials": len(records),
        "overall": _rate(records),
        "baseline": {**_rate(baseline), "margins": _margins(baseline)},
        "perturbed": {
            **_rate([r for r in records if not r.get("baseline")]),
            "margins": _margins([r for r in records if not r.get("baseline")]),
        },
        "per_axis": per_axis,
        "pairs": pairs,
        "push_directions": _push_directions(records) if set(PUSH_VELOCITY_AXES) & set(axes) else {},
        "failures": dict(failures),
        "nominal": {k: value_key(v) for k, v in nominal.items()},
    }


def heat_maps(summary: Mapping[str, Any], out: Path) -> list[Path]:
    """One PNG per pair of axes (success rate), in ``out``; returns the files."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    from planner.atomic import atomic_path  # noqa: PLC0415

    files = []
    for name, pair in summary["pairs"].items():
        a, b = pair["axes"]
        grid = [[math.nan if v is None else v for v in row] for row in pair["rate"]]
        fig, ax = plt.subplots(figsize=(1.2 + 0.8 * len(pair["columns"]), 1.0 + 0.5 * len(pair["rows"])))
        im = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto", origin="lower")
        ax.set_xticks(range(len(pair["columns"])), pair["columns"])
        ax.set_yticks(range(len(pair["rows"])), pair["rows"])
        ax.set_xlabel(b)
        ax.set_ylabel(a)
        for i, row in enumerate(grid):
            for j, v in enumerate(row):
                if not math.isnan(v):
                    ax.text(j, i, f"{v:.0%}", ha="center", va="center", fontsize=8)
        fig.colorbar(im, ax=ax, label="survived")
        ax.set_title(f"success rate: {name}")
        fig.tight_layout()
        path = out / f"heat_{a}_{b}.png"
        out.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=90, format="png")
        plt.close(fig)
        files.append(path)
    return files


def _fmt(v: Any, scale: float = 1.0, unit: str = "", none: str = "n/a") -> str:
    if v is None:
        return none
    if isinstance(v, float):
        return f"{v * scale:.3g}{unit}"
    return f"{v}{unit}"


def _pct(rate: Mapping[str, Any]) -> str:
    r = rate.get("rate")
    return "n/a" if r is None else f"{rate['survived']}/{rate['trials']} ({r:.0%})"


def markdown(summary: Mapping[str, Any], command: str, images: Sequence[Path] = ()) -> str:
    """``sweep.md``: the summary as tables."""
    lines = [
        "# Sweep",
        "",
        f"`{command}`",
        "",
        f"{summary['trials']} trials; survived {_pct(summary['overall'])} "
        "(survival: no fall, no failure, every planned step completed).",
        "",
        f"| | survived | survived with <= {FEW_SLIPS} slip | friction margin p05 median (worst) "
        "| CoM error rms median (worst) | landing error max median (worst) | slip events median (worst) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in ("baseline", "perturbed"):
        s = summary[name]
        m = s["margins"]
        mu, com, land = m["friction_margin_p05"], m["com_error_rms"], m["landing_error_max"]
        lines.append(
            f"| {name} | {_pct(s)} | {s.get('survived_few_slips', 'n/a')}/{s['trials']} "
            f"| {_fmt(mu['median'])} ({_fmt(mu['worst'])}) "
            f"| {_fmt(com['median'], 1e3, ' mm')} ({_fmt(com['worst'], 1e3, ' mm')}) "
            f"| {_fmt(land['median'], 1e3, ' mm')} ({_fmt(land['worst'], 1e3, ' mm')}) "
            f"| {_fmt(m['slip_events']['median'])} ({_fmt(m['slip_events']['worst'])}) |"
        )
    lines += ["", "## Success rate per axis value", ""]
    for axis, info in summary["per_axis"].items():
        nominal = summary["nominal"].get(axis)
        cells = " | ".join(f"{v}: {_pct(info['rate'][v])}" for v in info["values"])
        lines.append(f"- **{axis}** (nominal {nominal}): {cells}")
        for direction, ext in info["extremes"].items():
            lines.append(
                f"  - {direction}: largest survived by every trial {_fmt(ext['largest_survived'], none='none')}, "
                f"smallest with a failure {_fmt(ext['smallest_failed'], none='none')}"
            )
    if summary["push_directions"]:
        lines += [
            "",
            "## Pushes by direction",
            "",
            "| direction (deg, 0 = forward, 90 = left) | largest \\|dv\\| survived by every trial "
            "| smallest \\|dv\\| with a failure |",
            "|---|---|---|",
        ]
        for deg, ext in summary["push_directions"].items():
            lines.append(
                f"| {deg} | {_fmt(ext['largest_survived'], unit=' m/s', none='none')} "
                f"| {_fmt(ext['smallest_failed'], unit=' m/s', none='none')} |"
            )
    if summary["pairs"]:
        lines += ["", "## Pairs of axes", ""]
        for name, pair in summary["pairs"].items():
            a, b = pair["axes"]
            lines += [
                f"### {name}",
                "",
                f"| {a} \\ {b} | " + " | ".join(pair["columns"]) + " |",
                "|---" * (len(pair["columns"]) + 1) + "|",
            ]
            for x, row in zip(pair["rows"], pair["rate"], strict=True):
                lines.append(f"| {x} | " + " | ".join("n/a" if v is None else f"{v:.0%}" for v in row) + " |")
            image = next((p for p in images if p.name == f"heat_{a}_{b}.png"), None)
            if image is not None:
                lines += ["", f"![{name}]({image.name})"]
            lines.append("")
    if summary["failures"]:
        lines += ["", "## Failures by kind", ""]
        lines += [f"- {kind}: {n}" for kind, n in sorted(summary["failures"].items())]
    return "\n".join(lines) + "\n"
