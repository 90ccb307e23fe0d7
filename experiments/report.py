"""``python -m experiments.report --out DIR``: the paper's case studies walked in physics, and the
validation report.

For every case study (:data:`CASES`: ``inclined``, ``concave``, ``convex`` and ``mocap_board``
as the paper gives them (Figs. 7 and Table I), plus ``inclined_rolls`` and ``inclined_rises``, Fig.
7a-b scaled to what the biped can reach) and every seed, walk the plan with ``double_support_fraction`` 0, 0.25 and 0.5
(``python -m experiments.walk`` in a subprocess per run, in parallel over the machine's cores,
re-running nothing already complete), then write ``DIR/report.md`` with

* per terrain: metrics across seeds (median and range) and the failure reasons;
* the double-support comparison (peak CoM velocity planned and simulated, peak friction use,
  tracking error) -- the paper's Fig. 4 claim under physics;
* the feasibility prediction (``planner.feasibility``: least mu per phase, before simulation)
  against what MuJoCo measured (the largest |f_t|/f_n of a loaded foot's total force, per phase);
* per step: planned vs realised apex velocity, touchdown time, landing position, CoP excursion and
  peak friction use; figures (phase portraits with physics on top, CoM in time) and one mp4 per
  terrain.

A seed is the preset's seed (random terrain of ``inclined``) and, with ``--terrain-noise``, the
seed of heightfield noise the planner does not know about. ``--readme FILE`` also rewrites the
section of FILE between ``<!-- report:begin -->`` and ``<!-- report:end -->`` with the headline
table and one video frame per terrain (copied next to FILE under ``docs/report/``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

import planner
from experiments.rundir import STATUS_DONE, STATUS_FAILED, write_json
from planner.feasibility import PhaseCheck, check_plan
from planner.presets import PRESETS, build_preset
from planner.spec import spec_to_dict


@dataclass(frozen=True)
class Case:
    """A case study: a preset, possibly with overrides, and why it is in the report."""

    name: str
    preset: str
    overrides: tuple[str, ...] = ()
    note: str = ""


WALKABLE_SWING = ("step_width=0.225", "lift_fraction=0")  # the walkable presets' values (planner/presets.py)
CASES = (
    Case("inclined", "inclined", (), "the paper's Fig. 7a-b parameters"),
    Case(
        "inclined_rolls",
        "inclined",
        ("step_length=0.35", "apex_velocity=0.45", "max_rise=0", *WALKABLE_SWING),
        "what physics allows of Fig. 7a-b: its random 10 deg foothold rolls kept, steps shortened to 0.35 m "
        "and the height differences removed",
    ),
    Case(
        "inclined_rises",
        "inclined",
        ("step_length=0.35", "apex_velocity=0.45", "max_rise=0.03", *WALKABLE_SWING),
        "inclined_rolls with height differences of up to 3 cm between consecutive footholds (the paper's 0.2 m "
        "scaled down 7 times)",
    ),
    Case("concave", "concave", (), "Fig. 7c as the authors' release shapes it"),
    Case("convex", "convex", (), "Fig. 7d as the authors' release shapes it"),
    Case("mocap_board", "mocap_board", (), "Table I"),
)
CASE_NAMES = {c.name: c for c in CASES}
DS_FRACTIONS = (0.0, 0.25, 0.5)
DEFAULT_DS = 0.25  # the paper's "25 % of each step"
SEEDS = 5
FINISHED = (STATUS_DONE, STATUS_FAILED)  # deterministic outcomes: never re-run
BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"
TARGETS = {  # issue 5: the bar each case study is held to
    "com_error_rms": 0.05,
    "landing_error_max": 0.03,
}


@dataclass(frozen=True)
class Run:
    """One walk of the report's matrix."""

    case: Case
    seed: int
    ds: float
    video: bool = False

    @property
    def name(self) -> str:
        """Stable directory name (independent of the matrix it belongs to)."""
        return f"{self.case.name}-ds{self.ds:g}-s{self.seed}"

    def command(self, out: Path, noise: float, overrides: Sequence[str]) -> list[str]:
        """The ``experiments.walk`` command line of this run."""
        cmd = [sys.executable, "-m", "experiments.walk", "--preset", self.case.preset, "--seed", str(self.seed)]
        sets = [*self.case.overrides, f"double_support_fraction={self.ds:g}", *overrides]
        cmd += [f"--set={o}" for o in sets]
        cmd += ["--terrain-noise", f"{noise:g}", "--out", str(out), "--no-progress"]
        return cmd + (["--video"] if self.video else [])


