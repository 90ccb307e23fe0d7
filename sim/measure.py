"""Per-step measurement of contact wrenches, CoP, friction-cone margins, stance-foot slip and the CoM.

Call :meth:`Meter.sample` once per step, after ``mj_step`` (or ``mj_forward``). MuJoCo computes
contacts, constraint forces, ``cvel`` and ``subtree_com`` before integrating, so after ``mj_step``
these describe the state at ``data.time - timestep``: the forces produced by the ``ctrl`` of that
step. ``Measurement.time`` is ``data.time`` as read.

Definitions (world frame W, forces that the terrain applies to the foot):

- Foot wrench: force F = sum f_i and torque T = sum (p_i - p_site) x f_i about the ``{side}_sole``
  site, over the foot's contacts with static world geoms (the terrain).
- CoP: the point of the sole plane (the site's x-y plane) where the tangential torque vanishes;
  in the sole frame, c = (-T_y / F_z, T_x / F_z, 0). Defined when the foot is loaded.
- Loaded: normal force F_z in the sole frame above ``MeterConfig.load_threshold``.
- Cone margin of a contact: 1 - |f_t| / (mu f_n), with mu = ``contact.friction[0]``, the
  effective coefficient of the pair after MuJoCo's priority/max mixing; 1 is a purely normal
  force, 0 the cone's surface. The foot's ``net_margin`` applies it to the foot's total force
  split along the force-weighted mean contact normal.
- Slip is measured on loaded contacts only: the tangential velocity of each contact point fixed on
  the foot relative to the terrain (from the elliptic-cone constraint velocity ``efc_vel``, which
  MuJoCo computes in the contact frame; from ``data.cvel`` for other cones). While the foot is
  loaded, its ``slip_speed`` is the fastest of its contacts carrying at least ``contact_load``
  (the most loaded one when none does) and its ``slip_velocity`` the normal-force-weighted mean;
  an unloaded foot has no slip (an unloading sole's rocking or lift-off is not slip).
- A stance is the foot loaded, or loaded less than ``stance_hold`` ago: a sliding soft contact
  hops (measured: a 35 kg sole sliding down 30 deg at mu = 0.3 had no contact in 60-68 % of its
  steps), so an unloaded tick inside a stance does not end it. What the sole centre moves in its
  plane during such a gap is kept aside and added to the slip only if the foot is loaded again
  within ``stance_hold`` (a hop); when the stance ends instead, it was the lift-off, and it is
  dropped.
- The first ``skid_window`` of a stance is the touchdown: a landing sole skids for a few
  milliseconds on its first load (measured on flat walks: up to 0.21 m/s, below 10 mm/s within
  6 ms, about 0.6 mm). There the slip velocity is integrated into ``skid_displacement`` and the
  foot is ``skidding``; after it, into ``slip_displacement``. Both reset when the stance ends.
- A slip event: ``slip_speed`` above ``slip_speed`` on the loaded ticks of a stance for at least
  ``slip_duration`` (unloaded hops pause the count). With the defaults a touchdown skid longer
  than the skid window is a slip; the measured skids last 6 ms.

Creep (soft contacts never stick exactly), measured by ``python -m sim creep`` on every preset
with mujoco 4.0.1 and the biped's contact options (elliptic cones, impratio 10, solref 0.002):

- a 35 kg rigid sole at rest on each preset's first foothold (10 deg tilts): 4.5 um/s;
- the standing robot in each preset's default start stance under the joint PD hold of
  :mod:`sim.hold`: 0.052 mm/s on the tilted presets (at most 0.067 mm/s in the first 0.5 s),
  0.10 mm slid in 2 s; nothing measurable on flat ground (solref 0.004: 0.10 mm/s, 0.16-0.21 mm).
- a rolling sole (a toe-off) creeps faster: MuJoCo's contact rows ask J qacc = -b J qvel with
  b = 2 / (solimp dmax * solref timeconst) and no J_dot qvel term, so a contact point whose
  bias acceleration J_dot qvel is a (tangential) settles at the slip speed a / b. Measured on
  ``heel_toe`` ``inclined_level`` seed 4's first toe-off (the toe spheres at 330-380 N each,
  pitching at 6.2 rad/s): a = 5 m/s^2, 8.5-11.0 mm/s at solref 0.004 and 4.3-4.4 mm/s at 0.002
  (``impratio`` 100 or ``noslip_iterations`` 3 left it at 10 mm/s). See ``models/biped/README.md``.

The default slip-event threshold, 1 cm/s for 20 ms of loaded stance (with lipm's 15 N load
threshold, a common choice in walking-controller logs), is 150x the largest standing creep.

Cost (``python -m sim bench``, 2 vCPU): 70-75 us median per :meth:`Meter.sample` (p99 140-220 us)
with 13-16 contacts, against 26-28 us per ``mj_step`` on the same heightfield scenes. Numpy
costs about 1 us per call at these sizes, so the per-foot sums are one matrix product and the
per-foot scalars plain floats.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from models.robot import FootDescription
from planner.side import Side
from sim.errors import SimError, describe

if TYPE_CHECKING:
    from sim.scene import Scene

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

LOAD_THRESHOLD = 15.0  # [N] a foot with more normal force is loaded (lipm's MIN_DSP_FZ)
CONTACT_LOAD = 15.0  # [N] a contact carrying this much is loaded (the friction margins' threshold)
SLIP_SPEED = 0.01  # [m/s] slip-event speed, >10x the measured creep (module docstring)
SLIP_DURATION = 0.02  # [s] the speed must stay above SLIP_SPEED this long (loaded ticks)
STANCE_HOLD = 0.02  # [s] unloads shorter than this do not end a stance (sliding contacts hop)
SKID_WINDOW = 0.02  # [s] the start of a stance whose slip is the touchdown skid (measured skids: 6 ms)
MIN_NORMAL_FORCE = 1e-6  # [N] contacts with less normal force have no defined cone margin
_NO_SIDE = -1
_SIDES = tuple(Side)
_XYZ = np.arange(3)
_PACKED = 15  # per-contact columns: force (3), f_n x slip velocity (3), p x f (3), f_n n (3), f_n, mu f_n, 1
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)
_NAN3 = np.full(3, np.nan)
_NAN3.setflags(write=False)


@dataclass(frozen=True)
class MeterConfig:
    """Thresholds of :class:`Meter`.

    Attributes:
        load_threshold: normal force above which a foot counts as loaded, in [N].
        contact_load: normal force above which a contact's velocity counts as the foot's slip, in [N].
        slip_speed: contact-point tangential speed that counts as slipping, in [m/s].
        slip_duration: how long it must last (loaded) to be a slip event, in [s].
        stance_hold: a stance survives unloads shorter than this, in [s].
        skid_window: the start of a stance whose slip is the touchdown skid, in [s].
    """

    load_threshold: float = LOAD_THRESHOLD
    contact_load: float = CONTACT_LOAD
    slip_speed: float = SLIP_SPEED
    slip_duration: float = SLIP_DURATION
    stance_hold: float = STANCE_HOLD
    skid_window: float = SKID_WINDOW

    def __post_init__(self) -> None:
        for name in ("load_threshold", "contact_load", "slip_speed", "slip_duration", "stance_hold", "skid_window"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise SimError(describe(f"MeterConfig.{name}", v, "a finite number >= 0"))


@dataclass(frozen=True)
class Contacts:
    """The foot-terrain contacts of one sample, one row per contact (arrays of length k).

    Attributes:
        side: index into ``tuple(Side)`` of the foot each contact belongs to.
        geom: the foot geom.
        position: (k, 3) contact points, in [m].
        normal: (k, 3) unit normals pointing from the terrain into the foot.
        force: (k, 3) forces on the foot, in [N].
        normal_force: (k,) f_n, in [N]; tangential_force: (k,) |f_t|, in [N].
        friction: (k,) effective sliding friction mu of the pair.
        margin: (k,) 1 - |f_t| / (mu f_n); NaN where f_n < ``MIN_NORMAL_FORCE``.
        slip_velocity: (k, 3) tangential velocity of the contact point on the foot, in [m/s].
    """

    side: IntArray
    geom: IntArray
    position: FloatArray
    normal: FloatArray
    force: FloatArray
    normal_force: FloatArray
    tangential_force: FloatArray
    friction: FloatArray
    margin: FloatArray
    slip_velocity: FloatArray


@dataclass(frozen=True)
class FootMeasurement:
    """One foot at one sample (world frame, forces on the foot).

    Attributes:
        force: (3,) total contact force, in [N].
        torque: (3,) contact torque about the sole site, in [N m].
        normal_force: force along the sole normal, in [N].
        cop: (3,) centre of pressure on the sole plane, in [m]; NaN when not loaded.
        loaded: normal force above the load threshold.
        stance: loaded now or less than ``stance_hold`` ago.
        stance_age: time since the stance began, in [s] (0 out of stance).
        contacts: number of contacts.
        min_margin: smallest cone margin over the foot's contacts (NaN without contacts).
        net_margin: cone margin of the total force (NaN when not loaded).
        slip_velocity: (3,) normal-force-weighted mean tangential velocity of the contacts, in
            [m/s]; zero when the foot is not loaded.
        slip_speed: the fastest loaded contact's tangential speed, in [m/s]; zero when not loaded.
        skidding: loaded within the skid window of its stance (its slip is the touchdown skid).
        skid_displacement: (3,) integral of ``slip_velocity`` over the skid window, in [m].
        slip_displacement: (3,) integral of ``slip_velocity`` since the skid window, in [m].
        slipping: slip event in progress (module docstring).
        slip_events: slip events counted since the meter was reset.
    """

    force: FloatArray
    torque: FloatArray
    normal_force: float
    cop: FloatArray
    loaded: bool
    stance: bool
    stance_age: float
    contacts: int
    min_margin: float
    net_margin: float
    slip_velocity: FloatArray
    slip_speed: float
    skidding: bool
    skid_displacement: FloatArray
    slip_displacement: FloatArray
    slipping: bool
    slip_events: int

    @property
    def slip_distance(self) -> float:
        """Length of ``slip_displacement``, in [m]."""
        return float(np.linalg.norm(self.slip_displacement))

    @property
    def skid_distance(self) -> float:
        """Length of ``skid_displacement``, in [m]."""
        return float(np.linalg.norm(self.skid_displacement))


@dataclass(frozen=True)
class Measurement:
    """One sample.

    Attributes:
        time: ``data.time`` when sampled, in [s].
        feet: per foot.
        contacts: the foot-terrain contacts.
        com: (3,) CoM of the robot (``subtree_com`` of the root body), in [m].
        com_velocity: (3,) its velocity, in [m/s].
        other_contacts: contacts that are not foot-terrain (foot-foot, or non-foot geoms).
    """

    time: float
    feet: Mapping[Side, FootMeasurement]
    contacts: Contacts
    com: FloatArray
    com_velocity: FloatArray
    other_contacts: int

    @property
    def total_force(self) -> FloatArray:
        """Sum of the contact forces on both feet, in [N]."""
        return np.sum([f.force for f in self.feet.values()], axis=0)


class Meter:
    """Stateful per-step measurement (the slip integrals and event timers carry over).

    Args:
        model: the model.
        feet: the feet to measure (any subset of the sides).
        root_body: body whose ``subtree_com`` is the CoM (the robot's floating base).
        config: thresholds.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        feet: Mapping[Side, FootDescription],
        root_body: int,
        config: MeterConfig | None = None,
    ):
        self.model = model
        self.config = config or MeterConfig()
        self.feet = MappingProxyType(dict(feet))
        self.root_body = root_body
        self._sides = tuple(self.feet)
        self._geom_row = np.full(model.ngeom, _NO_SIDE, dtype=np.int64)  # row of a foot geom's foot
        for r, side in enumerate(self._sides):
            self._geom_row[list(self.feet[side].geoms)] = r
        self._row_side = np.array([_SIDES.index(s) for s in self._sides], dtype=np.int64)
        self._row_ids = np.arange(len(self._sides))[:, None]
        self._sites = np.array([self.feet[s].site for s in self._sides], dtype=np.int64)
        self._ground = np.asarray(model.body_weldid[model.geom_bodyid] == 0)
        self._elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        # every contact has condim 3 when every geom has it and no <pair> overrides it
        self._all_condim3 = model.npair == 0 and bool(np.all(model.geom_condim == 3))  # noqa: PLR2004
        self._rootid = np.asarray(model.body_rootid, dtype=np.int64)
        self._site_body = np.asarray(model.site_bodyid[self._sites], dtype=np.int64)
        self._geom_body = np.asarray(model.geom_bodyid, dtype=np.int64)
        self.reset()

    @classmethod
    def for_scene(cls, scene: Scene, config: MeterConfig | None = None) -> Meter:
        """A meter on both feet of a scene."""
        return cls(scene.model, scene.robot.feet, scene.robot.root_body, config)

    def reset(self) -> None:
        """Forget the slip integrals, event timers and counters."""
        self._last_time: float | None = None
        self._displacement = {s: _ZERO3 for s in self.feet}
        self._skid = {s: _ZERO3 for s in self.feet}
        self._above = dict.fromkeys(self.feet, 0.0)
        self._events = dict.fromkeys(self.feet, 0)
        self._slipping = dict.fromkeys(self.feet, False)
        self._in_stance = dict.fromkeys(self.feet, False)
        self._unloaded = dict.fromkeys(self.feet, 0.0)
        self._age = dict.fromkeys(self.feet, 0.0)
        self._pending = {s: _ZERO3 for s in self.feet}  # sole-centre motion of an unloaded gap

    def _site_slip(self, data: mujoco.MjData, r: int, normal: tuple[float, float, float]) -> FloatArray:
        """Velocity of foot ``r``'s sole site in its sole plane, in [m/s]."""
        body = self._site_body[r]
        cvel = data.cvel[body]
        arm = data.site_xpos[self._sites[r]] - data.subtree_com[self._rootid[body]]
        v = cvel[3:] + _cross(cvel[None, :3], arm[None, :])[0]
        return v - (v @ normal) * np.asarray(normal)

    def sample(self, data: mujoco.MjData) -> Measurement:
        """Measure the current data (see the module docstring for when to call it)."""
        cfg = self.config
        time = float(data.time)
        dt = 0.0 if self._last_time is None else max(time - self._last_time, 0.0)
        self._last_time = time
        c, rows, packed, others = self._contacts(data)
        # numpy costs ~1 us per call at these sizes, so the per-foot sums are one product and the
        # few per-foot scalars are plain floats
        sums = ((rows[None, :] == self._row_ids).astype(float) @ packed).tolist()
        speed2 = np.einsum("ij,ij->i", c.slip_velocity, c.slip_velocity).tolist()
        nf = len(self._sides)
        max_speed2, min_margin = [-1.0] * nf, [math.inf] * nf
        heaviest, heaviest_speed2 = [0.0] * nf, [0.0] * nf  # the most loaded contact, if none is loaded
        for r, v2, mg, fn in zip(rows.tolist(), speed2, c.margin.tolist(), c.normal_force.tolist(), strict=True):
            if fn >= cfg.contact_load:
                max_speed2[r] = max(max_speed2[r], v2)
            if fn > heaviest[r]:
                heaviest[r], heaviest_speed2[r] = fn, v2
            min_margin[r] = min(min_margin[r], mg)  # keeps the first argument for a NaN
        rot = data.site_xmat[self._sites].tolist()
        sites = data.site_xpos[self._sites].tolist()
        feet = {}
        for r, side in enumerate(self._sides):
            fx, fy, fz, vx, vy, vz, tx, ty, tz, nx, ny, nz, fn_sum, mu_fn, count = sums[r]
            sx, sy, sz = sites[r]
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot[r]
            # sums hold the torque about the world origin; move it to the site: T -= s x F
            tx, ty, tz = tx - (sy * fz - sz * fy), ty - (sz * fx - sx * fz), tz - (sx * fy - sy * fx)
            # sole frame: local = R^T world
            lfz = r02 * fx + r12 * fy + r22 * fz
            loaded = lfz > cfg.load_threshold
            if loaded:
                ltx = r00 * tx + r10 * ty + r20 * tz
                lty = r01 * tx + r11 * ty + r21 * tz
                cx, cy = -lty / lfz, ltx / lfz
                cop = np.array((sx + r00 * cx + r01 * cy, sy + r10 * cx + r11 * cy, sz + r20 * cx + r21 * cy))
                norm = math.sqrt(nx * nx + ny * ny + nz * nz)
                f_n = (fx * nx + fy * ny + fz * nz) / norm
                f_t = math.sqrt(max(fx * fx + fy * fy + fz * fz - f_n * f_n, 0.0))
                net_margin = 1.0 - f_t / (mu_fn / fn_sum * f_n)
                self._unloaded[side] = 0.0
            else:
                cop, net_margin = _NAN3, math.nan
                self._unloaded[side] += dt
            # stance: loaded, or loaded until less than stance_hold ago (a sliding soft contact
            # hops, so its load flickers; the slip must not restart at every hop)
            stance = loaded or (self._in_stance[side] and self._unloaded[side] < cfg.stance_hold)
            age = self._age[side] + dt if stance and self._in_stance[side] else 0.0
            if loaded and fn_sum > 0:  # slip of the loaded contacts only
                slip = np.array((vx, vy, vz)) / fn_sum
                best = max_speed2[r] if max_speed2[r] >= 0 else heaviest_speed2[r]
                slip_speed = math.sqrt(best)
            else:
                slip, slip_speed = _ZERO3, 0.0
            skidding = loaded and age <= cfg.skid_window
            skid = self._skid[side] + slip * dt if stance and skidding else (self._skid[side] if stance else _ZERO3)
            pending = self._pending[side]
            if not stance:
                displacement, pending = _ZERO3, _ZERO3  # an unloaded gap that ended the stance: a lift-off
            elif loaded:
                displacement = self._displacement[side] + pending + (_ZERO3 if skidding else slip * dt)
                pending = _ZERO3  # the gap was a hop
            else:
                displacement = self._displacement[side]
                pending = pending + self._site_slip(data, r, (r02, r12, r22)) * dt
            self._pending[side] = pending
            self._in_stance[side], self._age[side] = stance, age
            self._displacement[side], self._skid[side] = displacement, skid
            if not stance or (loaded and slip_speed <= cfg.slip_speed):
                self._above[side] = 0.0
            elif loaded:  # fast and loaded; an unloaded hop inside the stance pauses the count
                self._above[side] += dt
            slipping = stance and self._above[side] >= cfg.slip_duration and (loaded or self._slipping[side])
            if slipping and not self._slipping[side]:
                self._events[side] += 1
            self._slipping[side] = slipping
            feet[side] = FootMeasurement(
                force=np.array((fx, fy, fz)),
                torque=np.array((tx, ty, tz)),
                normal_force=lfz,
                cop=cop,
                loaded=loaded,
                stance=stance,
                stance_age=age,
                contacts=int(count),
                min_margin=min_margin[r] if min_margin[r] != math.inf else math.nan,
                net_margin=net_margin,
                slip_velocity=slip,
                slip_speed=slip_speed,
                skidding=skidding,
                skid_displacement=skid,
                slip_displacement=displacement,
                slipping=slipping,
                slip_events=self._events[side],
            )
        mujoco.mj_subtreeVel(self.model, data)
        return Measurement(
            time=time,
            feet=MappingProxyType(feet),
            contacts=c,
            com=data.subtree_com[self.root_body].copy(),
            com_velocity=data.subtree_linvel[self.root_body].copy(),
            other_contacts=others,
        )

    def _contacts(self, data: mujoco.MjData) -> tuple[Contacts, IntArray, FloatArray, int]:
        """The foot-terrain contacts, the foot row of each, the packed per-contact columns that
        :meth:`sample` sums per foot (see ``_PACKED``), and the number of other contacts.
        """
        con = data.contact
        geom = con.geom
        n = len(geom)
        row1 = self._geom_row[geom[:, 1]]
        typical = (row1 >= 0) & self._ground[geom[:, 0]]  # the terrain is geom[0], a foot geom[1]
        idx: IntArray | None
        if typical.all():
            idx, rows, foot_geom = None, row1, geom[:, 1]
            frame = con.frame.reshape(n, 3, 3)
        else:
            row0 = self._geom_row[geom[:, 0]]
            idx = np.flatnonzero(typical | ((row0 >= 0) & self._ground[geom[:, 1]]))
            rows = np.where(typical, row1, row0)[idx]
            foot_geom = np.where(typical, geom[:, 1], geom[:, 0])[idx]
            # the contact force acts on geom[1] along the frame's normal: flip the frame for a foot
            # that is geom[0], so that forces, normals and velocities all refer to the foot
            frame = con.frame.reshape(n, 3, 3)[idx] * np.where(typical[idx], 1.0, -1.0)[:, None, None]
        k = len(rows)
        pos = con.pos if idx is None else con.pos[idx]
        local = self._local(data, idx)  # (k, 2, 3): contact-frame force and relative tangential velocity
        if local is None:
            local = self._local_slow(data, idx, pos, frame, foot_geom)
        packed = np.empty((k, _PACKED))
        world = packed[:, 0:6].reshape(k, 2, 3)
        np.matmul(local, frame, out=world)  # force on the foot, slip velocity of the foot
        fn = local[:, 0, 0]
        slip_velocity = world[:, 1].copy()
        packed[:, 3:6] *= fn[:, None]  # summed per foot: the normal-force-weighted mean velocity
        np.einsum("ijk,nj,nk->ni", _LEVI_CIVITA, pos, world[:, 0], out=packed[:, 6:9])  # p x f
        np.multiply(frame[:, 0, :], fn[:, None], out=packed[:, 9:12])
        mu = con.friction[:, 0] if idx is None else con.friction[idx, 0]
        packed[:, 12] = fn
        packed[:, 13] = mu * fn
        packed[:, 14] = 1.0
        ft = np.hypot(local[:, 0, 1], local[:, 0, 2])
        margin = np.full(k, np.nan)
        np.subtract(1.0, ft / np.maximum(packed[:, 13], MIN_NORMAL_FORCE), out=margin, where=fn > MIN_NORMAL_FORCE)
        result = Contacts(
            side=self._row_side[rows],
            geom=foot_geom,
            position=pos,
            normal=frame[:, 0, :],
            force=world[:, 0],
            normal_force=fn,
            tangential_force=ft,
            friction=mu,
            margin=margin,
            slip_velocity=slip_velocity,
        )
        return result, rows, packed, n - k

    def _local(self, data: mujoco.MjData, idx: IntArray | None) -> FloatArray | None:
        """Contact-frame (force, tangential velocity of geom[1] relative to geom[0]) from the
        elliptic-cone constraint rows, whose first three entries are the contact frame's; ``None``
        when that layout does not apply (pyramidal cones, condim 1, excluded contacts).
        """
        con = data.contact
        adr = con.efc_address if idx is None else con.efc_address[idx]
        if adr.size == 0:
            return np.zeros((0, 2, 3))
        if not self._elliptic or adr.min() < 0:
            return None
        if not self._all_condim3 and (con.dim if idx is None else con.dim[idx]).min() < 3:  # noqa: PLR2004
            return None
        rows = adr[:, None] + _XYZ
        local = np.empty((adr.size, 2, 3))
        local[:, 0] = data.efc_force[rows]
        local[:, 1] = data.efc_vel[rows]
        local[:, 1, 0] = 0.0
        if idx is not None:  # a foot that is geom[0] moves opposite to the relative velocity
            local[:, 1] *= np.where(self._geom_row[con.geom[idx, 1]] >= 0, 1.0, -1.0)[:, None]
        return local

    def _local_slow(
        self, data: mujoco.MjData, idx: IntArray | None, pos: FloatArray, frame: FloatArray, foot_geom: IntArray
    ) -> FloatArray:
        """As :meth:`_local` through ``mj_contactForce`` and the bodies' ``cvel`` (any cone), with
        the velocity already that of the foot (``frame`` is the foot-oriented frame).
        """
        out = np.zeros((len(pos), 2, 3))
        f6 = np.zeros(6)
        for r, i in enumerate(range(len(pos)) if idx is None else idx):
            mujoco.mj_contactForce(self.model, data, int(i), f6)
            out[r, 0] = f6[:3]
        body = self._geom_body[foot_geom]
        cvel = data.cvel[body]
        v = cvel[:, 3:] + _cross(cvel[:, :3], pos - data.subtree_com[self._rootid[body]])
        out[:, 1] = np.matmul(frame, v[:, :, None])[:, :, 0]
        out[:, 1, 0] = 0.0
        if idx is not None:  # undo the flip that np.matmul(local, frame) will apply again
            out[:, 1] *= np.where(self._geom_row[data.contact.geom[idx, 1]] >= 0, 1.0, -1.0)[:, None]
        return out


_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of (k, 3) arrays (np.cross costs ~15 us on small arrays, this ~3)."""
    return np.einsum("ijk,nj,nk->ni", _LEVI_CIVITA, a, b)
