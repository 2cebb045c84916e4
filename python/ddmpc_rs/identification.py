"""Robot parameters fitted to a recorded run: grey-box least squares on the plant's simulation
error, an excitation input, and the logs it reads (``docs/real-robot.md``)."""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._arrays import expect_type, float_array, number
from .model import Plant, dynamics_matrices
from .params import RobotParams
from .simulation import MeasurementNoise

if TYPE_CHECKING:
    from .simulation import SimulationResult

FloatArray = NDArray[np.float64]

#: Columns of a log: ``t`` [s], the input ``uL, uR`` (fractions of ``U0``, held over
#: ``[t[k], t[k+1])``) and the measured ``iL, iR`` [A], ``wL, wR`` (motor shaft speeds,
#: rad/s), ``x, y`` [m], ``alpha`` [rad]. ``iL, iR`` may be left out.
LOG_COLUMNS = ("t", "uL", "uR", "iL", "iR", "wL", "wR", "x", "y", "alpha")
_STATE_COLUMNS = ("iL", "iR", "wL", "wR", "x", "y", "alpha")

#: The noise of the robustness table (docs/robustness.md): 1 cm, 0.01 rad, 2 % on speeds and
#: currents.
DOCUMENTED_NOISE = MeasurementNoise(
    position=0.01, angle=0.01, relative_speed=0.02, relative_current=0.02
)

#: Parameters fitted by default: the ones no ruler or datasheet gives (geometry and the supply
#: voltage are measured).
DEFAULT_FIT = ("R", "Rz", "K", "J", "JT", "kv", "kw")

#: A fitted parameter moves at most this factor from its initial value either way.
SEARCH_FACTOR = 10.0


