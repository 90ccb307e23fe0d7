r"""The one module that touches OSQP: a persistent sparse QP with a fixed sparsity pattern.

Solves

.. math::

    \min_x \tfrac12 x^T P x + q^T x \quad \text{s.t.} \quad l \le A x \le u

with P (n x n, symmetric positive semidefinite) and A (m x n). The sparsity of P and A is fixed
once, from *structural* boolean masks (never from values: scipy drops numerical zeros, which
would change the number of non-zeros between ticks). Every :meth:`SparseQP.solve` hands the
dense P and A; their values at the mask positions (P's upper triangle, column-major = CSC data
order) are gathered and sent to OSQP with ``update`` (no re-setup) and the solve is
warm-started from the previous one. After a failed solve the next one is warm-started from the
last *successful* iterate, never from the failed one.

A solve succeeds when OSQP reports ``solved``, or ``solved inaccurate`` with primal and dual
residuals below ``QPSettings.inaccurate_tolerance`` (if ``accept_inaccurate``). A failed
solution carries ``x = None``: its iterate (possibly garbage such as 2e9) is never handed back.
OSQP catches a SIGINT that arrives while it solves and just stops early (status
``interrupted``), which would hide a user's Ctrl-C behind one failed tick; the signal is raised
again after such a solve, so the process's handler sees it (found by a test that interrupts a
walk: 5 of 20 Ctrl-Cs at random times landed inside a solve and the walk ran on; 0 of 20 since).
Non-finite data is not sent to OSQP (it would iterate to ``max_iter`` and return NaN); it gives
a failed solution with status ``"non-finite data"``. Malformed data (shapes, NaN bounds, l > u)
raises :class:`~controllers.errors.QPDataError`.
"""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from controllers.errors import QPDataError, QPSetupError

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

STATUS_NON_FINITE = "non-finite data"
_STATUS_NON_FINITE_VAL = -100  # not an OSQP status value
_SOLVED = int(osqp.SolverStatus.OSQP_SOLVED)
_SOLVED_INACCURATE = int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
_SIGINT = int(osqp.SolverStatus.OSQP_SIGINT)  # OSQP caught a SIGINT during the solve


