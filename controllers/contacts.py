r"""Contact model of the whole-body QP: corner forces with a shared shear, pyramids, sensing.

Each foot touches the ground at its 4 sole corners c_i (in the sole site frame S, on the contact
plane; see :class:`models.SoleGeometry`). Forces are expressed in the *force frame* F of the
foothold (z = terrain normal, ``R_F``); a corner force is phi_i = (t_i, f_n,i) in F.

Wrench of the corner forces about the sole site, world frame (phi stacked in R^12):

.. math::

    w = \begin{bmatrix} F \\ \tau \end{bmatrix} = G \phi, \qquad
    G = \begin{bmatrix} R_F & \cdots & R_F \\ [r_1]_\times R_F & \cdots & [r_4]_\times R_F \end{bmatrix},
    \quad r_i = R_S c_i,

and its generalized force is ``J_Sᵀ w`` with ``J_S = [J_p; J_r]`` the site Jacobian (6 x nv).

**Contact variables.** Per foot the QP chooses v = (f_n,1, ..., f_n,4, F_t1, F_t2, M_z): the four
corner normal forces, the foot's shear and its yaw moment. The shear and the yaw moment are shared
among the corners the way a rigid sole on MuJoCo's soft contacts shares them (equal tangential
impedance at every corner: a shear splits equally, a twist in proportion to each corner's lever):

.. math::

    t_i = \tfrac14 F_t + M_z \frac{\hat z \times c_i}{\sum_j \lVert c_j \rVert^2},

exact for corners centred on the site (Σ c_i = 0). So phi = K v (12 x 7, :func:`shared_tangential_map`)
and the local wrench (R_S = R_F, the stance sole flat on its foothold) is w = E v = G_0 K v
(6 x 7, :func:`local_wrench_map`). The normal forces are free, so the CoP may use the whole sole
rectangle; their internal mode (1, -1, -1, 1)/2, which changes neither wrench nor motion, is set
by the QP's cost (:class:`controllers.wbc.WBCWeights`).

**Friction**: the inscribed 8-sided pyramid of the cone ``‖t_i‖ ≤ mu f_n,i`` of every corner,

.. math::

    \cos(j\pi/4)\, t_{i,1} + \sin(j\pi/4)\, t_{i,2} \le \mu \cos(\pi/8) f_{n,i}, \qquad j = 0, \dots, 7,

8 rows per corner (every pyramid force lies inside the cone of coefficient mu, and a shear in any
direction up to mu cos(pi/8) = 0.92 mu is allowed; the 4-sided pyramid allowed only mu/sqrt(2) =
0.71 mu along the sole axes, the directions of the shear on slopes and tilted boards). Because the
shear share is modelled, a lightly loaded corner cannot be handed a full share of the shear,
which is what keeps MuJoCo's per-contact cone margins positive. Unilateral normal forces are
bounds on f_n,i; with them the foot's centre of pressure is a convex combination of the
corners, so it stays inside the sole without any extra row.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from models.robot import RobotDescription
from planner.side import Side

FloatArray = NDArray[np.float64]

CORNERS = 4  # point forces per foot
FORCE_DIM = 3  # components per point force (f_t1, f_t2, f_n)
FOOT_FORCES = CORNERS * FORCE_DIM  # stacked corner force components per foot
PYRAMID_ROWS = 8  # friction rows per corner: the facets of the inscribed pyramid
_ROUNDOFF = 1e-15  # |cos|, |sin| below this are the exact zeros of facets along a sole axis


def wrench_matrix(
    r_site: FloatArray, corners_sole: FloatArray, r_force: FloatArray, out: FloatArray | None = None
) -> FloatArray:
    """G (6 x 12) of the module docstring.

    Args:
        r_site: R_S, the sole site's rotation (3, 3).
        corners_sole: (4, 3) corner points c_i in the site frame, in [m].
        r_force: R_F, the force frame's rotation (3, 3).
        out: optional (6, 12) array to fill.
    """
    g = np.empty((6, FOOT_FORCES)) if out is None else out
    arms = corners_sole @ r_site.T  # rows r_i = R_S c_i
    sk = np.zeros((CORNERS, 3, 3))
    sk[:, 0, 1], sk[:, 0, 2], sk[:, 1, 2] = -arms[:, 2], arms[:, 1], -arms[:, 0]
    sk[:, 1, 0], sk[:, 2, 0], sk[:, 2, 1] = arms[:, 2], -arms[:, 1], arms[:, 0]
    moment = sk @ r_force  # (4, 3, 3): [r_i]x R_F
    g[:3] = np.tile(r_force, (1, CORNERS))
    g[3:] = moment.transpose(1, 0, 2).reshape(3, FOOT_FORCES)
    return g


CONTACT_VARIABLES = CORNERS + 3  # f_n,1..4, F_t1, F_t2, M_z


def shared_tangential_map(corners_sole: FloatArray) -> FloatArray:
    """K (12 x 7): the stacked corner forces phi = K v of the contact variables v (module docstring)."""
    c = np.asarray(corners_sole, dtype=float)
    lever = float(np.sum(c[:, 0] ** 2 + c[:, 1] ** 2))
    k = np.zeros((FORCE_DIM * CORNERS, CONTACT_VARIABLES))
    for i in range(CORNERS):
        row = FORCE_DIM * i
        k[row, CORNERS] = k[row + 1, CORNERS + 1] = 0.25  # t_i = F_t / 4 + ...
        k[row, CORNERS + 2] = -c[i, 1] / lever  # (z x c_i)_x = -y_i
        k[row + 1, CORNERS + 2] = c[i, 0] / lever  # (z x c_i)_y = x_i
        k[row + 2, i] = 1.0  # f_n,i
    return k


def edge_tangential_map(corners_sole: FloatArray, on: NDArray[np.bool_]) -> FloatArray:
    """K_e (12 x 7) of a contact on some corners (a line contact: the two of an edge): only the
    corners ``on`` push; the shear F_t is shared equally between the n of them and the yaw moment
    M_z about their centroid e in proportion to each one's lever, t_i = F_t / n + M_z (z x (c_i - e))
    / sum_j |c_j - e|^2 (a single corner has no lever: M_z acts on nothing); every corner's normal
    force is still its own variable (the caller bounds the others' to zero).
    """
    c = np.asarray(corners_sole, dtype=float)
    on = np.asarray(on, dtype=bool)
    rel = c - c[on].mean(axis=0)
    lever = float(np.sum(rel[on, 0] ** 2 + rel[on, 1] ** 2))
    share = 1.0 / int(np.count_nonzero(on))
    k = np.zeros((FORCE_DIM * CORNERS, CONTACT_VARIABLES))
    for i in range(CORNERS):
        row = FORCE_DIM * i
        k[row + 2, i] = 1.0
        if on[i]:
            k[row, CORNERS] = k[row + 1, CORNERS + 1] = share
            if lever > 0:
                k[row, CORNERS + 2] = -rel[i, 1] / lever
                k[row + 1, CORNERS + 2] = rel[i, 0] / lever
    return k


def local_wrench_map(corners_sole: FloatArray) -> FloatArray:
    """E (6 x 7): the foot's wrench about the site, in the force frame, w = E v = G_0 K v."""
    c = np.asarray(corners_sole, dtype=float)
    return wrench_matrix(np.eye(3), c, np.eye(3)) @ shared_tangential_map(c)


def pyramid_matrix(mu: float, facets: int = PYRAMID_ROWS) -> FloatArray:
    """C (4 facets x 12) with C phi <= 0 the inscribed friction pyramids of one foot (module docstring).

    Args:
        mu: friction coefficient of the cone the pyramid is inscribed in (dimensionless, >= 0).
        facets: sides of each pyramid (>= 3); facet j has the outward normal at angle 2 pi j / facets
            from t_1 and lies mu cos(pi / facets) f_n from the cone axis, so its corners are on the cone.
    """
    if facets < 3:  # noqa: PLR2004
        raise ValueError(f"a friction pyramid needs at least 3 facets, got {facets}")
    k = mu * math.cos(math.pi / facets)
    angles = 2.0 * math.pi * np.arange(facets) / facets
    block = np.column_stack([np.cos(angles), np.sin(angles), np.full(facets, -k)])
    block[np.abs(block) < _ROUNDOFF] = 0.0  # exact zeros on the axes (structural sparsity)
    c = np.zeros((facets * CORNERS, FOOT_FORCES))
    for i in range(CORNERS):
        c[facets * i : facets * (i + 1), FORCE_DIM * i : FORCE_DIM * (i + 1)] = block
    return c


class ContactSensor:
    """Which feet, and which of their corners, touch the ground, from MuJoCo's contact list.

    A corner touches when its geom is in an active contact (MuJoCo creates contacts only for
    penetrating pairs, distance < margin = 0) with a geom that is not part of the robot: a contact
    switch per sole corner. A foot touches when one of its corners does. Needs the collision stage
    of ``mj_forward`` (or ``mj_step1``), not the constraint forces.
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotDescription):
        self._sides = list(Side)
        root = robot.root_body
        robot_bodies = {b for b in range(model.nbody) if b >= root and _in_subtree(model, b, root)}
        self._corner_of = {g: (side, c) for side in Side for c, g in enumerate(robot.feet[side].geoms)}
        self._robot = {g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in robot_bodies}

    def corners(self, data: mujoco.MjData) -> dict[Side, NDArray[np.bool_]]:
        """Per side, (4,) whether each sole corner (``models.contract.CORNERS`` order) touches the
        environment (class docstring).
        """
        out = {s: np.zeros(CORNERS, dtype=bool) for s in self._sides}
        if data.ncon == 0:
            return out
        corner_of, robot = self._corner_of, self._robot
        for g1, g2 in data.contact.geom.tolist():
            if g1 in corner_of and g2 not in robot:
                side, c = corner_of[g1]
                out[side][c] = True
            elif g2 in corner_of and g1 not in robot:
                side, c = corner_of[g2]
                out[side][c] = True
        return out

    def touching(self, data: mujoco.MjData) -> dict[Side, bool]:
        """Per side, whether the foot touches the environment (class docstring)."""
        return {s: bool(on.any()) for s, on in self.corners(data).items()}


def _in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return body == root