def run_status(path: Path) -> str | None:
    """The status recorded in a run directory, if any."""
    try:
        data = json.loads((path / "status.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return data.get("status") if isinstance(data, dict) else None


def execute(runs: Sequence[Run], root: Path, jobs: int, noise: float, overrides: Sequence[str]) -> None:
    """Run what is not complete yet, ``jobs`` at a time, printing progress."""
    todo = [r for r in runs if run_status(root / r.name) not in FINISHED]
    print(
        f"{len(runs) - len(todo)} of {len(runs)} runs already complete; running {len(todo)} on {jobs} cores", flush=True
    )
    t0 = time.perf_counter()

    def one(r: Run) -> tuple[Run, int, float]:
        out = root / r.name
        out.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        with (out / "stdout.txt").open("w") as log:
            code = subprocess.run(
                r.command(out, noise, overrides), stdout=log, stderr=subprocess.STDOUT, check=False
            ).returncode
        return r, code, time.perf_counter() - start

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(one, r) for r in todo]
        for i, fut in enumerate(as_completed(futures), 1):
            r, code, dt = fut.result()
            print(
                f"[{i}/{len(todo)}] {r.name}: {run_status(root / r.name)} (exit {code}, {dt:.0f} s; {time.perf_counter() - t0:.0f} s elapsed)",
                flush=True,
            )


def _load(root: Path, r: Run) -> dict[str, Any] | None:
    try:
        return json.loads((root / r.name / "metrics.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{v * scale:.{digits}g}"


def _median_range(values: list[Any], scale: float = 1.0) -> str:
    vals = [float(v) for v in values if v is not None and not (isinstance(v, float) and not math.isfinite(v))]
    if not vals:
        return "n/a"
    med, lo, hi = float(np.median(vals)), min(vals), max(vals)
    if lo == hi:
        return _fmt(med, scale)
    return f"{_fmt(med, scale)} [{_fmt(lo, scale)}, {_fmt(hi, scale)}]"


def distinct_terrains(case: Case, seeds: int, noise: float) -> int:
    """How many different walks the seeds of a case are: the seed draws the random terrain of a
    preset that has one (``inclined``) and the heightfield noise; a preset without either gives
    the same spec for every seed, and runs are bitwise deterministic, so its seeds are one walk.
    """
    if noise > 0 or seeds <= 1:
        return seeds
    overrides = dict(o.split("=", 1) for o in case.overrides)
    specs = {json.dumps(spec_to_dict(build_preset(case.preset, s, overrides)), sort_keys=True) for s in range(seeds)}
    return len(specs)


def seed_note(passed: int, runs: int, distinct: int) -> str:
    """``"5 of 5"``, or ``"5 of 5 (1 terrain)"`` when the seeds are fewer distinct walks."""
    return f"{passed} of {runs}" + (f" ({distinct} terrain{'s' if distinct != 1 else ''})" if distinct < runs else "")


def terrain_table(root: Path, case: Case, seeds: int) -> tuple[list[str], dict[str, Any]]:
    """Markdown rows of one terrain's metrics across seeds at the default double support."""
    ms = [m for s in range(seeds) if (m := _load(root, Run(case, s, DEFAULT_DS))) is not None]
    rows = [
        ("runs", str(len(ms))),
        ("fell", f"{sum(bool(m.get('fell')) for m in ms)} of {len(ms)}"),
        ("failed", f"{sum(m.get('failure') is not None for m in ms)} of {len(ms)}"),
        (
            "steps completed / planned",
            _median_range([m.get("steps_completed") for m in ms]) + f" / {ms[0].get('steps_planned') if ms else 'n/a'}",
        ),
        ("CoM error rms (mm)", _median_range([m.get("com_error_rms") for m in ms], 1e3)),
        ("CoM error max (mm)", _median_range([m.get("com_error_max") for m in ms], 1e3)),
        ("landing error max (mm)", _median_range([m.get("landing_error_max") for m in ms], 1e3)),
        ("slip events", _median_range([m.get("slip_events") for m in ms])),
        ("friction margin p05", _median_range([m.get("friction_margin_p05") for m in ms])),
        ("friction margin min", _median_range([m.get("friction_margin_min") for m in ms])),
        ("QP failures", _median_range([m.get("qp_failures") for m in ms])),
        ("CoP offset max (mm)", _median_range([m.get("cop_offset_max") for m in ms], 1e3)),
        ("real-time factor", _median_range([m.get("real_time_factor") for m in ms])),
    ]
    failures = sorted({m["failure"] for m in ms if m.get("failure")})
    ok = [
        m
        for m in ms
        if not m.get("fell")
        and m.get("failure") is None
        and m.get("steps_completed") == m.get("steps_planned")
        and m.get("qp_failures") == 0
        and m.get("slip_events") == 0
        and (m.get("com_error_rms") or math.inf) <= TARGETS["com_error_rms"]
        and (m.get("landing_error_max") or math.inf) <= TARGETS["landing_error_max"]
    ]
    lines = ["| metric | median [min, max] over seeds |", "|---|---|", *[f"| {k} | {v} |" for k, v in rows]]
    summary = {"runs": len(ms), "passed": len(ok), "failures": failures, "rows": dict(rows)}
    return lines, summary


def _peak_sim_velocity(root: Path, r: Run) -> float | None:
    try:
        log = np.load(root / r.name / "log.npz")
    except OSError:
        return None
    v = log["com_velocity_sim"][:, 0]
    return float(np.max(v)) if v.size else None


def _plan_json(root: Path, r: Run) -> dict[str, Any] | None:
    try:
        plan = json.loads((root / r.name / "plan.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return plan if isinstance(plan, dict) else None


def swing_figures(plan: dict[str, Any]) -> tuple[float | None, float | None]:
    """(median swing duration [s], peak swing-foot acceleration norm [m/s^2]) of a plan's JSON.

    A swing runs from a foothold's ``lift_time`` to the ``land_time`` of the same foot's next
    foothold (``footholds``, in time order); the acceleration is the plan's
    ``{side}_foot_acceleration`` over the samples where ``{side}_contact`` is false. The
    multi-contact windows take their time from the swing (the apex-to-apex time is fixed by the
    phase curves), so these show what a longer window asks of the swing leg.
    """
    try:
        footholds = [(f["foot"], f["land_time"], f["lift_time"]) for f in plan["footholds"]]
        tr = plan["trajectory"]
        swinging = {side: ~np.asarray(tr[f"{side}_contact"], dtype=bool) for side in ("left", "right")}
        acc = {side: np.asarray(tr[f"{side}_foot_acceleration"], dtype=float) for side in swinging}
    except (KeyError, TypeError, ValueError):
        return None, None
    durations = [
        land - lift
        for side in swinging
        for (_, _, lift), (_, land, _) in pairwise(f for f in footholds if f[0] == side)
        if lift is not None
    ]
    peaks = [float(np.linalg.norm(acc[s][swinging[s]], axis=1).max()) for s in swinging if swinging[s].any()]
    return (float(np.median(durations)) if durations else None), (max(peaks) if peaks else None)


def ds_table(root: Path, case: Case, seeds: int) -> list[str]:
    """The double-support comparison of one terrain: medians [ranges] over seeds."""
    lines = [
        "| double_support_fraction | planned peak xdot, single contact (m/s) | planned peak xdot, with windows (m/s) "
        "| simulated peak xdot (m/s) | planned swing duration (s) | planned peak swing-foot acceleration (m/s^2) "
        "| peak friction use | CoM error rms (mm) | runs without failure |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for ds in DS_FRACTIONS:
        cols: dict[str, list[Any]] = {k: [] for k in ("single", "windows", "sim", "swing", "swing_acc", "use", "rms")}
        ok = total = 0
        for seed in range(seeds):
            r = Run(case, seed, ds)
            m = _load(root, r)
            if m is None:
                continue
            total += 1
            ok += m.get("failure") is None
            plan = _plan_json(root, r) or {}
            peaks = plan.get("velocity_peaks") or {}
            swing, swing_acc = swing_figures(plan)
            use = [s["peak_friction_use"] for s in m.get("per_step", []) if s.get("peak_friction_use") is not None]
            cols["single"].append(peaks.get("sagittal_single_contact"))
            cols["windows"].append(peaks.get("sagittal_with_windows"))
            cols["sim"].append(_peak_sim_velocity(root, r))
            cols["swing"].append(swing)
            cols["swing_acc"].append(swing_acc)
            cols["use"].append(max(use) if use else None)
            cols["rms"].append(m.get("com_error_rms"))
        lines.append(
            f"| {ds:g} | {_median_range(cols['single'])} | {_median_range(cols['windows'])} | {_median_range(cols['sim'])} | "
            f"{_median_range(cols['swing'])} | {_median_range(cols['swing_acc'])} | "
            f"{_median_range(cols['use'])} | {_median_range(cols['rms'], 1e3)} | {ok} of {total} |"
        )
    return lines


def friction_rows(root: Path, case: Case) -> list[tuple[PhaseCheck, float | None]] | None:
    """Per phase: the planner's least-mu prediction and MuJoCo's measured demand (seed 0, default
    ds): the largest |F_t|/F_n of a loaded foot's total force; None when the run never started.
    """
    r = Run(case, 0, DEFAULT_DS)
    try:
        manifest = json.loads((root / r.name / "manifest.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    plan = planner.plan(planner.spec_from_dict(manifest["config"]["spec"]))
    mu = plan.terrain.friction
    try:
        log = np.load(root / r.name / "log.npz")
        t = log["t"]
        net = np.fmax(log["left_net_friction_use"], log["right_net_friction_use"]) * mu
    except OSError:  # the run ended before simulating (e.g. an unreachable plan): prediction only
        t, net = np.zeros(0), np.zeros(0)
    rows = []
    for c in check_plan(plan):
        sel = (t >= c.start) & (t <= c.end)
        rows.append((c, float(np.nanmax(net[sel])) if np.any(sel) and np.isfinite(net[sel]).any() else None))
    return rows


def feasibility_table(root: Path, case: Case) -> list[str]:
    """Planner's least-mu prediction per phase vs MuJoCo's measured friction use (seed 0, default ds)."""
    rows = friction_rows(root, case)
    if rows is None:
        return ["(no run)"]
    lines = [
        "| phase | step | t (s) | predicted least mu | measured max \\|F_t\\|/F_n of a loaded foot's total force | available mu | prediction |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, measured in rows:
        verdict = "feasible" if c.feasible else "**infeasible**"
        lines.append(
            f"| {c.kind} | {c.step} | {c.start:.2f}-{c.end:.2f} | {_fmt(c.mu_required)} | {_fmt(measured)} | "
            f"{_fmt(c.mu_available)} | {verdict} |"
        )
    return lines


def key_figures(root: Path, cases: Sequence[Case], seeds: int) -> list[str]:
    """Bullet points of the numbers the README's discussion rests on (medians over seeds)."""
    out = []
    for case in cases:
        ms = {
            ds: [m for s in range(seeds) if (m := _load(root, Run(case, s, ds))) and m.get("com_error_rms") is not None]
            for ds in DS_FRACTIONS
        }
        if not ms[DEFAULT_DS]:
            continue
        planned, simulated, rms, swing, swing_acc = [], [], [], [], []
        for ds in DS_FRACTIONS:
            peaks, sims, durations, accelerations = [], [], [], []
            for s in range(seeds):
                r = Run(case, s, ds)
                plan = _plan_json(root, r)
                vp = (plan or {}).get("velocity_peaks")
                if plan is None or not isinstance(vp, dict):
                    continue
                peaks.append(vp.get("sagittal_with_windows") if ds else vp.get("sagittal_single_contact"))
                sims.append(_peak_sim_velocity(root, r))
                duration, acceleration = swing_figures(plan)
                durations.append(duration)
                accelerations.append(acceleration)
            planned.append(_median_range(peaks))
            simulated.append(_median_range(sims))
            rms.append(_median_range([m["com_error_rms"] for m in ms[ds]], 1e3))
            swing.append(_median_range(durations))
            swing_acc.append(_median_range(accelerations))
        line = (
            f"**{case.name}**: peak sagittal CoM velocity planned {' / '.join(planned)} m/s and simulated "
            f"{' / '.join(simulated)} m/s, CoM error rms {' / '.join(rms)} mm, planned swing "
            f"{' / '.join(swing)} s with peak swing-foot acceleration {' / '.join(swing_acc)} m/s^2 at "
            f"double_support_fraction {' / '.join(f'{d:g}' for d in DS_FRACTIONS)}"
        )
        rows = friction_rows(root, case) or []
        ratio = {
            k: [meas / c.mu_required for c, meas in rows if c.kind == k and meas is not None and c.mu_required > 0]
            for k in ("single", "double")
        }
        if ratio["single"] and ratio["double"]:
            line += (
                f"; MuJoCo's friction demand per phase over the planner's prediction: median {np.median(ratio['single']):.2f} "
                f"in single support, {np.median(ratio['double']):.2f} in double support"
            )
        cop = [st["cop_excursion"] for m in ms[DEFAULT_DS] for st in m.get("per_step", []) if st.get("cop_excursion")]
        if cop:
            line += f"; CoP excursion from the planned point foothold: median {np.median(cop) * 1e3:.0f} mm (the sole's half length is 120 mm)"
        out.append(f"- {line}.")
    return out


def per_step_table(root: Path, case: Case) -> list[str]:
    """Plan vs physics per step (seed 0, default ds)."""
    m = _load(root, Run(case, 0, DEFAULT_DS))
    if m is None:
        return ["(no run)"]
    lines = [
        "| step | foot | apex xdot plan / sim (m/s) | apex ydot plan / sim (m/s) | touchdown t plan / sim (s) "
        "| landing error (mm) | CoP excursion (mm) | peak friction use |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in m.get("per_step", []):
        pv, sv = s.get("planned_apex_velocity") or [None, None], s.get("apex_velocity") or [None, None]
        lines.append(
            f"| {s['step']} | {s['foot']} | {_fmt(pv[0])} / {_fmt(sv[0])} | {_fmt(pv[1], 1, 2)} / {_fmt(sv[1], 1, 2)} "
            f"| {_fmt(s.get('planned_touchdown_time'))} / {_fmt(s.get('touchdown_time'))} "
            f"| {_fmt(s.get('landing_error'), 1e3)} | {_fmt(s.get('cop_excursion'), 1e3)} | {_fmt(s.get('peak_friction_use'))} |"
        )
    return lines


def extract_frame(video: Path, out: Path, fraction: float = 0.5) -> bool:
    """Save the frame ``fraction`` of the way through ``video`` as a PNG."""
    try:
        import imageio.v2 as iio  # noqa: PLC0415

        frames = list(iio.mimread(str(video), memtest=False))
        frame = frames[max(0, min(len(frames) - 1, int(fraction * len(frames))))]
        iio.imwrite(str(out), frame)
        return True
    except (OSError, ValueError, RuntimeError, IndexError):
        return False


def write_report(root: Path, out: Path, cases: Sequence[Case], seeds: int, noise: float) -> dict[str, Any]:
    """Assemble report.md (and its figures, videos and frames) from the runs under ``root``."""
    figs, vids, frames = out / "figures", out / "videos", out / "frames"
    for d in (figs, vids, frames):
        d.mkdir(parents=True, exist_ok=True)
    md = [
        "# footplace validation report: the paper's very rough terrains, walked in physics",
        "",
        f"Generated by `python -m experiments.report` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
        f"Seeds per terrain: {seeds}; heightfield noise unknown to the planner: {noise * 1e3:g} mm. "
        f"Each run: plan -> mink IK -> OSQP whole-body QP at 1 kHz -> MuJoCo (`python -m experiments.walk`); "
        f"the raw run directories are under `{root.name}/`.",
        "",
    ]
    md += ["## Key figures", "", *key_figures(root, cases, seeds), ""]
    summary: dict[str, Any] = {"_key_figures": key_figures(root, cases, seeds)}
    for case in cases:
        preset = case.name
        lines, s = terrain_table(root, case, seeds)
        s["distinct"] = distinct_terrains(case, seeds, noise)
        summary[preset] = s
        changes = f" with `{' '.join(case.overrides)}`" if case.overrides else ""
        md += [
            f"## {preset}",
            "",
            f"Preset `{case.preset}`{changes}: {case.note}. Source: {PRESETS[case.preset].source}.",
            "",
        ]
        same = ""
        if s["distinct"] < s["runs"]:
            same = (
                f" The preset has no random element and no heightfield noise was asked, so the {s['runs']} seeds "
                f"are {s['distinct']} distinct walk{'s' if s['distinct'] != 1 else ''} (runs are bitwise deterministic); "
                "`--terrain-noise M` makes each seed a different terrain."
            )
        md += [
            f"Across seeds at double_support_fraction {DEFAULT_DS}: **{s['passed']} of {s['runs']}** runs meet every "
            f"target.{same}",
            "",
        ]
        md += [*lines, ""]
        if s["failures"]:
            md += ["Failures (exactly why):", ""] + [f"- {f}" for f in s["failures"]] + [""]
        md += ["### Multi-contact windows (medians [ranges] over seeds)", "", *ds_table(root, case, seeds), ""]
        md += [
            "### Friction: prediction before simulation vs MuJoCo (seed 0)",
            "",
            *feasibility_table(root, case),
            "",
        ]
        md += ["### Plan vs physics per step (seed 0)", "", *per_step_table(root, case), ""]
        src = root / Run(case, 0, DEFAULT_DS, video=True).name
        for name in ("phase.png", "com.png"):
            if (src / "plots" / name).is_file():
                shutil.copy(src / "plots" / name, figs / f"{preset}_{name}")
                md += [f"![{preset} {name}](figures/{preset}_{name})", ""]
        if not (src / "walk.mp4").is_file():
            md += ["No video: the run ended before any simulation (see the failures above).", ""]
        if (src / "walk.mp4").is_file():
            shutil.copy(src / "walk.mp4", vids / f"{preset}.mp4")
            md += [f"Video: [videos/{preset}.mp4](videos/{preset}.mp4)", ""]
            if extract_frame(vids / f"{preset}.mp4", frames / f"{preset}.png"):
                summary[preset]["frame"] = str(frames / f"{preset}.png")
    (out / "report.md").write_text("\n".join(md) + "\n")
    write_json(out / "summary.json", summary)
    return summary


_UNREACHABLE = re.compile(
    r"unreachable at t = (?P<t>[\d.]+) s \(step (?P<step>\d+); (?P<phase>[^:]*)\): IK (?P<what>.*?) with "
    r"(?P<joint>\w+) = (?P<value>[-\d.]+) \(range"
)


def short_reason(failure: str) -> str:
    """A one-line summary of a failure reason for the headline table."""
    m = _UNREACHABLE.search(failure)
    if m:
        what = m["what"].split(" residual")[0].replace("com", "CoM")
        return f"IK out of reach at step {m['step']}: {m['joint']} at its limit ({what} missed)"
    return failure.split(";", maxsplit=1)[0][:90]


def update_readme(readme: Path, summary: dict[str, Any], out: Path) -> None:
    """Rewrite the README section between the report markers (table and frames)."""
    text = readme.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{readme} has no {BEGIN} ... {END} section to update")
    docs = readme.parent / "docs" / "report"
    docs.mkdir(parents=True, exist_ok=True)
    rows = [
        "| terrain | runs meeting every target | CoM error rms (mm) | landing error max (mm) | slip events | friction margin p05 | failures |",
        "|---|---|---|---|---|---|---|",
    ]
    images = []
    for preset, s in summary.items():
        if preset.startswith("_"):
            continue
        r = s["rows"]
        fails = "; ".join(sorted({short_reason(f) for f in s["failures"]})) or "none"
        rows.append(
            f"| {preset} | {seed_note(s['passed'], s['runs'], s.get('distinct', s['runs']))} | {r['CoM error rms (mm)']} | {r['landing error max (mm)']} | {r['slip events']} | {r['friction margin p05']} | {fails} |"
        )
        if s.get("frame"):
            shutil.copy(s["frame"], docs / f"{preset}.png")
            images.append(f"![{preset}](docs/report/{preset}.png)")
    # publish the report next to the README (figures and frames; videos stay in the report directory)
    shutil.copy(out / "summary.json", docs / "summary.json")
    videos = os.path.relpath(out / "videos", docs)
    (docs / "report.md").write_text((out / "report.md").read_text().replace("(videos/", f"({videos}/"))
    shutil.copytree(out / "figures", docs / "figures", dirs_exist_ok=True)
    body = [
        BEGIN,
        f"Generated by `python -m experiments.report --out {out} --readme {readme.name}`; do not edit by hand. "
        "The full report (tables per terrain, the double-support comparison, the friction prediction against "
        "MuJoCo, plan vs physics per step, figures) is [docs/report/report.md](docs/report/report.md); the videos "
        f"are in `{out}/videos/`.",
        "",
        *rows,
        "",
        *summary.get("_key_figures", []),
        "",
        " ".join(images),
        END,
    ]
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    readme.write_text(head + "\n".join(body) + tail)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(prog="python -m experiments.report", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="report directory (runs go to DIR/runs)")
    p.add_argument(
        "--cases",
        default=",".join(c.name for c in CASES),
        help="comma-separated case studies: " + ", ".join(CASE_NAMES),
    )
    p.add_argument("--seeds", type=int, default=SEEDS)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--terrain-noise", type=float, default=0.0, metavar="M")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="applied to every run")
    p.add_argument("--readme", help="README file whose report section to rewrite")
    args = p.parse_args(argv)
    names = [x for x in args.cases.split(",") if x]
    unknown = [x for x in names if x not in CASE_NAMES]
    if unknown or args.seeds < 1 or args.jobs < 1:
        print(f"error: unknown cases {unknown} (valid: {', '.join(CASE_NAMES)}) or bad --seeds/--jobs", file=sys.stderr)
        return 2
    cases = [CASE_NAMES[x] for x in names]
    out = Path(args.out)
    root = out / "runs"
    runs = [
        Run(pr, s, ds, video=(s == 0 and ds == DEFAULT_DS))
        for pr in cases
        for s in range(args.seeds)
        for ds in DS_FRACTIONS
    ]
    execute(runs, root, args.jobs, args.terrain_noise, args.set)
    summary = write_report(root, out, cases, args.seeds, args.terrain_noise)
    if args.readme:
        update_readme(Path(args.readme), summary, out)
    print(f"report: {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
