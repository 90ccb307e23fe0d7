"""Segment parameters of a human-scale biped from its height H and mass M.

Every value the ``models/biped*`` MJCF files hold for lengths, masses, centres of mass and
inertias is derived here, from the same tables, so a model of another size is the same derivation
with another (H, M), and a test holds each shipped model to it.

Sources (the ``README.md`` of each model quotes them row by row):

* "Winter": D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley,
  2009: Fig. 4.1 (segment lengths as fractions of H) and Table 4.1 (Dempster's mass fractions,
  CoM locations and radii of gyration K about the segment CoM, sagittal).
* "de Leva": P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
  *J. Biomech.* 29(9):1223-1230, 1996 (male values): longitudinal radii, trunk axis ratios.
* The brief: the 0.24 m x 0.10 m rigid sole of the 1.83 m biped (scaled with H for other heights;
  Winter's foot breadth, 0.055 H, is 0.101 m at 1.83 m).

Values marked *guessed* in the READMEs (pelvis CoM height, pelvis box, hip separation, torso origin,
the ankle's place over the sole) were chosen for the 1.83 m biped and are scaled with H here.
"""

from __future__ import annotations

from dataclasses import dataclass

# Winter Fig. 4.1: lengths as fractions of H
THIGH_LENGTH = 0.245  # greater trochanter to knee
SHANK_LENGTH = 0.246  # knee to ankle
ANKLE_HEIGHT = 0.039  # ankle (malleolus) above the sole
HAT_LENGTH = 0.818 - 0.530  # greater trochanter to glenohumeral joint
# Winter Table 4.1: mass fractions of M
THIGH_MASS = 0.100
SHANK_MASS = 0.0465
FOOT_MASS = 0.0145
HAT_MASS = 0.678
PELVIS_MASS = 0.142  # Dempster's pelvis, part of HAT
# Winter Table 4.1: CoM from the proximal end, fraction of the segment length
LEG_COM = 0.433  # thigh and shank alike
HAT_COM = 0.626
# radii of gyration about the CoM, fractions of the segment length
THIGH_K = 0.323  # Winter, transverse (used for both transverse axes)
SHANK_K = 0.302
HAT_K = 0.496
THIGH_K_LONG = 0.149  # de Leva, longitudinal
SHANK_K_LONG = 0.102
TRUNK_X_OVER_Y = 0.328 / 0.306  # de Leva trunk: sagittal over transverse radius
TRUNK_Z_OVER_Y = 0.169 / 0.306  # longitudinal over transverse
# the 1.83 m biped's choices, as fractions of its H (brief and guessed values, scaled with H)
REFERENCE_HEIGHT = 1.83  # m
SOLE_LENGTH = 0.24 / REFERENCE_HEIGHT  # the brief's sole
SOLE_WIDTH = 0.10 / REFERENCE_HEIGHT
SOLE_CENTRE_AHEAD_OF_ANKLE = 0.05 / REFERENCE_HEIGHT  # guessed: ankle 0.07 m in front of the heel
PELVIS_COM_ABOVE_HIPS = 0.07 / REFERENCE_HEIGHT  # guessed
PELVIS_BOX = (0.18 / REFERENCE_HEIGHT, 0.30 / REFERENCE_HEIGHT, 0.16 / REFERENCE_HEIGHT)  # guessed
HIP_SEPARATION = 0.18 / REFERENCE_HEIGHT  # guessed, inside Winter's 0.191 H bitrochanteric width
TORSO_ORIGIN_ABOVE_PELVIS = 0.12 / REFERENCE_HEIGHT  # guessed, matters only for the imu site


def _leg_segment(mass: float, length: float, k: float, k_long: float) -> Segment:
    """A thigh or shank hanging from its proximal joint: CoM ``LEG_COM`` of the length below it,
    radius of gyration ``k`` of the length about both transverse axes and ``k_long`` about its own.
    """
    transverse = mass * (k * length) ** 2
    return Segment(mass, (0.0, 0.0, -LEG_COM * length), (transverse, transverse, mass * (k_long * length) ** 2))


