r"""A joint PD hold with a static feed-forward: keeps a standing robot still for benchmarks, creep
measurements and tests. It is not a balance or walking controller (those live in ``controllers/``).

The feed-forward is the static joint torque for the current pose with both soles loaded:

.. math::

    \tau = g(q)_a - \sum_s J_{s,a}^T w_s, \qquad
    \begin{bmatrix} J_{L,b}^T & J_{R,b}^T \end{bmatrix}
    \begin{bmatrix} w_L \\ w_R \end{bmatrix} = g(q)_b,

where g is MuJoCo's ``qfrc_bias`` at zero velocity (gravity), a the actuated and b the six
floating-base dofs, and w_s the 6-D sole wrench (force, torque) at the ``{side}_sole`` site, taken
as the minimum-norm solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from models.contract import FREE_DOFS
from models.robot import RobotDescription

FloatArray = NDArray[np.float64]

DEFAULT_KP = 1000.0  # [N m/rad] the biped README's PD hold
DEFAULT_KD = 30.0  # [N m s/rad]


def static_torques(model: mujoco.MjModel, data: mujoco.MjData, robot: RobotDescription) -> FloatArray:
    """Actuator torques (nu,) that hold the pose in ``data.qpos`` statically on both soles, in [N m].

    ``data`` is not modified (a scratch copy is used).
    """
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    mujoco.mj_forward(model, scratch)
    bias = scratch.qfrc_bias.copy()
    jacobians = []
    for foot in robot.feet.values():
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, scratch, jp, jr, foot.site)
        jacobians.append(np.vstack([jp, jr]))
    jt = np.hstack([j.T for j in jacobians])  # (nv, 12)
    wrenches, *_ = np.linalg.lstsq(jt[:FREE_DOFS], bias[:FREE_DOFS], rcond=None)
    generalized = bias - jt @ wrenches
    return np.asarray(generalized[robot.actuators.dof], dtype=float)


@dataclass(frozen=True)
class JointHold:
    """PD on every actuated joint around a reference pose plus a torque feed-forward.

    Attributes:
        q_ref: (nu,) joint positions to hold, in [rad].
        tau_ff: (nu,) feed-forward torques, in [N m].
        qpos_adr: (nu,) qpos address of each actuated joint.
        dof_adr: (nu,) dof address of each actuated joint.
        ctrl_range: (nu, 2) control limits, in [N m].
        kp: stiffness, in [N m/rad]; kd: damping, in [N m s/rad].
    """

    q_ref: FloatArray
    tau_ff: FloatArray
    qpos_adr: NDArray[np.int64]
    dof_adr: NDArray[np.int64]
    ctrl_range: FloatArray
    kp: float = DEFAULT_KP
    kd: float = DEFAULT_KD

    @classmethod
    def at_current_pose(
        cls,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        robot: RobotDescription,
        kp: float = DEFAULT_KP,
        kd: float = DEFAULT_KD,
    ) -> JointHold:
        """Hold the pose in ``data`` with its static torques as feed-forward."""
        a = robot.actuators
        return cls(
            q_ref=np.array(data.qpos[a.qpos]),
            tau_ff=static_torques(model, data, robot),
            qpos_adr=a.qpos,
            dof_adr=a.dof,
            ctrl_range=a.ctrl_range,
            kp=kp,
            kd=kd,
        )

    def __call__(self, data: mujoco.MjData) -> FloatArray:
        """The control for the current state, clipped to the actuator limits, in [N m]."""
        tau = self.tau_ff + self.kp * (self.q_ref - data.qpos[self.qpos_adr]) - self.kd * data.qvel[self.dof_adr]
        return np.clip(tau, self.ctrl_range[:, 0], self.ctrl_range[:, 1])
