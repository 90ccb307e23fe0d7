"""Step a scene without ever failing silently.

MuJoCo's default reaction to a NaN, Inf or huge value in qpos, qvel or qacc is to print a warning
once, reset the data to qpos0 and carry on, which would make a diverged run look like a teleported
but valid one. :class:`Simulator` sets ``mjDSBL_AUTORESET`` (mujoco >= 3.3; present in 4.0.1) and
compares MuJoCo's warning counters after every single step, raising
:class:`sim.errors.SimulationDiverged` with the time, the warning and the last good state. No
MuJoCo warning callback is installed: raising inside one aborts the process.

Non-finite controls are refused before stepping (MuJoCo would zero *all* controls for the step).
Stepping is deterministic: the same initial state and control sequence give a bitwise-identical
trajectory on the same machine and MuJoCo version.
"""

from __future__ import annotations

from typing import NoReturn

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.errors import ControlError, SimulationDiverged, describe
from sim.scene import STATE, Scene

FloatArray = NDArray[np.float64]

_W = mujoco.mjtWarning
DIVERGENCE_WARNINGS = (_W.mjWARN_BADQPOS, _W.mjWARN_BADQVEL, _W.mjWARN_BADQACC, _W.mjWARN_BADCTRL)
CAPACITY_WARNINGS = (_W.mjWARN_CONTACTFULL, _W.mjWARN_CNSTRFULL)
_CHECKED = DIVERGENCE_WARNINGS + CAPACITY_WARNINGS
_CHECKED_INT = np.array([int(w) for w in _CHECKED])
_HINTS = {
    "mjWARN_BADQPOS": "a position became NaN/Inf/huge; check the controller output and the timestep",
    "mjWARN_BADQVEL": "a velocity became NaN/Inf/huge; the simulation is unstable (gains, timestep)",
    "mjWARN_BADQACC": "the accelerations became NaN/Inf/huge; the simulation is unstable (gains, timestep)",
    "mjWARN_BADCTRL": "a control became NaN/Inf",
    "mjWARN_CONTACTFULL": "contacts were dropped; increase <size memory> in the model",
    "mjWARN_CNSTRFULL": "constraints were dropped; increase <size memory> in the model",
}


class Simulator:
    """Guarded stepping of a :class:`sim.scene.Scene`.

    Args:
        scene: the scene; its model gets ``mjDSBL_AUTORESET`` set.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self.model = scene.model
        self.data = scene.data
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self._state = np.zeros(mujoco.mj_stateSize(self.model, STATE))
        self._good = np.zeros_like(self._state)
        self._ctrl = np.zeros(self.model.nu)
        self.steps = 0
        self._mark_good()

    @property
    def time(self) -> float:
        """Simulation time, in [s]."""
        return float(self.data.time)

    @property
    def last_good_state(self) -> FloatArray:
        """A copy of ``mj_getState(mjSTATE_INTEGRATION)`` after the last good step."""
        return self._good.copy()

    def reset(self) -> None:
        """Reset the scene to its initial state."""
        self.scene.reset()
        self._mark_good()

    def step(self, ctrl: ArrayLike | None = None, n: int = 1) -> None:
        """Advance ``n`` steps with ``ctrl`` held (``None`` keeps ``data.ctrl``).

        Args:
            ctrl: (nu,) controls in actuator units (N m for the biped's motors).
            n: number of ``mj_step`` calls.

        Raises:
            ControlError: for a wrongly shaped or non-finite ``ctrl`` (nothing is stepped).
            SimulationDiverged: when MuJoCo flags a bad state or dropped contacts; the data is
                left as MuJoCo produced it and the error carries the last good state.
        """
        if ctrl is not None:
            self._set_ctrl(ctrl)
        elif not np.all(np.isfinite(self.data.ctrl)):
            self._refuse(np.asarray(self.data.ctrl))
        model, data, warning = self.model, self.data, self.data.warning
        for _ in range(n):
            before = warning.number[_CHECKED_INT]  # one array read of the warning counters
            start = data.time
            mujoco.mj_step(model, data)
            self.steps += 1
            after = warning.number[_CHECKED_INT]
            if not np.array_equal(after, before):
                self._diverged(_CHECKED[int(np.flatnonzero(after != before)[0])], start)
            mujoco.mj_getState(model, data, self._good, STATE)

    def set_ctrl(self, ctrl: ArrayLike) -> None:
        """Set ``data.ctrl`` for the next step, refusing a wrong shape or a non-finite value.

        Raises:
            ControlError: as :meth:`step` (``data.ctrl`` is not changed).
        """
        self._set_ctrl(ctrl)

    def _set_ctrl(self, ctrl: ArrayLike) -> None:
        c = np.asarray(ctrl, dtype=float)
        if c.shape != (self.model.nu,):
            raise ControlError(describe("ctrl shape", c.shape, f"({self.model.nu},), one value per actuator"))
        if not np.all(np.isfinite(c)):
            self._refuse(c)
        self.data.ctrl[:] = c

    def _refuse(self, c: FloatArray) -> NoReturn:
        names = self.scene.robot.actuators.names
        bad = {names[i]: float(c[i]) for i in np.flatnonzero(~np.isfinite(c))}
        raise ControlError(
            describe(
                f"ctrl at t={self.time:.4f} s",
                bad,
                "finite values for every actuator",
                "nothing was stepped; MuJoCo would have zeroed every control",
            )
        )

    def _diverged(self, w: mujoco.mjtWarning, time: float) -> NoReturn:
        info = int(self.data.warning[int(w)].lastinfo)
        kind = w.name
        raise SimulationDiverged(
            describe(
                f"simulation step {self.steps} from t={time:.4f} s",
                f"MuJoCo warning {kind} (lastinfo {info})",
                "no warnings",
                _HINTS.get(kind, ""),
            ),
            time=time,
            kind=kind,
            info=info,
            last_good_state=self._good.copy(),
            ctrl=np.array(self.data.ctrl),
        )

    def _mark_good(self) -> None:
        mujoco.mj_getState(self.model, self.data, self._good, STATE)
