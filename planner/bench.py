"""``python -m planner bench``: speed and exactness of the planner, with an in-process baseline.

Prints the median time of :func:`planner.plan` on the 25-step ``inclined`` preset (lateral search,
multi-contact windows and 1 kHz sampling included), the largest transition error against the
closed form of :mod:`planner.reference` on the same terrain with sharp CoM-surface corners, and
the same two figures for the paper's integrator (Eqs. 15-17, eps = 1e-4 s) as the baseline.
"""

from __future__ import annotations

import statistics
import time

from planner.pipeline import plan
from planner.plan import Plan
from planner.presets import build_preset
from planner.reference import lipm_transition
from planner.spec import GaitSpec

TARGET_MS = 50.0  # ms: the median plan() time on the 25-step inclined preset is held to this on 2 cores
PAPER_EPSILON = 1e-4  # s, the authors' released code's integration step


def transition_errors(p: Plan) -> tuple[float, float]:
    """Largest |x| and |xdot| errors of the plan's transitions against the closed form."""
    spec = p.spec
    h, g = spec.com_height, spec.gravity
    om2 = []
    for s in p.steps:
        z_ref = p.terrain.height_at(s.cop[0], 0.0)
        om2.append(g / (z_ref + h - s.cop[2]))
    ex = ev = 0.0
    for tr in p.transitions:
        a, b = p.steps[tr.index], p.steps[tr.index + 1]
        x, v = lipm_transition(
            a.cop[0], a.apex_velocity[0], om2[tr.index], b.cop[0], b.apex_velocity[0], om2[tr.index + 1]
        )
        ex = max(ex, abs(tr.com[0] - x))
        ev = max(ev, abs(tr.velocity[0] - v))
    return ex, ev


def _time(spec: GaitSpec, repeats: int) -> tuple[list[float], Plan]:
    result = plan(spec)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = plan(spec)
        times.append(time.perf_counter() - t0)
    return times, result


def run_bench(repeats: int = 21, paper: bool = True) -> None:
    """Run and print the benchmark."""
    # the paper's method: flat feet on its fixed-height surface; heel-to-toe is timed below
    paper_method = {"com_surface": '"fixed"', "reach.rolling": "false"}
    spec = build_preset("inclined", seed=0, overrides=paper_method)
    times, result = _time(spec, repeats)
    med = statistics.median(times) * 1e3
    q = statistics.quantiles(times, n=10) if len(times) >= 2 else [times[0]] * 9  # noqa: PLR2004
    print(
        f"plan() on preset 'inclined' (seed 0): {len(result.steps)} steps, "
        f"{result.duration:.2f} s of trajectory at {1 / spec.dt:.0f} Hz"
    )
    print(
        f"  median {med:.1f} ms over {repeats} runs (p10 {q[0] * 1e3:.1f}, p90 {q[-1] * 1e3:.1f} ms); "
        f"target <= {TARGET_MS:.0f} ms: {'met' if med <= TARGET_MS else 'NOT met'}"
    )
    reach_spec = build_preset("inclined", seed=0)
    r_times, r_plan = _time(reach_spec, max(3, repeats // 4))
    r_med = statistics.median(r_times) * 1e3
    print(
        f'  on the preset\'s own "reach" CoM surface: median {r_med:.1f} ms '
        f"({r_plan.info.get('reach_passes')} planning passes; {r_med / med:.1f}x the fixed surface)"
    )
    sharp = build_preset("inclined", seed=0, overrides={"surface_blend": "0", **paper_method})
    s_times, s_plan = _time(sharp, max(3, repeats // 4))
    ex, ev = transition_errors(s_plan)
    s_med = statistics.median(s_times) * 1e3
    print("exactness, the same terrain with sharp CoM-surface corners (closed form per step):")
    print(f"  exact integrator: max transition error {ex:.2e} m, {ev:.2e} m/s; median {s_med:.1f} ms")
    if paper:
        paper_spec = build_preset(
            "inclined",
            seed=0,
            overrides={
                "surface_blend": "0",
                **paper_method,
                "integrator.method": '"paper"',
                "integrator.epsilon": str(PAPER_EPSILON),
            },
        )
        t0 = time.perf_counter()
        p_plan = plan(paper_spec)
        p_time = (time.perf_counter() - t0) * 1e3
        pex, pev = transition_errors(p_plan)
        print(
            f"  baseline, paper integrator (Eqs. 15-17, eps = {PAPER_EPSILON:g} s): "
            f"max transition error {pex:.2e} m, {pev:.2e} m/s; {p_time:.0f} ms"
        )
        print(f"  ratios (paper / exact): time {p_time / s_med:.0f}x, position error {pex / max(ex, 1e-300):.1e}x")