@dataclass(frozen=True)
class QPSettings:
    """OSQP settings (see the OSQP 1.x docs), with the values measured to work at 1 kHz.

    Attributes:
        eps_abs, eps_rel: absolute and relative tolerances. OSQP's default 1e-3 gives errors of
            several N in the contact forces; 1e-4 about 1 N at half the iterations of 1e-5
            (measured on the walking QP: median 25 vs 55 iterations, same tracking).
        max_iter: ADMM iteration cap. 2000: the hardest ticks are lift-offs, where a foot's normal
            forces go to zero and the warm start is poor; measured on 10-step walks on the 10 deg
            slope at double_support_fraction 0.5, the most iterations any tick needed was 675 on
            ``models/biped`` and 1180 on ``models/biped_160`` (at 1000, that one tick ended
            "solved inaccurate" with residuals above ``inaccurate_tolerance``).
        time_limit: OSQP's wall-time cap per solve, in [s]; 0 disables it (the default): a
            wall-clock limit makes a simulated run depend on the machine's load (measured: a
            2 ms limit tripped at 0 iterations while another job loaded both cores, because OSQP
            counts the matrix update's refactorisation in its run time). ``max_iter`` bounds
            the work deterministically.
        check_termination: check convergence every this many iterations (OSQP's default 25
            forces at least 25 iterations even from a perfect warm start).
        polishing: OSQP solution polishing (no accuracy gain measured here, +50 % time).
        adaptive_rho: let OSQP adapt its step size.
        rho, sigma: ADMM parameters.
        scaling: Ruiz equilibration iterations.
        accept_inaccurate: count ``solved inaccurate`` as a success when the residuals are small.
        inaccurate_tolerance: largest primal/dual residual accepted for ``solved inaccurate``.
        fast_path: call OSQP's compiled solver object (``osqp.OSQP()._solver``: ``update_data_vec``,
            ``update_data_mat``, ``solve``) directly, skipping the Python wrapper's per-call
            bookkeeping (about 30 us per tick); falls back to the public API when absent.
    """

    eps_abs: float = 1e-4
    eps_rel: float = 1e-4
    max_iter: int = 2000
    time_limit: float = 0.0
    check_termination: int = 5
    polishing: bool = False
    adaptive_rho: bool = True
    rho: float = 0.1
    sigma: float = 1e-6
    scaling: int = 10
    accept_inaccurate: bool = True
    inaccurate_tolerance: float = 1e-2
    fast_path: bool = True

    def __post_init__(self) -> None:
        for name in ("eps_abs", "eps_rel", "rho", "sigma", "inaccurate_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"QPSettings.{name} must be a finite number > 0, got {value!r}")
        if self.max_iter < 1 or self.check_termination < 1 or self.time_limit < 0:
            raise ValueError("QPSettings: max_iter and check_termination must be >= 1, time_limit >= 0")


@dataclass(frozen=True)
class QPSolution:
    """The outcome of one solve; it carries its own evidence.

    Attributes:
        status: OSQP's status text (``"solved"``, ``"primal infeasible"``, ...) or
            ``"non-finite data"``.
        status_val: OSQP's status code (``-100`` for non-finite data).
        success: whether ``x`` may be used (see the module docstring).
        x: the primal solution, ``None`` unless ``success``.
        y: the dual solution, ``None`` unless ``success``.
        iterations: ADMM iterations.
        primal_residual, dual_residual: OSQP's residuals (inf when not solved).
        objective: objective value (nan when not solved).
        solve_time: OSQP's solve time, in [s].
        update_time: wall time of gathering and updating the data, in [s].
    """

    status: str
    status_val: int
    success: bool
    x: FloatArray | None
    y: FloatArray | None
    iterations: int
    primal_residual: float
    dual_residual: float
    objective: float
    solve_time: float
    update_time: float


def _upper_csc_indices(mask: BoolArray) -> tuple[NDArray[np.int_], NDArray[np.int_]]:
    """(rows, cols) of the True entries of ``mask`` in column-major (CSC data) order."""
    cols, rows = np.nonzero(mask.T)
    return rows, cols


class SparseQP:
    """A QP of fixed size and sparsity, solved repeatedly with changing values (module docstring).

    Args:
        p_mask: (n, n) structural non-zeros of P; symmetric; only the upper triangle is used.
        a_mask: (m, n) structural non-zeros of A.
        settings: OSQP settings.
    """

    def __init__(self, p_mask: BoolArray, a_mask: BoolArray, settings: QPSettings | None = None):
        p_mask = np.asarray(p_mask, dtype=bool)
        a_mask = np.asarray(a_mask, dtype=bool)
        n = p_mask.shape[0]
        if p_mask.shape != (n, n) or a_mask.ndim != 2 or a_mask.shape[1] != n:  # noqa: PLR2004
            raise QPDataError(f"mask shapes P {p_mask.shape}, A {a_mask.shape}: expected (n, n) and (m, n)")
        if not np.array_equal(p_mask, p_mask.T):
            raise QPDataError("P mask must be symmetric")
        self.n = n
        self.m = a_mask.shape[0]
        self.settings = settings or QPSettings()
        diag = np.eye(n, dtype=bool)
        self._p_rows, self._p_cols = _upper_csc_indices(np.triu(p_mask | diag))
        self._a_rows, self._a_cols = _upper_csc_indices(a_mask)
        self._solver: osqp.OSQP | None = None
        self._ext: Any = None  # OSQP's compiled solver object behind osqp.OSQP (fast path)
        self._infinity = float(osqp.constant("OSQP_INFTY"))
        self._last_x: FloatArray | None = None
        self._last_y: FloatArray | None = None
        self._restart = False

    @property
    def nnz(self) -> tuple[int, int]:
        """Structural non-zeros of (upper P, A)."""
        return len(self._p_rows), len(self._a_rows)

    def _check(self, p: FloatArray, q: FloatArray, a: FloatArray, lower: FloatArray, upper: FloatArray) -> None:
        shapes = {"P": (p.shape, (self.n, self.n)), "q": (q.shape, (self.n,)), "A": (a.shape, (self.m, self.n))}
        shapes |= {"l": (lower.shape, (self.m,)), "u": (upper.shape, (self.m,))}
        for name, (got, want) in shapes.items():
            if got != want:
                raise QPDataError(f"QP {name} has shape {got}, expected {want}")
        if np.isnan(lower).any() or np.isnan(upper).any():
            row = int(np.flatnonzero(np.isnan(lower) | np.isnan(upper))[0])
            raise QPDataError(f"QP bound row {row} is NaN (l = {lower[row]}, u = {upper[row]})")
        bad = lower > upper
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise QPDataError(f"QP row {row}: lower bound {lower[row]:.6g} > upper bound {upper[row]:.6g}")

    def solve(self, p: FloatArray, q: FloatArray, a: FloatArray, lower: FloatArray, upper: FloatArray) -> QPSolution:
        """Solve with these values (dense P and A; only the mask positions are read).

        Raises:
            QPDataError: wrong shapes, NaN bounds or l > u.
            QPSetupError: OSQP rejects the problem at setup (e.g. non-convex P).
        """
        started = time.perf_counter()
        self._check(p, q, a, lower, upper)
        px = p[self._p_rows, self._p_cols]
        ax = a[self._a_rows, self._a_cols]
        if not (np.isfinite(px).all() and np.isfinite(ax).all() and np.isfinite(q).all()):
            return QPSolution(
                STATUS_NON_FINITE,
                _STATUS_NON_FINITE_VAL,
                False,
                None,
                None,
                0,
                math.inf,
                math.inf,
                math.nan,
                0.0,
                time.perf_counter() - started,
            )
        if self._solver is None:
            self._setup(px, q, ax, lower, upper)
        elif self._ext is not None:
            lo = np.maximum(lower, -self._infinity)
            up = np.minimum(upper, self._infinity)
            self._ext.update_data_vec(q=q, l=lo, u=up)
            self._ext.update_data_mat(P_x=px, P_i=None, A_x=ax, A_i=None)
        else:
            self._solver.update(Px=px, Ax=ax, q=q, l=lower, u=upper)
        if self._restart and self._last_x is not None and self._solver is not None:
            self._solver.warm_start(x=self._last_x, y=self._last_y)
        self._restart = False
        update_time = time.perf_counter() - started
        status_val, status, iterations, prim, dual, obj, solve_time, x_raw, y_raw = self._run()
        if status_val == _SIGINT:
            # OSQP listens for SIGINT while it solves and swallows it (the solve just ends early):
            # raise it again, so the process's own handler sees the user's Ctrl-C
            signal.raise_signal(signal.SIGINT)
        success = status_val == _SOLVED or (
            status_val == _SOLVED_INACCURATE
            and self.settings.accept_inaccurate
            and max(prim, dual) < self.settings.inaccurate_tolerance
        )
        x = y = None
        if success and x_raw is not None and np.isfinite(x_raw).all():
            x = np.array(x_raw, dtype=float)
            y = np.array(y_raw, dtype=float)
            self._last_x, self._last_y = x, y
        else:
            success = False
            self._restart = True
        return QPSolution(
            status=status,
            status_val=status_val,
            success=success,
            x=x,
            y=y,
            iterations=iterations,
            primal_residual=prim,
            dual_residual=dual,
            objective=obj if success else math.nan,
            solve_time=solve_time,
            update_time=update_time,
        )

    def _run(self) -> tuple[int, str, int, float, float, float, float, Any, Any]:
        """Solve; (status_val, status, iterations, prim_res, dual_res, obj_val, solve_time, x, y)."""
        if self._ext is not None:
            self._ext.solve()
            info = self._ext.info
            solution = self._ext.solution
            x_raw, y_raw = solution.x, solution.y
        else:
            if self._solver is None:  # pragma: no cover - set by _setup
                raise QPSetupError("OSQP solver missing after setup")
            result = self._solver.solve(raise_error=False)
            info, x_raw, y_raw = result.info, result.x, result.y
        return (
            int(info.status_val),
            str(info.status),
            int(info.iter),
            float(info.prim_res),
            float(info.dual_res),
            float(info.obj_val),
            float(info.solve_time),
            x_raw,
            y_raw,
        )

    def _setup(self, px: FloatArray, q: FloatArray, ax: FloatArray, lower: FloatArray, upper: FloatArray) -> None:
        s = self.settings
        p_csc = sp.csc_matrix((px, (self._p_rows, self._p_cols)), shape=(self.n, self.n))
        a_csc = sp.csc_matrix((ax, (self._a_rows, self._a_cols)), shape=(self.m, self.n))
        if p_csc.nnz != len(px) or a_csc.nnz != len(ax):
            # explicit zeros must be kept: rebuild from the index arrays without summing duplicates
            raise QPSetupError("internal: structural pattern lost at setup (duplicate indices)")
        solver = osqp.OSQP()
        try:
            solver.setup(
                p_csc.copy(),  # OSQP aliases the matrices it is given: hand it copies
                q.copy(),
                a_csc.copy(),
                lower.copy(),
                upper.copy(),
                verbose=False,
                eps_abs=s.eps_abs,
                eps_rel=s.eps_rel,
                max_iter=s.max_iter,
                time_limit=s.time_limit if s.time_limit > 0 else 1e10,
                check_termination=s.check_termination,
                polishing=s.polishing,
                warm_starting=True,
                adaptive_rho=s.adaptive_rho,
                rho=s.rho,
                sigma=s.sigma,
                scaling=s.scaling,
            )
        except Exception as exc:  # OSQP raises its own OSQPException / ValueError
            raise QPSetupError(f"OSQP rejected the problem at setup ({self.n} vars, {self.m} rows): {exc}") from exc
        self._solver = solver
        ext = getattr(solver, "_solver", None) if self.settings.fast_path else None
        needed = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        self._ext = ext if ext is not None and all(hasattr(ext, a) for a in needed) else None