@dataclasses.dataclass(frozen=True, eq=False)
class RunLog:
    """A recorded run: row ``k`` is the sample at ``t[k]``.

    ``state`` holds the measured ``[iL, iR, wL, wR, x, y, alpha]``; a robot that does not
    measure its currents has NaN in the first two columns. ``alpha`` may be wrapped or
    unwrapped. ``u[k]`` is the input held from ``t[k]`` to ``t[k+1]``.
    """

    t: FloatArray
    """(n,) [s], uniformly spaced."""
    u: FloatArray
    """(n, 2) ``[uL, uR]``, fractions of ``U0``."""
    state: FloatArray
    """(n, 7) measured ``[iL, iR, wL, wR, x, y, alpha]``."""

    def __post_init__(self) -> None:
        t = float_array("log.t", self.t)
        u = float_array("log.u", self.u)
        s = float_array("log.state", self.state)
        n = t.shape[0] if t.ndim == 1 else -1
        if n < 3:
            raise _core.InvalidValueError(
                f"invalid `log.t` with shape {t.shape}: expected at least 3 samples"
            )
        for name, a, cols in (("log.u", u, 2), ("log.state", s, 7)):
            if a.shape != (n, cols):
                raise _core.InvalidValueError(
                    f"invalid `{name}` with shape {a.shape}: expected ({n}, {cols})"
                )
        _check_finite("log.t", t, ("t",))
        _check_finite("log.u", u, ("uL", "uR"))
        _check_finite("log.state", s[:, 2:], _STATE_COLUMNS[2:])
        currents = s[:, :2]
        if np.isnan(currents).all(axis=0).any() and not np.isnan(currents).all():
            raise _core.InvalidValueError(
                "invalid `log.state`: one current measured and not the other"
            )
        if not np.isnan(currents).all():
            _check_finite("log.state", currents, ("iL", "iR"))
        dt = np.diff(t)
        T = (t[-1] - t[0]) / (n - 1)
        if not T > 0 or np.max(np.abs(dt - T)) > 0.01 * T:
            worst = int(np.argmax(np.abs(dt - T)))
            raise _core.InvalidValueError(
                f"invalid `log.t` = {float(t[worst + 1])!r} at row {worst + 1}: the samples "
                f"must be uniformly spaced (a step of {float(dt[worst])!r} s against the mean "
                f"{float(T)!r} s, at most 1 % apart)"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "state", s)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def sample_time(self) -> float:
        """The mean step of ``t``, to whole nanoseconds (a bag's clock) [s]."""
        T = float(self.t[-1] - self.t[0]) / (len(self) - 1)
        return round(T * 1e9) / 1e9

    @property
    def measured(self) -> str:
        """``"full"``, or ``"no_currents"`` when the currents are NaN."""
        return "no_currents" if np.isnan(self.state[:, 0]).all() else "full"

    def without_currents(self) -> RunLog:
        """The same log as a robot without current sensors records it."""
        s = self.state.copy()
        s[:, :2] = np.nan
        return RunLog(self.t, self.u, s)

    @classmethod
    def from_result(cls, result: SimulationResult) -> RunLog:
        """The plant's state and the applied input of a simulation."""
        return cls(result.t, result.u, result.state)

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes the :data:`LOG_COLUMNS` (without ``iL, iR`` when they were not measured),
        floats that round-trip."""
        cols = [c for c in LOG_COLUMNS if self.measured == "full" or c not in ("iL", "iR")]
        data = {"t": self.t, "uL": self.u[:, 0], "uR": self.u[:, 1]}
        data.update({c: self.state[:, i] for i, c in enumerate(_STATE_COLUMNS)})
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for k in range(len(self)):
                w.writerow([repr(float(data[c][k])) for c in cols])


def _check_finite(name: str, a: FloatArray, cols: Sequence[str]) -> None:
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        k, j = (int(v) for v in bad[0])
        raise _core.InvalidValueError(
            f"invalid `{name}` column {cols[j]} = {float(a[k, j])!r} at row {k}: must be finite"
        )


def read_log(path: str | os.PathLike[str], *, topics: Mapping[str, str] | None = None) -> RunLog:
    """A log from a CSV file with :data:`LOG_COLUMNS` (others are ignored, so a
    ``SimulationResult.to_csv`` file reads) or from a rosbag2 (a directory, ``.mcap`` or
    ``.db3``) with the topics of :data:`ddmpc_rs.rosbag.TOPICS` (``topics`` renames them).

    Raises
    ------
    InvalidValueError
        If a column or topic is missing or a value is not a number, naming it.
    OSError
        If the file cannot be read.
    ImportError
        For a bag, if ``rosbags`` is not installed (``pip install 'ddmpc_rs[ros]'``).
    """
    p = Path(path)
    if p.suffix.lower() == ".csv" or (p.is_file() and p.suffix.lower() not in (".mcap", ".db3")):
        return _read_csv(p)
    from .rosbag import read_rosbag

    return read_rosbag(p, topics=topics)


def _read_csv(path: Path) -> RunLog:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise _core.InvalidValueError(f"invalid log {os.fspath(path)!r}: empty file")
    header = [h.strip() for h in rows[0]]
    required = [c for c in LOG_COLUMNS if c not in ("iL", "iR")]
    missing = [c for c in required if c not in header]
    if missing:
        raise _core.InvalidValueError(
            f"invalid log {os.fspath(path)!r}: missing column(s) {', '.join(missing)} "
            f"(a log has {', '.join(LOG_COLUMNS)}; iL, iR may be left out)"
        )
    with_currents = "iL" in header and "iR" in header
    cols = [*required, *(("iL", "iR") if with_currents else ())]
    data = np.empty((len(rows) - 1, len(cols)))
    for k, row in enumerate(rows[1:]):
        for j, c in enumerate(cols):
            i = header.index(c)
            cell = row[i] if i < len(row) else ""
            try:
                data[k, j] = float(cell)
            except ValueError:
                raise _core.InvalidValueError(
                    f"invalid `{c}` = {cell!r} in {os.fspath(path)} row {k + 2}: expected a number"
                ) from None
    get = {c: data[:, j] for j, c in enumerate(cols)}
    nan = np.full(len(data), np.nan)
    state = np.column_stack(
        [get.get("iL", nan), get.get("iR", nan), *(get[c] for c in _STATE_COLUMNS[2:])]
    )
    return RunLog(get["t"], np.column_stack([get["uL"], get["uR"]]), state)


def excitation(
    T: float,
    duration: float,
    seed: int = 0,
    *,
    kind: str = "prbs",
    mean: float = 0.5,
    sum_amplitude: float = 0.3,
    difference_amplitude: float = 0.2,
    hold: tuple[float, float] = (0.1, 2.0),
    frequencies: tuple[float, float] = (0.05, 2.0),
    u_min: float = 0.0,
    u_max: float = 1.0,
) -> FloatArray:
    """An input sequence that excites every parameter, within ``[u_min, u_max]``.

    The sum ``(uL + uR)/2 - mean`` drives the forward motion, the difference
    ``(uR - uL)/2`` the turning; each gets its own signal, so the forward and the turning
    dynamics are told apart.

    ``kind="prbs"``: each of the two is a random binary sequence of ``±amplitude``, held for
    a random time uniform in ``hold`` (rounded to samples), short holds exciting the
    transients and long ones the steady states. ``kind="chirp"``: each is a sine sweeping
    its frequency exponentially across ``frequencies`` [Hz], the difference at a random
    phase.

    Parameters
    ----------
    T : float
        Sample time [s].
    duration : float
        [s]; the sequence has ``round(duration / T) + 1`` rows.
    seed : int
        Seed of the random holds, levels and phase.

    Returns
    -------
    ndarray, shape (n, 2)
        ``[uL, uR]``, held from ``t[k] = k·T`` to ``t[k+1]``.

    Raises
    ------
    InvalidValueError
        If a value is out of range or the amplitudes do not fit in ``[u_min, u_max]``.
    """
    T = _positive("T", T)
    duration = _positive("duration", duration)
    n = round(duration / T) + 1
    if n > _core.MAX_SAMPLES:
        raise _core.InvalidValueError(
            f"invalid `duration` = {duration!r}: {n} samples, more than MAX_SAMPLES = "
            f"{_core.MAX_SAMPLES}"
        )
    if kind not in ("prbs", "chirp"):
        raise _core.InvalidValueError(f"invalid `kind` = {kind!r}: expected 'prbs' or 'chirp'")
    a_sum = number("sum_amplitude", sum_amplitude)
    a_diff = number("difference_amplitude", difference_amplitude)
    lo, hi = number("u_min", u_min), number("u_max", u_max)
    mid = number("mean", mean)
    if not (a_sum >= 0 and a_diff >= 0):
        raise _core.InvalidValueError(
            f"invalid `sum_amplitude`, `difference_amplitude` = {a_sum!r}, {a_diff!r}: must be >= 0"
        )
    # 1e-12: the decimal sums of the defaults, [0.05, 0.95] say, round either way
    if not (lo - 1e-12 <= mid - a_sum - a_diff and mid + a_sum + a_diff <= hi + 1e-12):
        raise _core.InvalidValueError(
            f"invalid `mean` = {mid!r}: mean ± (sum_amplitude + difference_amplitude) = "
            f"[{mid - a_sum - a_diff!r}, {mid + a_sum + a_diff!r}] must lie in "
            f"[u_min, u_max] = [{lo!r}, {hi!r}]"
        )
    rng = np.random.default_rng(_seed(seed))
    if kind == "prbs":
        h0, h1 = (_positive(f"hold[{i}]", v) for i, v in enumerate(hold))
        if h1 < h0:
            raise _core.InvalidValueError(
                f"invalid `hold` = {hold!r}: expected (shortest, longest)"
            )
        s = a_sum * _random_binary(n, T, h0, h1, rng)
        d = a_diff * _random_binary(n, T, h0, h1, rng)
    else:
        f0, f1 = (_positive(f"frequencies[{i}]", v) for i, v in enumerate(frequencies))
        t = T * np.arange(n)
        span = max(t[-1], T)
        # exponential sweep: the phase is the integral of f0 (f1/f0)^(t/span)
        rate = math.log(f1 / f0) / span if f1 != f0 else 0.0
        phase = 2 * math.pi * f0 * (t if rate == 0 else np.expm1(rate * t) / rate)
        s = a_sum * np.sin(phase)
        d = a_diff * np.sin(1.37 * phase + rng.uniform(0, 2 * math.pi))
    u = np.column_stack([mid + s - d, mid + s + d])
    return np.clip(u, lo, hi)


def _random_binary(
    n: int, T: float, shortest: float, longest: float, rng: np.random.Generator
) -> FloatArray:
    out = np.empty(n)
    k, level = 0, rng.choice((-1.0, 1.0))
    while k < n:
        steps = max(1, round(rng.uniform(shortest, longest) / T))
        out[k : k + steps] = level
        k += steps
        level = -level
    return out


def _positive(name: str, value: object) -> float:
    v = number(name, value)
    if not (v > 0 and math.isfinite(v)):
        raise _core.InvalidValueError(f"invalid `{name}` = {value!r}: must be > 0 and finite")
    return v


def _seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        expect_type("seed", seed, (), "an int")
    value: int = int(seed)  # type: ignore[call-overload]
    if value < 0:
        raise _core.InvalidValueError(f"invalid `seed` = {seed!r}: must be >= 0")
    return value


def open_loop(
    params: RobotParams,
    u: ArrayLike,
    T: float,
    *,
    initial_state: ArrayLike | None = None,
    noise: MeasurementNoise | None = None,
    substep: float = 1e-4,
) -> RunLog:
    """Runs ``dd.Plant`` on the inputs ``u`` and logs what its sensors measure.

    The noise is that of ``simulate``: Gaussian, ``noise.position`` [m] on ``x, y``,
    ``noise.angle`` [rad] on ``alpha``, and relative to the value on the speeds and currents
    (``relative_speed · |w|``), drawn from ``noise.seed``.

    Parameters
    ----------
    params : RobotParams
        The simulated robot.
    u : array_like, shape (n, 2)
        The input held over each sample, e.g. :func:`excitation`.
    T : float
        Sample time [s].
    initial_state : array_like, shape (7,), optional
        ``[iL, iR, wL, wR, x, y, alpha]`` at ``t = 0``; at rest at the origin by default.

    Returns
    -------
    RunLog
        ``n`` samples at ``t[k] = k·T``.
    """
    expect_type("params", params, RobotParams, "a RobotParams")
    if noise is not None:
        expect_type("noise", noise, MeasurementNoise, "a MeasurementNoise or None")
    inputs = float_array("u", u)
    if inputs.ndim != 2 or inputs.shape[1] != 2 or inputs.shape[0] < 3:
        raise _core.InvalidValueError(
            f"invalid `u` with shape {inputs.shape}: expected (n, 2) with n >= 3"
        )
    plant = Plant(params, T, substep)
    x = np.zeros(7) if initial_state is None else float_array("initial_state", initial_state)
    truth = np.empty((len(inputs), 7))
    truth[0] = x
    for k in range(len(inputs) - 1):
        x, _ = plant.advance(x, inputs[k])
        truth[k + 1] = x
    measured = truth.copy()
    if noise is not None:
        g = np.random.default_rng(_seed(noise.seed)).standard_normal(truth.shape)
        scale = [
            noise.relative_current * np.abs(truth[:, 0]),
            noise.relative_current * np.abs(truth[:, 1]),
            noise.relative_speed * np.abs(truth[:, 2]),
            noise.relative_speed * np.abs(truth[:, 3]),
            *(np.full(len(truth), v) for v in (noise.position, noise.position, noise.angle)),
        ]
        measured += g * np.column_stack(scale)
    return RunLog(T * np.arange(len(inputs), dtype=np.float64), inputs, measured)


@dataclasses.dataclass(frozen=True, eq=False)
class IdentificationResult:
    """What :func:`identify` found."""

    params: RobotParams
    """The fitted parameters (the others as in ``initial``)."""
    initial: RobotParams
    fit: tuple[str, ...]
    """The names fitted, in order."""
    standard_error: dict[str, float]
    """Standard error of each fitted parameter [its unit]; inf where not identifiable."""
    identifiable: dict[str, bool]
    """False for each fitted parameter the log does not pin: its relative standard error is
    above ``max_error`` (infinite when it has a share in a direction of the Jacobian whose
    singular value is below ``rcond`` times the largest)."""
    residuals: FloatArray
    """(n, c): simulated minus measured at every sample with the fitted parameters, columns
    :attr:`residual_names` (the heading wrapped to (-π, π]; the motors' row 0 is the start,
    zero)."""
    residual_names: tuple[str, ...]
    singular_values: FloatArray
    """Of the Jacobian of the weighted residuals by the log of each fitted parameter, in
    decreasing order, relative to the largest."""
    cost: float
    """Half the sum of the squared weighted residuals."""
    nfev: int
    message: str

    @property
    def not_identifiable(self) -> tuple[str, ...]:
        """The fitted parameters flagged as not identifiable."""
        return tuple(n for n in self.fit if not self.identifiable[n])

    @property
    def rms_residual(self) -> dict[str, float]:
        """RMS of each residual column, in its unit."""
        rms = np.sqrt(np.mean(self.residuals**2, axis=0))
        return {n: float(v) for n, v in zip(self.residual_names, rms, strict=True)}

    def to_toml(self, path: str | os.PathLike[str], *, comment: str | None = None) -> None:
        """Writes every parameter as a top-level key, what ``--params`` and
        ``RobotParams.from_toml`` read; the standard errors go in comments."""
        lines = [f"# {line}" for line in (comment or "").splitlines()]
        for name, value in self.params.to_dict().items():
            if isinstance(value, bool):
                lines.append(f"{name} = {'true' if value else 'false'}")
                continue
            line = f"{name} = {float(value)!r}"
            if name in self.standard_error:
                se = self.standard_error[name]
                note = "not identifiable" if not self.identifiable[name] else f"± {se:.3g}"
                line += f"  # fitted, {note}"
            lines.append(line)
        Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def identify(
    log: RunLog | SimulationResult | str | os.PathLike[str],
    initial: RobotParams | None = None,
    fit: Iterable[str] = DEFAULT_FIT,
    *,
    noise: MeasurementNoise = DOCUMENTED_NOISE,
    segment: float = 1.0,
    max_error: float = 0.01,
    rcond: float = 1e-7,
    substep: float = 1e-2,
    max_nfev: int | None = None,
) -> IdentificationResult:
    """Fits the parameters ``fit`` of ``initial`` to a recorded run.

    Grey-box least squares (``scipy.optimize.least_squares``) on the simulation error of
    ``dd.Plant``: the plant starts from the first measured state (its currents, when not
    measured, from the model at the measured speeds and input), is driven by the logged
    inputs over the whole run, and its prediction of every measured quantity at every sample
    is compared with the log. The motors and the chassis are linear and stable, so their
    simulation stays close to the log whatever the guess. The pose integrates the heading,
    so it restarts every ``segment`` seconds, which keeps a wrong guess's heading error from
    growing into metres; each segment's start pose is fitted too (the kinematics do not
    depend on where the robot is, so a better start moves the segment rigidly, solved in
    closed form for every guess: variable projection), which keeps the start's noise out of
    the fit. Each residual is weighted by its measurement noise (the relative ones times the
    channel's RMS); each parameter is searched in log scale within :data:`SEARCH_FACTOR` of
    its initial value.

    The standard errors are those of the linearised fit: from the Jacobian at the solution
    (by the log of each parameter, so the columns are relative) and the residuals' variance,
    with the directions whose singular value is below ``rcond`` times the largest not seen
    at all (infinite error). A parameter is identifiable when its relative standard error is
    at most ``max_error``. Some parameters only act in combinations, so the data never tell
    them apart: the supply voltage with the electrical and mechanical constants, the wheel
    radius with the gear ratio (only ``r / pG``), the chassis inertia with the centre of
    mass distance (only ``JT + m lT²``); on a symmetric robot also the motor inertia with the
    mass and the chassis inertia, and the three losses ``kr, kv, kw`` (two modes, forward
    and turning, each with one inertia and one loss). Such parameters keep the fitted values
    (their combination is right) and are flagged.

    Parameters
    ----------
    log : RunLog, SimulationResult or path
        The run; a path is read by :func:`read_log` (CSV or rosbag2).
    initial : RobotParams, optional
        The starting guess and the value of every parameter not fitted; the defaults by
        default.
    fit : iterable of str, or a comma-separated str
        Parameter names (fields of ``RobotParams``).
    noise : MeasurementNoise
        The sensors' noise, the weights of the residuals (``seed`` is not used).
    segment : float
        Interval [s] of the pose's restarts, at least two samples.
    max_error : float
        Largest relative standard error of an identifiable parameter.
    rcond : float
        Relative singular value below which a direction is not seen at all.
    substep : float
        The plant's longest sub-step [s] (the kinematics' RK4 step; the motors are exact).
    max_nfev : int, optional
        Most evaluations of the residuals (scipy's default when None).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    InvalidValueError
        If a name in ``fit`` is not a parameter, an argument is out of range, or the log is
        malformed (naming the field and the value); ``InvalidTypeError`` for an argument of
        the wrong type.
    """
    from scipy.optimize import least_squares

    if isinstance(log, str | os.PathLike):
        log = read_log(log)
    elif not isinstance(log, RunLog):
        from .simulation import SimulationResult

        expect_type("log", log, (RunLog, SimulationResult), "a RunLog, SimulationResult or path")
        log = RunLog.from_result(log)
    initial = RobotParams() if initial is None else initial
    expect_type("initial", initial, RobotParams, "a RobotParams")
    expect_type("noise", noise, MeasurementNoise, "a MeasurementNoise")
    names = _fit_names(fit, initial)
    T = log.sample_time
    per = round(_positive("segment", segment) / T)
    if per < 2:
        raise _core.InvalidValueError(
            f"invalid `segment` = {segment!r}: shorter than two samples of T = {T!r} s"
        )
    rcond = _positive("rcond", rcond)
    max_error = _positive("max_error", max_error)
    if max_nfev is not None and (
        isinstance(max_nfev, bool) or not isinstance(max_nfev, int) or max_nfev < 1
    ):
        raise _core.InvalidValueError(
            f"invalid `max_nfev` = {max_nfev!r}: expected a positive int or None"
        )
    problem = _Problem(log, initial, names, noise, per, _positive("substep", substep))
    x0 = np.zeros(len(names))
    bound = math.log(SEARCH_FACTOR)
    sol = least_squares(
        problem.weighted,
        x0,
        bounds=(-bound, bound),
        x_scale=1.0,
        max_nfev=max_nfev,
    )
    fitted = problem.params_at(sol.x)
    jac = np.asarray(sol.jac)
    # the columns are d(residual)/d(log p): relative changes, comparable across parameters
    _, sv, vt = np.linalg.svd(jac, full_matrices=False)
    rel = sv / sv[0] if sv[0] > 0 else np.zeros_like(sv)
    rank = int((rel > rcond).sum())
    s2 = 2.0 * float(sol.cost) / max(jac.shape[0] - rank - problem.projected, 1)
    # variance of each log p: the directions below rcond are not seen at all (infinite)
    var = (vt[:rank] ** 2 / sv[:rank, None] ** 2).sum(axis=0) * s2
    var[(vt[rank:] ** 2).sum(axis=0) > 1e-6] = math.inf
    values = fitted.to_dict()
    std = {n: float(values[n] * math.sqrt(var[i])) for i, n in enumerate(names)}
    identifiable = {n: bool(math.sqrt(var[i]) <= max_error) for i, n in enumerate(names)}
    residuals = problem.residuals(sol.x)
    return IdentificationResult(
        params=fitted,
        initial=initial,
        fit=names,
        standard_error=std,
        identifiable=identifiable,
        residuals=residuals,
        residual_names=problem.channels,
        singular_values=rel,
        cost=float(sol.cost),
        nfev=int(sol.nfev),
        message=str(sol.message),
    )


def _fit_names(fit: Iterable[str], initial: RobotParams) -> tuple[str, ...]:
    if isinstance(fit, str):
        fit = [f.strip() for f in fit.split(",") if f.strip()]
    names = tuple(fit)
    values = initial.to_dict()
    fields = tuple(_core.PARAM_FIELDS)
    if not names:
        raise _core.InvalidValueError("invalid `fit` = (): name at least one parameter")
    for n in names:
        if not isinstance(n, str) or n not in values:
            raise _core.InvalidValueError(
                f"invalid `fit` entry {n!r}: not a parameter (known: {', '.join(fields)})"
            )
        if n not in fields or not isinstance(values[n], float):
            raise _core.InvalidValueError(
                f"invalid `fit` entry {n!r}: a switch, not a number to fit"
            )
        if not values[n] > 0:
            raise _core.InvalidValueError(
                f"invalid `{n}` = {values[n]!r} in `initial`: a fitted parameter starts > 0"
            )
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise _core.InvalidValueError(f"invalid `fit`: {', '.join(dup)} named twice")
    return names


class _Problem:
    """The segmented simulation error of a log, as a function of the log-parameters."""

    def __init__(
        self,
        log: RunLog,
        initial: RobotParams,
        names: tuple[str, ...],
        noise: MeasurementNoise,
        per: int,
        substep: float,
    ) -> None:
        self.log, self.initial, self.names = log, initial, names
        self.per, self.substep, self.T = per, substep, log.sample_time
        self.currents = log.measured == "full"
        self.cols = [0, 1, 2, 3, 4, 5, 6] if self.currents else [2, 3, 4, 5, 6]
        self.channels = tuple(_STATE_COLUMNS[c] for c in self.cols)
        measured = log.state.copy()
        measured[:, 6] = np.unwrap(measured[:, 6])
        self.measured = measured
        rms = np.sqrt(np.mean(measured[:, :4] ** 2, axis=0))
        sigma = {
            "iL": noise.relative_current * rms[0],
            "iR": noise.relative_current * rms[1],
            "wL": noise.relative_speed * rms[2],
            "wR": noise.relative_speed * rms[3],
            "x": noise.position,
            "y": noise.position,
            "alpha": noise.angle,
        }
        field = {
            "iL": "relative_current",
            "iR": "relative_current",
            "wL": "relative_speed",
            "wR": "relative_speed",
            "x": "position",
            "y": "position",
            "alpha": "angle",
        }
        for c in self.channels:
            if not (sigma[c] > 0 and math.isfinite(sigma[c])):
                raise _core.InvalidValueError(
                    f"invalid `noise.{field[c]}` = {getattr(noise, field[c])!r}: must be > 0, "
                    f"it weighs the residual of {c} (for a channel at rest, 0 · RMS is 0)"
                )
        self.weights = np.array([1.0 / sigma[c] for c in self.channels])
        self.pose_weights = (1.0 / noise.position**2, 1.0 / noise.angle**2)
        # every segment's start pose is fitted: three values fewer to judge the fit by
        self.projected = 3 * len(range(0, len(log), per))

    def params_at(self, x: FloatArray) -> RobotParams:
        values = self.initial.to_dict()
        return self.initial.replace(
            **{n: values[n] * math.exp(float(v)) for n, v in zip(self.names, x, strict=True)}
        )

    def residuals(self, x: FloatArray) -> FloatArray:
        p = self.params_at(x)
        # the native step: the arrays are already checked float64
        advance = Plant(p, self.T, self.substep)._inner.advance
        if not self.currents:
            a, b, _ = dynamics_matrices(p)
            # quasi-steady currents: the electrical poles are far faster than a sample
            solve_i = np.linalg.solve(a[:2, :2], np.eye(2))
        log, n, per = self.log, len(self.log), self.per
        sim = np.empty((n, 7))
        x_k = self.measured[0].copy()
        if not self.currents:
            x_k[:2] = -solve_i @ (a[:2, 2:] @ x_k[2:4] + b[:2] @ log.u[0])
        sim[0] = x_k
        for k in range(n - 1):
            if k % per == 0:
                # the pose restarts from the measured one; the motors run on
                x_k[4:] = sim[k, 4:] = self.measured[k, 4:]
            x_k, _ = advance(x_k, log.u[k])
            sim[k + 1] = x_k
        r = np.empty((n, 7))
        r[:, :4] = sim[:, :4] - self.measured[:, :4]
        r[:, 4:] = self._pose_residuals(sim[:, 4:])
        return np.asarray(r[:, self.cols])

    def _pose_residuals(self, sim: FloatArray) -> FloatArray:
        """Each segment's simulated poses moved rigidly (a turn about its start and a shift)
        to fit the measured ones best: the kinematics do not depend on where the robot is,
        so the moved poses are the plant's from a better start, and the start's noise stays
        out of the fit (variable projection)."""
        n, per = len(sim), self.per
        meas = self.measured[:, 4:]
        seg = np.arange(n) // per
        first = np.arange(0, n, per)
        count = np.bincount(seg).astype(float)
        wp, wa = self.pose_weights
        d = sim[:, :2] - sim[first][seg, :2]
        phi = np.zeros(len(first))
        shift = np.zeros((len(first), 2))
        for _ in range(2):  # Gauss-Newton; the turn is of the order of the heading noise
            c, sn = np.cos(phi)[seg], np.sin(phi)[seg]
            rd = np.column_stack([c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1]])
            e = sim[first][seg, :2] + rd + shift[seg] - meas[:, :2]
            ea = _wrap(sim[:, 2] + phi[seg] - meas[:, 2])
            jp = np.column_stack([-rd[:, 1], rd[:, 0]])
            h = np.zeros((len(first), 3, 3))
            h[:, 0, 0] = h[:, 1, 1] = wp * count
            h[:, :2, 2] = h[:, 2, :2] = wp * _sums(jp, seg, len(first))
            h[:, 2, 2] = wp * np.bincount(seg, (jp**2).sum(axis=1)) + wa * count
            g = np.zeros((len(first), 3))
            g[:, :2] = wp * _sums(e, seg, len(first))
            g[:, 2] = wp * np.bincount(seg, (jp * e).sum(axis=1)) + wa * np.bincount(seg, ea)
            step = np.linalg.solve(h, -g[:, :, None])[:, :, 0]
            shift += step[:, :2]
            phi += step[:, 2]
        c, sn = np.cos(phi)[seg], np.sin(phi)[seg]
        rd = np.column_stack([c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1]])
        out = np.empty((n, 3))
        out[:, :2] = sim[first][seg, :2] + rd + shift[seg] - meas[:, :2]
        out[:, 2] = _wrap(sim[:, 2] + phi[seg] - meas[:, 2])
        return out

    def weighted(self, x: FloatArray) -> FloatArray:
        return np.asarray((self.residuals(x) * self.weights).ravel())


def _wrap(a: FloatArray) -> FloatArray:
    return np.asarray((a + math.pi) % (2 * math.pi) - math.pi)


def _sums(v: FloatArray, seg: NDArray[np.int64], m: int) -> FloatArray:
    return np.column_stack([np.bincount(seg, v[:, j], minlength=m) for j in range(v.shape[1])])


def perturbed(params: RobotParams, amplitude: float, seed: int) -> RobotParams:
    """``params`` with every numeric parameter times an independent uniform factor in
    ``[1 - amplitude, 1 + amplitude]`` (the random robots of the identification checks)."""
    a = number("amplitude", amplitude)
    if not 0 <= a < 1:
        raise _core.InvalidValueError(f"invalid `amplitude` = {amplitude!r}: must be in [0, 1)")
    rng = np.random.default_rng(_seed(seed))
    values: dict[str, Any] = params.to_dict()
    for n, v in values.items():
        if isinstance(v, float):
            values[n] = v * (1 + rng.uniform(-a, a))
    return RobotParams(**values)
