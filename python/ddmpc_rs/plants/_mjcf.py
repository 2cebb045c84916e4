"""The MJCF of a differential-drive robot built from :class:`~ddmpc_rs.RobotParams`.

The chassis body's frame is point B on the axle (x forward, y to the left, z up); the wheels
hinge at ``y = +lL`` (left) and ``y = -lR`` (right); a frictionless caster ball sits ahead of
the centre of mass. Masses and inertias are split between the chassis, the wheels and an
optional payload so that the whole robot has mass ``m``, its centre of mass ``lT`` ahead of B
and inertia ``JT`` about the vertical through it, and each wheel's axis carries ``J pG²``
(the motor's and the wheel's inertia, reflected through the gearbox).
"""

from __future__ import annotations

import dataclasses

from ..params import RobotParams

#: The wheels' own mass [kg] (part of ``m``) and the caster's.
WHEEL_MASS_KG = 0.05
CASTER_MASS_KG = 0.01


@dataclasses.dataclass(frozen=True)
class EngineSettings:
    """The contact and integration settings of the engine (see ``docs/physics-engine.md``)."""

    timestep: float = 5e-4
    """MuJoCo's step [s]; the motors' currents are stepped exactly over each."""
    timeconst: float = 1e-3
    """``solref`` time constant of every contact [s] (MuJoCo's default is 0.02)."""
    dampratio: float = 1.0
    """``solref`` damping ratio."""
    solimp: tuple[float, float, float] = (0.99, 0.999, 1e-4)
    """``solimp`` ``(d0, dwidth, width)``: the constraint's impedance (MuJoCo's default
    ``(0.9, 0.95, 0.001)``)."""
    impratio: float = 1.0
    """Friction-to-normal impedance ratio (elliptic cones); higher makes the friction
    stiffer than the normal contact (MuJoCo's default, 1, is enough here)."""
    integrator: str = "implicitfast"
    """MuJoCo's integrator: ``"implicitfast"``, ``"Euler"``, ``"implicit"`` or ``"RK4"``."""
    noslip_iterations: int = 0
    """MuJoCo's no-slip post-pass, which removes the soft model's creep in friction (not
    needed with the stiff contacts above; MuJoCo's default is 0)."""


def robot_mjcf(
    p: RobotParams,
    *,
    engine: EngineSettings,
    friction: float,
    wheel_radii: tuple[float, float],
    payload_mass: float,
    payload_offset: tuple[float, float, float],
    caster_x: float,
    com_height: float,
) -> str:
    """The robot and a floor as an MJCF string."""
    r_l, r_r = wheel_radii
    # the caster ball touches the floor when the chassis is level on wheels of radius r
    r_c = 0.02
    m_w, m_c = WHEEL_MASS_KG, CASTER_MASS_KG
    m_body = p.m - 2 * m_w - m_c
    if m_body <= 0:
        raise ValueError(f"m = {p.m} kg is less than the wheels' and caster's mass")
    # the chassis' own centre of mass: the whole robot's is (lT, 0, com_height)
    x_b = (p.m * p.lT - m_c * caster_x) / m_body
    y_b = -(m_w * p.lL - m_w * p.lR) / m_body
    z_b = (p.m * com_height - m_c * (-(p.r - r_c))) / m_body
    # a wheel's inertia about its axle (a disc) and about a diameter; the armature carries
    # the rest of J pG²
    i_spin = 0.5 * m_w * p.r**2
    i_diam = 0.25 * m_w * p.r**2
    armature = p.J * p.pG**2 - i_spin
    if armature <= 0:
        raise ValueError(f"J pG² = {p.J * p.pG**2} kg m² is less than the wheel's own inertia")
    # yaw inertia about the vertical through T: JT = chassis + wheels + caster
    yaw_rest = 2 * i_diam + m_w * ((p.lT**2 + p.lL**2) + (p.lT**2 + p.lR**2))
    yaw_rest += m_c * (caster_x - p.lT) ** 2 + 1e-6
    yaw_rest += m_body * ((x_b - p.lT) ** 2 + y_b**2)
    i_zz = p.JT - yaw_rest
    if i_zz <= 0:
        raise ValueError(f"JT = {p.JT} kg m² is less than the wheels' and caster's share")
    # roll and pitch inertias of a plausible box; they touch the planar motion only through
    # the small tilts of the contacts
    i_xx, i_yy = 0.5 * i_zz, 0.6 * i_zz
    c = engine
    s0, s1, s2 = c.solimp
    hx, hy, hz = 0.5 * caster_x + 0.05, min(p.lL, p.lR) - 0.02, 0.02
    px, py, pz = payload_offset
    payload = ""
    if payload_mass > 0:
        # a 5 cm cube, rigidly on the chassis
        i_p = payload_mass * 0.05**2 / 6
        payload = f"""
      <body name="payload" pos="{px!r} {py!r} {pz!r}">
        <inertial pos="0 0 0" mass="{payload_mass!r}" diaginertia="{i_p!r} {i_p!r} {i_p!r}"/>
        <geom type="box" size="0.025 0.025 0.025" contype="0" conaffinity="0" rgba="1 .6 0 1"/>
      </body>"""
    return f"""<mujoco model="ddmpc_robot">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{c.timestep!r}" integrator="{c.integrator}" cone="elliptic"
          impratio="{c.impratio!r}" noslip_iterations="{c.noslip_iterations}"/>
  <default>
    <geom solref="{c.timeconst!r} {c.dampratio!r}" solimp="{s0!r} {s1!r} {s2!r}"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" condim="1" friction="0 0 0"/>
    <body name="chassis" pos="0 0 {p.r!r}">
      <freejoint name="base"/>
      <inertial pos="{x_b!r} {y_b!r} {z_b!r}" mass="{m_body!r}"
                diaginertia="{i_xx!r} {i_yy!r} {i_zz!r}"/>
      <geom name="body" type="box" pos="{0.5 * caster_x - 0.03!r} 0 0.03"
            size="{hx!r} {hy!r} {hz!r}" contype="0" conaffinity="0" rgba=".3 .5 .8 1"/>
      <body name="caster" pos="{caster_x!r} 0 {-(p.r - r_c)!r}">
        <inertial pos="0 0 0" mass="{m_c!r}" diaginertia="1e-6 1e-6 1e-6"/>
        <geom name="caster" type="sphere" size="{r_c!r}" condim="1" friction="0 0 0"/>
      </body>
      <body name="wheel_left" pos="0 {p.lL!r} 0">
        <joint name="left" type="hinge" axis="0 1 0" damping="{p.kr * p.pG**2!r}"
               armature="{armature!r}"/>
        <inertial pos="0 0 0" mass="{m_w!r}" diaginertia="{i_diam!r} {i_spin!r} {i_diam!r}"/>
        <geom name="wheel_left" type="sphere" size="{r_l!r}" condim="3"
              friction="{friction!r} 0 0"/>
      </body>
      <body name="wheel_right" pos="0 {-p.lR!r} 0">
        <joint name="right" type="hinge" axis="0 1 0" damping="{p.kr * p.pG**2!r}"
               armature="{armature!r}"/>
        <inertial pos="0 0 0" mass="{m_w!r}" diaginertia="{i_diam!r} {i_spin!r} {i_diam!r}"/>
        <geom name="wheel_right" type="sphere" size="{r_r!r}" condim="3"
              friction="{friction!r} 0 0"/>
      </body>{payload}
    </body>
  </worldbody>
</mujoco>
"""
