"""Per-sample references of the whole-body controller, precomputed from the plan and the IK.

Everything is sampled on the plan's grid (index k = round(t / dt)):

* CoM position, velocity, acceleration: the plan's.
* Sole positions, velocities, accelerations: the plan's (``trajectory.feet``).
* Sole orientations: the IK's (``JointTrajectory.sole_quat``; the plan's, except where the IK
  tilted a swinging sole at a joint limit); angular velocity omega* = J_r(q*) q̇* (the site's
  rotational Jacobian along the smoothed IK velocities) and its rate by ``numpy.gradient``.
* Torso (pelvis) orientation: the IK's upright pelvis.
* Joint positions, velocities, accelerations: the IK's.
* Centroidal angular momentum L* = H(q*) q̇* of the IK trajectory (``mj_angmomMat`` about the
  CoM) and its rate by ``numpy.gradient``: the legs rotate about the CoM whenever the body moves
  over the feet, so L* is not zero even though the planner's point mass has no moment.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from controllers.ik import JointTrajectory
from models.contract import FREE_DOFS
from planner.plan import Plan, frozen
from planner.rotations import matrices_from_quats
from planner.side import Side

FloatArray = NDArray[np.float64]

SIDES = (Side.LEFT, Side.RIGHT)  # order of the per-foot arrays


def _gradient(x: FloatArray, dt: float) -> FloatArray:
    return np.gradient(x, dt, axis=0) if len(x) > 1 else np.zeros_like(x)


@dataclass(frozen=True)
class References:
    """Struct of arrays, first axis the sample index (module docstring); per-foot tuples in
    ``SIDES`` order. Units: m, m/s, m/s^2, rad, rad/s, rad/s^2.
    """

    dt: float
    com: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    sole_position: tuple[FloatArray, FloatArray]
    sole_velocity: tuple[FloatArray, FloatArray]
    sole_acceleration: tuple[FloatArray, FloatArray]
    sole_rotation: tuple[FloatArray, FloatArray]
    sole_angular_velocity: tuple[FloatArray, FloatArray]
    sole_angular_acceleration: tuple[FloatArray, FloatArray]
    torso_rotation: FloatArray
    joint_position: FloatArray
    joint_velocity: FloatArray
    joint_acceleration: FloatArray
    angular_momentum: FloatArray
    angular_momentum_rate: FloatArray

    @property
    def samples(self) -> int:
        """Number of samples."""
        return len(self.com)

    def index(self, t: float) -> int:
        """Sample index nearest to plan time ``t``, clamped."""
        return min(max(round(t / self.dt), 0), len(self.com) - 1)


def momenta_and_sole_rates(
    model: mujoco.MjModel, jt: JointTrajectory, body: int, sites: tuple[int, int]
) -> tuple[FloatArray, tuple[FloatArray, FloatArray]]:
    """Along a joint trajectory: L = H(q) q̇ (N, 3) about the CoM of ``body``'s subtree, in
    [N m s], and each site's world angular velocity J_r(q) q̇ (N, 3), in [rad/s].
    """
    data = mujoco.MjData(model)
    h = np.zeros((3, model.nv))
    jr = np.zeros((3, model.nv))
    momentum = np.empty((len(jt.t), 3))
    omega = (np.empty((len(jt.t), 3)), np.empty((len(jt.t), 3)))
    for k in range(len(jt.t)):
        data.qpos[:] = jt.q[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_angmomMat(model, data, h, body)
        momentum[k] = h @ jt.qd[k]
        for i, site in enumerate(sites):
            mujoco.mj_jacSite(model, data, None, jr, site)
            omega[i][k] = jr @ jt.qd[k]
    return momentum, omega


def build_references(
    model: mujoco.MjModel, plan: Plan, jt: JointTrajectory, body: int, sites: tuple[int, int]
) -> References:
    """Sample everything the controller tracks (module docstring); ``body`` is the robot's root,
    ``sites`` the sole sites in ``SIDES`` order.
    """
    tr = plan.trajectory
    if tr is None:  # the caller validated this; keep mypy and -O honest
        raise ValueError("plan has no trajectory")
    dt = tr.dt
    rot = tuple(matrices_from_quats(jt.sole_quat[s]) for s in SIDES)
    momentum, omega = momenta_and_sole_rates(model, jt, body, sites)
    return References(
        dt=dt,
        com=frozen(tr.com),
        com_velocity=frozen(tr.com_velocity),
        com_acceleration=frozen(tr.com_acceleration),
        sole_position=(frozen(tr.feet[SIDES[0]].position), frozen(tr.feet[SIDES[1]].position)),
        sole_velocity=(frozen(tr.feet[SIDES[0]].velocity), frozen(tr.feet[SIDES[1]].velocity)),
        sole_acceleration=(frozen(tr.feet[SIDES[0]].acceleration), frozen(tr.feet[SIDES[1]].acceleration)),
        sole_rotation=(frozen(rot[0]), frozen(rot[1])),
        sole_angular_velocity=(frozen(omega[0]), frozen(omega[1])),
        sole_angular_acceleration=(frozen(_gradient(omega[0], dt)), frozen(_gradient(omega[1], dt))),
        torso_rotation=frozen(matrices_from_quats(jt.q[:, 3:7])),
        joint_position=frozen(jt.q[:, 7:]),
        joint_velocity=frozen(jt.qd[:, FREE_DOFS:]),
        joint_acceleration=frozen(jt.qdd[:, FREE_DOFS:]),
        angular_momentum=frozen(momentum),
        angular_momentum_rate=frozen(_gradient(momentum, dt)),
    )
