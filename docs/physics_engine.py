"""The figures of docs/physics-engine.md: ``python docs/physics_engine.py [open-loop | contacts |
closed-loop | perturbations] [--timestep S]`` (all four without an argument; needs
``pip install 'ddmpc_rs[mujoco]'``). Prints the tables as Markdown. ``--timestep`` sets the
engine's step in the closed loops (the contacts' time constant follows at twice it); the
default is the plant's, 0.5 ms. The closed loops take a minute or two.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import ddmpc_rs as dd
from ddmpc_rs.plants import EngineSettings, MujocoPlant

COUPLED = dd.RobotParams(com_coupling=True)
T = 0.1
MUJOCO_DEFAULTS = EngineSettings(
    timestep=0.002, timeconst=0.02, solimp=(0.9, 0.95, 0.001), impratio=1.0, noslip_iterations=0
)


def feedforward(p: dd.RobotParams, traj: dd.Trajectory, n: int) -> tuple[np.ndarray, np.ndarray]:
    c = dd.Controller(p, dd.MpcConfig(), traj)
    return c.initial_state(), np.array([c.feedforward(k) for k in range(n)])


def cases(p: dd.RobotParams, n: int = 20) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    t = np.arange(n) * T
    rest = np.zeros(7)
    return {
        "straight, u = (0.5, 0.5)": (rest, np.tile([0.5, 0.5], (n, 1))),
        "turn, u = (0.25, 0.3)": (rest, np.tile([0.25, 0.3], (n, 1))),
        "varying, u = 0.3 + 0.15 (sin 2t, cos 3t)": (
            rest,
            np.c_[0.3 + 0.15 * np.sin(2 * t), 0.3 + 0.15 * np.cos(3 * t)],
        ),
        "S-curve's feed-forward": feedforward(p, dd.trajectory.paper_s_curve(), n),
        "circle's feed-forward (r = 1 m, 0.5 rad/s)": feedforward(
            p, dd.trajectory.circle(1.0, 0.5, duration=20.0), n
        ),
        "eight's feed-forward (2 m, 0.8 rad/s)": feedforward(p, dd.trajectory.figure_eight(), n),
    }


def drive(plant: dd.Plant | MujocoPlant, s0: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    s, rows = s0, [s0]
    for u in inputs:
        s, _ = plant.advance(s, u)
        rows.append(s)
    return np.array(rows)


def gap_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.hypot(a[:, 4] - b[:, 4], a[:, 5] - b[:, 5]))) * 1e3


def open_loop() -> None:
    print("| 2 s of inputs | path [m] | engine vs Plant [mm] | 0.25 ms step [mm] |", end="")
    print(" losses off [mm] | MuJoCo's defaults [mm] | vs the paper's Plant [mm] |")
    print("|---|---|---|---|---|---|---|")
    fine = EngineSettings(timestep=2.5e-4, timeconst=5e-4)
    # kr, kv, kw at the smallest value RobotParams takes
    lossless = COUPLED.replace(kr=1e-12, kv=1e-12, kw=1e-12)
    for (name, (s0, u)), (_, (s0_l, u_l)) in zip(
        cases(COUPLED).items(), cases(lossless).items(), strict=True
    ):
        off = gap_mm(
            drive(dd.Plant(lossless, T), s0_l, u_l), drive(MujocoPlant(lossless, T), s0_l, u_l)
        )
        ours = drive(dd.Plant(COUPLED, T), s0, u)
        path = float(np.sum(np.hypot(np.diff(ours[:, 4]), np.diff(ours[:, 5]))))
        engine = drive(MujocoPlant(COUPLED, T), s0, u)
        finer = drive(MujocoPlant(COUPLED, T, engine=fine), s0, u)
        soft = drive(MujocoPlant(COUPLED, T, engine=MUJOCO_DEFAULTS), s0, u)
        paper = drive(dd.Plant(dd.RobotParams(), T), s0, u)
        print(
            f"| {name} | {path:.2f} | {gap_mm(ours, engine):.3f} | {gap_mm(ours, finer):.3f} | "
            f"{off:.3f} | {gap_mm(ours, soft):.1f} | {gap_mm(paper, engine):.0f} |"
        )
    paper = dd.RobotParams()
    print("\nThe two terms cancelled in the engine (`com_coupling=False`) against the paper's")
    print("Plant, on the paper robot's feed-forward:\n")
    print("| 2 s of inputs | engine vs Plant [mm] | 0.25 ms step [mm] |")
    print("|---|---|---|")
    for name, (s0, u) in cases(paper).items():
        ours = drive(dd.Plant(paper, T), s0, u)
        engine = drive(MujocoPlant(paper, T, com_coupling=False), s0, u)
        finer = drive(MujocoPlant(paper, T, com_coupling=False, engine=fine), s0, u)
        print(f"| {name} | {gap_mm(ours, engine):.3f} | {gap_mm(ours, finer):.3f} |")


def rolling(plant: MujocoPlant) -> tuple[float, float]:
    """The static sink [m] and the rolling radius on a straight run at 0.5 [m]."""
    sink = COUPLED.r - float(plant.data.qpos[2])
    s = np.zeros(7)
    for _ in range(10):
        s, _ = plant.advance(s, [0.5, 0.5])
    x0, th0 = plant.data.qpos[0], plant.data.qpos[7:9].copy()
    for _ in range(10):
        s, _ = plant.advance(s, [0.5, 0.5])
    return sink, float((plant.data.qpos[0] - x0) / np.mean(plant.data.qpos[7:9] - th0))


def contacts() -> None:
    print("| engine | sink at rest [µm] | rolling radius - r [µm] | relative |")
    print("|---|---|---|---|")
    for name, e in (
        ("the plant's (0.5 ms, solref 1 ms, solimp 0.99/0.999)", EngineSettings()),
        ("0.25 ms, solref 0.5 ms", EngineSettings(timestep=2.5e-4, timeconst=5e-4)),
        ("MuJoCo's defaults (2 ms, solref 20 ms, solimp 0.9/0.95)", MUJOCO_DEFAULTS),
    ):
        sink, radius = rolling(MujocoPlant(COUPLED, T, engine=e))
        print(
            f"| {name} | {sink * 1e6:.3f} | {(radius - COUPLED.r) * 1e6:.3f} | "
            f"{radius / COUPLED.r - 1:+.1e} |"
        )
    print("\nThe S-curve's feed-forward, 2 s, at every engine step:\n")
    print(
        "| engine | normal force L / R / caster [N] | fast part L / R / caster [mN] | "
        "largest step change > 5 ms after an input change [mN] | sign flips of that change "
        "per sample | max v_z [m/s] | max pitch rate [rad/s] | max friction / normal |"
    )
    print("|---|---|---|---|---|---|---|---|")
    c = dd.Controller(COUPLED, dd.MpcConfig(), dd.trajectory.paper_s_curve())
    for name, e in (("the plant's", EngineSettings()), ("MuJoCo's defaults", MUJOCO_DEFAULTS)):
        plant = MujocoPlant(COUPLED, T, engine=e, log_contacts=True)
        s = c.initial_state()
        for k in range(20):
            s, _ = plant.advance(s, c.feedforward(k))
        log = plant.contact_log
        per = round(T / e.timestep)
        since = np.round(log[:, 0] / e.timestep).astype(int) % per
        calm = since[1:] > round(5e-3 / e.timestep)
        window = max(1, round(5e-3 / e.timestep))
        mean, fast, jump, flips = [], [], [], []
        for col in (1, 2, 3):
            n = log[:, col]
            smooth = np.convolve(n, np.ones(window) / window, mode="same")
            mean.append(f"{n.mean():.2f}")
            fast.append(f"{np.sqrt(np.mean((n - smooth)[window:-window] ** 2)) * 1e3:.1f}")
            d = np.diff(n)
            jump.append(f"{np.max(np.abs(d[calm])) * 1e3:.2f}")
            f = np.sum((np.sign(d[1:]) != np.sign(d[:-1])) & calm[1:] & calm[:-1])
            flips.append(f"{f / 20:.2f}")
        print(
            f"| {name} | {' / '.join(mean)} | {' / '.join(fast)} | {' / '.join(jump)} | "
            f"{' / '.join(flips)} | {np.max(np.abs(log[:, 6])):.1e} | "
            f"{np.max(np.abs(log[:, 7])):.1e} | {np.max(log[:, 4:6] / log[:, 1:3]):.2f} |"
        )


def perturbed_plant(engine: EngineSettings) -> MujocoPlant:
    """+20 % mass and inertias, the right wheel 20 % smaller, 0.3 kg 10 cm to the left."""
    p = COUPLED
    heavy = p.replace(m=1.2 * p.m, JT=1.2 * p.JT, J=1.2 * p.J)
    return MujocoPlant(
        heavy,
        T,
        wheel_radii=(p.r, 0.8 * p.r),
        payload_mass=0.3,
        payload_offset=(0.0, 0.1, 0.0),
        engine=engine,
    )


def closed_loop(engine: EngineSettings) -> None:
    trajectories = {
        "S-curve": (dd.trajectory.paper_s_curve(), None),
        "figure eight": (dd.trajectory.figure_eight(), None),
        "circle r = 1 m, 0.5 rad/s, last 30 s of 60": (
            dd.trajectory.circle(1.0, 0.5, duration=60.0),
            30.0,
        ),
    }
    print("| trajectory | N | exact | exact, offset-free | perturbed, offset-free |", end="")
    print(" perturbed | u range (exact) |")
    print("|---|---|---|---|---|---|---|")
    for name, (traj, last) in trajectories.items():
        for n in (5, 20):
            cells, u_range = [], ""
            for offset_free, perturbed in (
                (False, False),
                (True, False),
                (True, True),
                (False, True),
            ):
                cfg = dd.MpcConfig(model="exact", N=n, offset_free=offset_free)
                plant = (
                    perturbed_plant(engine) if perturbed else MujocoPlant(COUPLED, T, engine=engine)
                )
                r = dd.simulate(COUPLED, cfg, traj, plant=plant)
                e = r.position_error if last is None else r.position_error[r.t >= last - 1e-9]
                rms = float(np.sqrt(np.mean(e**2)))
                cell = f"{rms * 1e3:.3f}" if rms < 0.1 else f"{rms * 1e3:.0f}"
                if not perturbed:
                    ours = dd.simulate(COUPLED, cfg, traj, plant=dd.Plant(COUPLED, T))
                    e = ours.position_error
                    e = e if last is None else e[ours.t >= last - 1e-9]
                    cell += f" ({float(np.sqrt(np.mean(e**2))) * 1e3:.3f})"
                if r.fallback_steps:
                    cell += f", {r.fallback_steps} fallbacks"
                cells.append(cell)
                if not offset_free and not perturbed:
                    u_range = f"[{r.u_min:.3f}, {r.u_max:.3f}]"
            print(f"| {name} | {n} | {' | '.join(cells)} | {u_range} |", flush=True)


def perturbations(engine: EngineSettings) -> None:
    """Each of the perturbed robot's changes alone, on the circle with offset-free."""
    p = COUPLED
    circle = dd.trajectory.circle(1.0, 0.5, duration=60.0)
    robots = {
        "+20 % m, JT, J": MujocoPlant(
            p.replace(m=1.2 * p.m, JT=1.2 * p.JT, J=1.2 * p.J), T, engine=engine
        ),
        "right wheel 20 % smaller": MujocoPlant(p, T, wheel_radii=(p.r, 0.8 * p.r), engine=engine),
        "0.3 kg 10 cm to the left": MujocoPlant(
            p, T, payload_mass=0.3, payload_offset=(0.0, 0.1, 0.0), engine=engine
        ),
    }
    print("| circle, offset-free, N = 5 | RMS last 30 s [mm] |")
    print("|---|---|")
    for name, plant in robots.items():
        r = dd.simulate(p, dd.MpcConfig(model="exact", offset_free=True), circle, plant=plant)
        e = r.position_error[r.t >= 30.0 - 1e-9]
        print(f"| {name} | {float(np.sqrt(np.mean(e**2))) * 1e3:.3f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument(
        "part", nargs="?", choices=("open-loop", "contacts", "closed-loop", "perturbations")
    )
    ap.add_argument("--timestep", type=float, default=EngineSettings().timestep)
    args = ap.parse_args()
    engine = EngineSettings(timestep=args.timestep, timeconst=2 * args.timestep)
    start = time.perf_counter()
    for part, run in (
        ("open-loop", open_loop),
        ("contacts", contacts),
        ("closed-loop", lambda: closed_loop(engine)),
        ("perturbations", lambda: perturbations(engine)),
    ):
        if args.part in (None, part):
            print(f"\n## {part}\n")
            run()
    print(f"\n({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
