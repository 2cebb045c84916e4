"""A robot in the MuJoCo physics engine, with its DC motors integrated beside it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._arrays import expect_type, float_array, number, numbers
from ..params import RobotParams
from ._mjcf import EngineSettings, robot_mjcf

FloatArray = NDArray[np.float64]

#: How long the robot settles on its wheels at construction [s].
SETTLE_S = 0.3


def _import_mujoco() -> Any:
    hint = "MujocoPlant needs MuJoCo: pip install 'ddmpc_rs[mujoco]' (or pip install mujoco)"
    try:
        import mujoco
    except ImportError as e:
        raise ImportError(hint) from e
    if not hasattr(mujoco, "MjModel"):  # a half-removed install leaves an empty package
        raise ImportError(hint)
    return mujoco


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class MujocoPlant:
    """The robot as a rigid-body simulation in MuJoCo, with the :class:`~ddmpc_rs.Plant`
    interface.

    The chassis rides on two wheels hinged at ``lL`` left and ``lR`` right of point B, which
    touch the floor with friction, and on a frictionless caster ball ahead; the centre of mass
    is ``lT`` ahead of B, the whole robot weighs ``m`` and has inertia ``JT`` about the
    vertical through its centre of mass, each wheel's axis carries ``J pG²``, the motors'
    loss ``kr`` is the hinges' damping ``kr pG²``, and the chassis' losses ``kv``, ``kw``
    are a force ``-kv v_B`` along the heading through B and a moment ``-kw ω_B``
    (``docs/physics-engine.md``). The physics engine has the terms of the centre of mass
    ahead of the axle whatever ``params.com_coupling`` says: it is a rigid body.

    The motors' electrical equations, ``L di/dt = u U0 - R i - Rz (i_L + i_R) - K ω``, are
    integrated beside MuJoCo: over each engine step the currents are stepped exactly under
    the back-EMF of the shaft speed extrapolated to the step's middle, and the hinges get
    the step's mean motor torque ``K i pG``.

    Parameters
    ----------
    params : RobotParams
        The robot.
    T : float
        Sample time [s]; :meth:`advance` holds the input over it.
    payload_mass : float
        An extra mass [kg] rigidly on the chassis (a 5 cm cube), not in ``params``.
    payload_offset : (float, float, float)
        Its centre [m] in the chassis frame at B: forward, to the left, up.
    wheel_radii : (float, float), optional
        The left and right wheels' radii [m]; ``(r, r)`` by default.
    friction : float
        The wheels' sliding friction coefficient on the floor.
    com_coupling : bool
        True (the default) is the rigid body. False applies the opposite of the two terms
        of ``docs/model.md`` §11 (a force ``-m lT ω_B²`` along the heading and a moment
        ``+m lT v_B ω_B``) so that the engine's robot follows the paper's model: a check of
        the engine against ``Plant(RobotParams(com_coupling=False))``, not a robot.
    engine : EngineSettings, optional
        Engine step and contact settings; the defaults hold the wheels' rolling radius
        within 10⁻⁵ relative (``docs/physics-engine.md``).
    caster_x : float
        The caster's distance ahead of B [m].
    com_height : float
        The centre of mass' height above the axle [m].
    log_contacts : bool
        Record the contact forces at every engine step (:attr:`contact_log`), for checks of
        the contacts; it slows the run.

    Raises
    ------
    ImportError
        If MuJoCo is not installed (``pip install 'ddmpc_rs[mujoco]'``).
    InvalidValueError
        If a value is out of range, or the masses and inertias of ``params`` cannot be split
        between a chassis and its wheels.

    Notes
    -----
    The engine's state (heights, tilts, wheel angles, contacts) carries over from one
    :meth:`advance` to the next as long as each call passes the state the previous one
    returned. Any other state places the robot afresh: level at its settled height, the
    chassis moving as the wheel speeds say without slip.
    """

    def __init__(
        self,
        params: RobotParams,
        T: float,
        *,
        payload_mass: float = 0.0,
        payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
        wheel_radii: tuple[float, float] | None = None,
        friction: float = 1.0,
        com_coupling: bool = True,
        engine: EngineSettings | None = None,
        caster_x: float = 0.2,
        com_height: float = 0.0,
        log_contacts: bool = False,
    ) -> None:
        expect_type("params", params, RobotParams, "a RobotParams")
        expect_type("com_coupling", com_coupling, bool, "a bool")
        self.params = params
        self.T = _positive("T", T)
        self.payload_mass = number("payload_mass", payload_mass)
        if not (self.payload_mass >= 0 and math.isfinite(self.payload_mass)):
            raise _core.InvalidValueError(
                f"invalid `payload_mass` = {payload_mass!r}: must be >= 0"
            )
        off = numbers("payload_offset", payload_offset, 3)
        if not all(math.isfinite(v) for v in off):
            raise _core.InvalidValueError(
                f"invalid `payload_offset` = {payload_offset!r}: must be finite"
            )
        self.payload_offset = (off[0], off[1], off[2])
        radii = (params.r, params.r) if wheel_radii is None else wheel_radii
        rl, rr = numbers("wheel_radii", radii, 2)
        self.wheel_radii = (_positive("wheel_radii[0]", rl), _positive("wheel_radii[1]", rr))
        self.friction = _positive("friction", friction)
        self.com_coupling = com_coupling
        self.engine = EngineSettings() if engine is None else engine
        expect_type("engine", self.engine, EngineSettings, "an EngineSettings or None")
        self.caster_x = _positive("caster_x", caster_x)
        if self.caster_x <= params.lT:
            raise _core.InvalidValueError(
                f"invalid `caster_x` = {caster_x!r}: the caster must be ahead of the centre of "
                f"mass (lT = {params.lT})"
            )
        self.com_height = number("com_height", com_height)
        if not math.isfinite(self.com_height):
            raise _core.InvalidValueError(f"invalid `com_height` = {com_height!r}: must be finite")
        mujoco = _import_mujoco()
        self._mj = mujoco
        expect_type("log_contacts", log_contacts, bool, "a bool")
        self._log: list[tuple[float, ...]] | None = [] if log_contacts else None
        try:
            xml = robot_mjcf(
                params,
                engine=self.engine,
                friction=self.friction,
                wheel_radii=self.wheel_radii,
                payload_mass=self.payload_mass,
                payload_offset=self.payload_offset,
                caster_x=self.caster_x,
                com_height=self.com_height,
            )
        except ValueError as e:
            raise _core.InvalidValueError(f"invalid `params` = {params!r}: {e}") from None
        self.mjcf = xml
        """The MJCF the engine runs."""
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._chassis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self._geoms = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
            for name in ("wheel_left", "wheel_right", "caster")
        ]
        self._dof = [
            int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)])
            for name in ("left", "right")
        ]
        self._steps = max(1, round(self.T / m.opt.timestep))
        if abs(self._steps * m.opt.timestep - self.T) > 1e-9 * self.T:
            raise _core.InvalidValueError(
                f"invalid `T` = {T!r}: not a whole number of engine steps of {m.opt.timestep} s"
            )
        self._electrical(m.opt.timestep)
        self._settle()
        self._last: FloatArray | None = None
        self._current = np.zeros(2)
        self._speed_prev = np.zeros(2)
        self._twist_prev = (0.0, 0.0)
        self._alpha = 0.0

    # --- the motors' electrical part -------------------------------------------------------

    def _electrical(self, h: float) -> None:
        p = self.params
        s = np.array([[p.R + p.Rz, p.Rz], [p.Rz, p.R + p.Rz]])
        a = -s / p.L
        w, v = np.linalg.eigh(a)  # symmetric: real poles
        e = v @ np.diag(np.exp(w * h)) @ v.T
        # the mean of e^{A t} over the step: A⁻¹ (e^{Ah} - I) / h
        mean = v @ np.diag(np.expm1(w * h) / (w * h)) @ v.T
        self._s_inv = np.linalg.inv(s)
        self._exp = e
        self._mean = mean

    # --- placing and settling --------------------------------------------------------------

    def _settle(self) -> None:
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        for _ in range(round(SETTLE_S / m.opt.timestep)):
            mj.mj_step(m, d)
        self._rest_z = float(d.qpos[2])
        self._rest_quat = d.qpos[3:7].copy()

    def place(self, state: ArrayLike) -> None:
        """Puts the robot at ``state`` ``[iL, iR, wL, wR, x, y, alpha]``: level at its
        settled height, the chassis moving as the wheel speeds say without slip."""
        s = self._state("state", state)
        mj, m, d = self._mj, self.model, self.data
        p = self.params
        mj.mj_resetData(m, d)
        x, y, a = s[4], s[5], s[6]
        d.qpos[0:3] = (x, y, self._rest_z)
        yaw = np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)])
        q = np.empty(4)
        mj.mju_mulQuat(q, yaw, self._rest_quat)
        d.qpos[3:7] = q
        rg, length = p.r_G, p.lL + p.lR
        v = rg / length * (p.lR * s[2] + p.lL * s[3])
        w = rg / length * (s[3] - s[2])
        d.qvel[0:3] = (v * math.cos(a), v * math.sin(a), 0.0)
        # the free joint's angular velocity is in the body frame
        rot = np.empty(9)
        mj.mju_quat2Mat(rot, q)
        d.qvel[3:6] = rot.reshape(3, 3).T @ np.array([0.0, 0.0, w])
        # the hinges turn at the shaft speeds over the gearbox
        for j, dof in enumerate(self._dof):
            d.qvel[dof] = s[2 + j] / p.pG
        mj.mj_forward(m, d)
        self._current = s[:2].copy()
        self._speed_prev = s[2:4].copy()
        self._twist_prev = (v, w)
        self._alpha = float(a)
        self._last = s.copy()

    # --- the Plant interface ---------------------------------------------------------------

    def advance(self, state: ArrayLike, u: ArrayLike) -> tuple[FloatArray, float]:
        """One sample of ``T`` under the held input.

        Parameters
        ----------
        state : array_like, shape (7,)
            ``[iL, iR, wL, wR, x, y, alpha]``; the one the previous call returned continues
            the engine's run, any other places the robot afresh (:meth:`place`).
        u : array_like, shape (2,)
            ``[uL, uR]``, fractions of ``U0``.

        Returns
        -------
        state : ndarray, shape (7,)
            The state one sample later: currents, motor shaft speeds ``pG * hinge speed``,
            and point B's pose (``alpha`` continuous over turns).
        peak_current : float
            The largest ``|iL|, |iR|`` at the engine's steps inside the sample [A].

        Raises
        ------
        InvalidValueError
            If a shape is wrong or an entry is not finite.
        """
        s = self._state("state", state)
        uu = float_array("u", u)
        if uu.shape != (2,) or not np.all(np.isfinite(uu)):
            raise _core.InvalidValueError(
                f"invalid `u` = {u!r}: expected 2 finite numbers [uL, uR]"
            )
        if self._last is None or not np.array_equal(s, self._last):
            self.place(s)
        peak = self._run(float(uu[0]), float(uu[1]))
        out = self.state()
        self._last = out.copy()
        return out, peak

    def state(self) -> FloatArray:
        """``[iL, iR, wL, wR, x, y, alpha]`` now."""
        d, p = self.data, self.params
        # from the free joint's own coordinates: MuJoCo's derived positions lag a step
        qw, qx, qy, qz = d.qpos[3:7]
        yaw = math.atan2(2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
        self._alpha += _wrap(yaw - self._alpha)
        pos = d.qpos[0:2]
        return np.array(
            [
                self._current[0],
                self._current[1],
                p.pG * d.qvel[self._dof[0]],
                p.pG * d.qvel[self._dof[1]],
                pos[0],
                pos[1],
                self._alpha,
            ]
        )

    def _run(self, u_l: float, u_r: float) -> float:
        mj, m, d, p = self._mj, self.model, self.data, self.params
        k_e, pg = p.K, p.pG
        u0 = p.U0
        (s00, s01), (s10, s11) = self._s_inv
        (e00, e01), (e10, e11) = self._exp
        (m00, m01), (m10, m11) = self._mean
        dof_l, dof_r = self._dof
        body = self._chassis
        ml = p.m * p.lT
        cancel = not self.com_coupling
        il, ir = float(self._current[0]), float(self._current[1])
        wl_prev, wr_prev = float(self._speed_prev[0]), float(self._speed_prev[1])
        peak = max(abs(il), abs(ir))
        v_prev, w_prev = self._twist_prev
        qpos, qvel, xfrc, qfrc = d.qpos, d.qvel, d.xfrc_applied, d.qfrc_applied
        xpos, xipos = d.xpos, d.xipos
        kv, kw = p.kv, p.kw
        for _ in range(self._steps):
            wl, wr = pg * qvel[dof_l], pg * qvel[dof_r]
            # back-EMF at the step's middle, extrapolated from the last step
            bl = u_l * u0 - k_e * (1.5 * wl - 0.5 * wl_prev)
            br = u_r * u0 - k_e * (1.5 * wr - 0.5 * wr_prev)
            wl_prev, wr_prev = wl, wr
            fl, fr = s00 * bl + s01 * br, s10 * bl + s11 * br  # steady currents
            dl, dr = il - fl, ir - fr
            mean_l, mean_r = fl + m00 * dl + m01 * dr, fr + m10 * dl + m11 * dr
            il, ir = fl + e00 * dl + e01 * dr, fr + e10 * dl + e11 * dr
            qfrc[dof_l] = k_e * pg * mean_l
            qfrc[dof_r] = k_e * pg * mean_r
            # chassis losses at B: -kv v along the heading, -kw w about the vertical
            qw, qx, qy, qz = qpos[3], qpos[4], qpos[5], qpos[6]
            hx, hy = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + qw * qz)
            norm = math.hypot(hx, hy)
            hx, hy = hx / norm, hy / norm
            # B's velocity (the free joint's, world frame); the yaw rate from its body-frame
            # angular velocity
            v = qvel[0] * hx + qvel[1] * hy
            w = (
                2.0 * (qx * qz - qw * qy) * qvel[3]
                + 2.0 * (qy * qz + qw * qx) * qvel[4]
                + (1.0 - 2.0 * (qx * qx + qy * qy)) * qvel[5]
            )
            f = -kv * v
            tz = -kw * w
            if cancel:
                vm, wm = 1.5 * v - 0.5 * v_prev, 1.5 * w - 0.5 * w_prev
                f -= ml * wm * wm
                tz += ml * vm * wm
            v_prev, w_prev = v, w
            fx, fy = f * hx, f * hy
            # the force acts at B; MuJoCo applies xfrc at the body's centre of mass, whose
            # offset from B it kept from the last step
            rx, ry, rz = xpos[body] - xipos[body]
            xfrc[body, 0] = fx
            xfrc[body, 1] = fy
            xfrc[body, 3] = -rz * fy
            xfrc[body, 4] = rz * fx
            xfrc[body, 5] = tz + rx * fy - ry * fx
            mj.mj_step(m, d)
            peak = max(peak, abs(il), abs(ir))
            if self._log is not None:
                self._log_contacts()
        self._current[:] = (il, ir)
        self._speed_prev[:] = (wl_prev, wr_prev)
        self._twist_prev = (v_prev, w_prev)
        return peak

    @property
    def contact_log(self) -> FloatArray:
        """(n, 8), one row per engine step since construction (with ``log_contacts``):
        ``[t, N_L, N_R, N_caster, F_L, F_R, v_z, ω_pitch]``: the engine's time since the robot
        was last placed [s], the normal forces of the left and right wheels and the caster
        [N], the wheels' friction forces (their magnitude in the contact plane) [N], the
        chassis' vertical speed at B [m/s] and its pitch rate [rad/s]. Empty without
        ``log_contacts``. ``docs/physics-engine.md`` reads chattering off it."""
        return np.array(self._log if self._log else np.empty((0, 8)), dtype=np.float64)

    def _log_contacts(self) -> None:
        mj, m, d = self._mj, self.model, self.data
        normal = [0.0, 0.0, 0.0]
        friction = [0.0, 0.0]
        f6 = np.empty(6)
        for i in range(d.ncon):
            c = d.contact[i]
            for j, g in enumerate(self._geoms):
                if g in (c.geom1, c.geom2):
                    mj.mj_contactForce(m, d, i, f6)
                    normal[j] += f6[0]
                    if j < 2:
                        friction[j] += math.hypot(f6[1], f6[2])
        assert self._log is not None
        self._log.append((d.time, *normal, *friction, d.qvel[2], d.qvel[4]))

    def _state(self, name: str, state: ArrayLike) -> FloatArray:
        s = float_array(name, state)
        if s.shape != (7,) or not np.all(np.isfinite(s)):
            raise _core.InvalidValueError(
                f"invalid `{name}` = {state!r}: expected 7 finite numbers "
                "[iL, iR, wL, wR, x, y, alpha]"
            )
        return s


def _positive(name: str, value: object) -> float:
    v = number(name, value)
    if not (v > 0 and math.isfinite(v)):
        raise _core.InvalidValueError(f"invalid `{name}` = {value!r}: must be > 0")
    return v
