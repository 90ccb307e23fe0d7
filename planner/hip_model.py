r"""Where the hip joint centres are, for a CoM and the two feet: the legs' mass moves with the feet.

The planner plans the CoM; the legs' reach is measured from the hips (:mod:`planner.reach`). Two
models of the hips, chosen by ``[reach] hip_model`` (:class:`~planner.spec.ReachSpec`):

* ``"keyframe"``: the hips are the CoM moved by the fixed offsets ``com_ahead_of_hip`` and
  ``com_above_hip`` measured at the robot's standing keyframe (world axes).
* ``"segments"``: the CoM is the mass-weighted mean of the upper body (pelvis and torso, rigid
  with the pelvis) and, per leg, the thigh, the shank and the foot,

  .. math:: c = s_u (p + R_z(\psi) u) + \sum_{i \in \{L, R\}} \big( s_t\, t_i + s_s\, s_i + s_f\, f_i \big),
     \qquad s_u = 1 - 2 (s_t + s_s + s_f),

  with p the midpoint of the hip joint centres, the pelvis upright and turned by the feet's mean
  heading psi (as the IK holds the torso, :mod:`controllers.ik`), u the upper body's CoM relative
  to p, h_i = p + R_z(psi) (0, ±w, 0) the hips, a_i the ankles (from the planned soles), the knee
  k_i in the leg's plane (the plane through h_i and a_i that holds the sole's x axis, the knee
  flexed forward), t_i = h_i + d_t (k_i - h_i)/l_t, s_i = k_i + d_s (a_i - k_i)/l_s and
  f_i = a_i + R_i (x_f, 0, z_f). Given c and the feet, p solves this fixed point (Newton-like
  iteration with the constant gain below; it contracts by about 0.15 per iteration).

  Measured on the heel-to-toe ``inclined`` plan (seed 0) against the IK's own hips (every 5th
  sample of its 21 s): the keyframe model is 15-16 mm off on average and 59.6 mm at most (a foot
  far behind or a swinging knee pulls the CoM away from the hips), the segment model 0.1 mm on
  average and 9.3 mm at most; against MuJoCo's CoM for the same pelvis and feet it is exact (to
  1e-6 m, ``tests/test_hip_model.py``).

Neither model is in the paper, whose point-mass pendulum has no legs.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.side import Side
from planner.spec import ReachSpec

FloatArray = NDArray[np.float64]
Feet = Mapping[Side, tuple[FloatArray, FloatArray]]  # per side: ankle centres (N, 3), sole rotations (N, 3, 3)

TOLERANCE = 1e-9  # m, the fixed point's CoM residual at which the iteration stops
MAX_ITERATIONS = 30  # a contraction of 0.15 per iteration reaches 1e-9 m from 0.1 m in about 10


def headings(feet: Feet) -> FloatArray:
    """The circular mean heading (N,) of the two soles' x axes, rad (the IK's torso heading)."""
    psi = [np.arctan2(rot[:, 1, 0], rot[:, 0, 0]) for _, rot in feet.values()]
    return np.asarray(np.arctan2(sum(np.sin(a) for a in psi), sum(np.cos(a) for a in psi)), dtype=float)


def knees(hip: FloatArray, ankle: FloatArray, rotation: FloatArray, r: ReachSpec) -> FloatArray:
    """Knee joint centres (N, 3) of thigh-shank chains from ``hip`` to ``ankle``, flexed towards
    the sole's x axis (``rotation`` (N, 3, 3)); a leg too long for the chain is straight.
    """
    v = ankle - hip
    d = np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)
    u = v / d
    fwd = rotation[:, :, 0]
    n = fwd - np.sum(fwd * u, axis=1, keepdims=True) * u
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    along = np.clip((r.thigh**2 - r.shank**2 + d**2) / (2.0 * d), -r.thigh, r.thigh)
    across = np.sqrt(np.maximum(r.thigh**2 - along**2, 0.0))
    return np.asarray(hip + along * u + across * n, dtype=float)


def _gain(r: ReachSpec) -> float:
    """About dc/dp: the upper body moves with p, a thigh's CoM mostly, a shank's a little."""
    return 1.0 - 2.0 * (0.25 * r.thigh_mass + 0.75 * r.shank_mass + r.foot_mass)


def segment_com(pelvis: FloatArray, psi: FloatArray, feet: Feet, r: ReachSpec) -> FloatArray:
    """The CoM (N, 3) of the segment model (module docstring) for hip midpoints ``pelvis``."""
    c, s = np.cos(psi), np.sin(psi)
    upper = 1.0 - 2.0 * (r.thigh_mass + r.shank_mass + r.foot_mass)
    u = np.column_stack(
        [c * r.upper_com_ahead_of_hip, s * r.upper_com_ahead_of_hip, np.full_like(psi, r.upper_com_above_hip)]
    )
    out = upper * (pelvis + u)
    foot_com = np.array([r.foot_com_x, 0.0, r.foot_com_z])
    for side, (ankle, rot) in feet.items():
        hip = pelvis + side.sign * r.hip_width * np.column_stack([-s, c, np.zeros_like(psi)])
        knee = knees(hip, ankle, rot, r)
        out += r.thigh_mass * (hip + (knee - hip) * (r.thigh_com / r.thigh))
        out += r.shank_mass * (knee + (ankle - knee) * (r.shank_com / r.shank))
        out += r.foot_mass * (ankle + rot @ foot_com)
    return np.asarray(out, dtype=float)


def hip_centres(com: FloatArray, r: ReachSpec, feet: Feet) -> dict[Side, FloatArray]:
    """Per side, the segment model's hip joint centres (N, 3) for CoM positions ``com`` (N, 3) and
    the feet (ankle centres and sole rotations per side), m. The keyframe model is
    :func:`planner.reach.hips`.
    """
    com = np.asarray(com, dtype=float)
    psi = headings(feet)
    pelvis = com - np.array([r.com_ahead_of_hip, 0.0, r.com_above_hip])  # the keyframe's: a start
    gain = _gain(r)
    for _ in range(MAX_ITERATIONS):
        err = com - segment_com(pelvis, psi, feet, r)
        pelvis = pelvis + err / gain
        if float(np.max(np.abs(err), initial=0.0)) < TOLERANCE:
            break
    c, s = np.cos(psi), np.sin(psi)
    lateral = np.column_stack([-s, c, np.zeros_like(psi)])
    return {side: pelvis + side.sign * r.hip_width * lateral for side in Side}