def _box(mass: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    """Principal inertia of a solid box with edges a (x), b (y), c (z), in [kg m^2]."""
    return (mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12)


@dataclass(frozen=True)
class Segment:
    """A rigid segment.

    Attributes:
        mass: in [kg].
        com: centre of mass in the segment's body frame, in [m].
        inertia: principal moments about the CoM (x, y, z), in [kg m^2].
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float]


@dataclass(frozen=True)
class Anthropometry:
    """The derived parameters of one biped (SI units; body frames as in ``models/biped``).

    Attributes:
        height, mass: H in [m] and M in [kg].
        thigh_length, shank_length, ankle_height: hip-knee, knee-ankle, ankle-sole, in [m].
        hip_separation: distance between the hip joint centres, in [m].
        sole_length, sole_width: the rigid sole's contact rectangle, in [m].
        sole_centre_ahead_of_ankle: the sole centre's x in the foot frame, in [m].
        torso_origin_above_pelvis: in [m].
        pelvis, torso, thigh, shank, foot: the segments (torso = HAT minus pelvis).
    """

    height: float
    mass: float
    thigh_length: float
    shank_length: float
    ankle_height: float
    hip_separation: float
    sole_length: float
    sole_width: float
    sole_centre_ahead_of_ankle: float
    torso_origin_above_pelvis: float
    pelvis: Segment
    torso: Segment
    thigh: Segment
    shank: Segment
    foot: Segment

    @property
    def leg_length(self) -> float:
        """Hip joint centre to the sole with a straight leg, in [m]."""
        return self.thigh_length + self.shank_length + self.ankle_height

    @property
    def total_mass(self) -> float:
        """Sum of the segment masses (equals ``mass``), in [kg]."""
        return self.pelvis.mass + self.torso.mass + 2 * (self.thigh.mass + self.shank.mass + self.foot.mass)


def derive(height: float, mass: float) -> Anthropometry:
    """The biped of height ``height`` [m] and mass ``mass`` [kg] (module docstring).

    The HAT (head, arms, trunk) is split into the pelvis (Dempster's fraction, CoM guessed 0.07 H/1.83
    above the hips, inertia of a solid box) and a rigid torso whose CoM and inertia make the two
    together Winter's HAT: CoM ``HAT_COM`` of the HAT length above the hips, pitch radius ``HAT_K``,
    roll and yaw scaled from pitch by de Leva's trunk ratios, parallel-axis terms removed.
    """
    if not (0.5 <= height <= 2.5 and 10.0 <= mass <= 200.0):  # noqa: PLR2004
        raise ValueError(f"height {height!r} m and mass {mass!r} kg: expected a human scale (0.5-2.5 m, 10-200 kg)")
    h, m = height, mass
    l_thigh, l_shank, ankle = THIGH_LENGTH * h, SHANK_LENGTH * h, ANKLE_HEIGHT * h
    sole_l, sole_w = SOLE_LENGTH * h, SOLE_WIDTH * h
    thigh = _leg_segment(THIGH_MASS * m, l_thigh, THIGH_K, THIGH_K_LONG)
    shank = _leg_segment(SHANK_MASS * m, l_shank, SHANK_K, SHANK_K_LONG)
    ahead = SOLE_CENTRE_AHEAD_OF_ANKLE * h
    foot_mass = FOOT_MASS * m
    foot = Segment(foot_mass, (ahead, 0.0, -ankle / 2), _box(foot_mass, sole_l, sole_w, ankle))
    pelvis_mass = PELVIS_MASS * m
    pelvis_com = PELVIS_COM_ABOVE_HIPS * h
    pelvis = Segment(pelvis_mass, (0.0, 0.0, pelvis_com), _box(pelvis_mass, *(d * h for d in PELVIS_BOX)))
    hat_mass, hat_length = HAT_MASS * m, HAT_LENGTH * h
    hat_com = HAT_COM * hat_length  # above the hips
    torso_mass = hat_mass - pelvis_mass
    torso_com = (hat_mass * hat_com - pelvis_mass * pelvis_com) / torso_mass  # above the hips
    i_y = hat_mass * (HAT_K * hat_length) ** 2
    hat_inertia = (i_y * TRUNK_X_OVER_Y**2, i_y, i_y * TRUNK_Z_OVER_Y**2)
    shift = pelvis_mass * (hat_com - pelvis_com) ** 2 + torso_mass * (torso_com - hat_com) ** 2
    torso_inertia = (
        hat_inertia[0] - pelvis.inertia[0] - shift,
        hat_inertia[1] - pelvis.inertia[1] - shift,
        hat_inertia[2] - pelvis.inertia[2],
    )
    origin = TORSO_ORIGIN_ABOVE_PELVIS * h
    torso = Segment(torso_mass, (0.0, 0.0, torso_com - origin), torso_inertia)
    return Anthropometry(
        height=h,
        mass=m,
        thigh_length=l_thigh,
        shank_length=l_shank,
        ankle_height=ankle,
        hip_separation=HIP_SEPARATION * h,
        sole_length=sole_l,
        sole_width=sole_w,
        sole_centre_ahead_of_ankle=ahead,
        torso_origin_above_pelvis=origin,
        pelvis=pelvis,
        torso=torso,
        thigh=thigh,
        shank=shank,
        foot=foot,
    )
