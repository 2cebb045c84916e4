"""``ddmpc identify``: robot parameters fitted to a log, written as a ``--params`` file."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from .identification import DEFAULT_FIT, DOCUMENTED_NOISE, identify, read_log
from .params import RobotParams
from .simulation import MeasurementNoise


def add_parser(sub: Any) -> None:
    """Adds ``identify`` to the subcommands of ``ddmpc``."""
    s = sub.add_parser(
        "identify",
        help="fit robot parameters to a log (CSV or rosbag2) and write them as a --params file",
        description="Fits the chosen robot parameters to a recorded run by least squares on "
        "the simulation error of the project's plant, prints each with its standard error and "
        "whether the data identify it, and writes every parameter to --out (TOML, what "
        "`ddmpc simulate --params` reads). LOG is a CSV with the columns t, uL, uR, iL, iR, "
        "wL, wR, x, y, alpha (iL, iR may be left out), or a rosbag2 directory, .mcap or .db3 "
        "with the topics `SimulationResult.to_rosbag` writes.",
    )
    s.add_argument("log", type=Path, metavar="LOG", help="the run: CSV or rosbag2")
    s.add_argument(
        "--fit",
        default=",".join(DEFAULT_FIT),
        metavar="P1,P2,...",
        help=f"parameters to fit, paper symbols (default: {','.join(DEFAULT_FIT)})",
    )
    s.add_argument(
        "--params",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="starting guess and the parameters not fitted (default: the defaults)",
    )
    s.add_argument(
        "--out",
        type=Path,
        default=Path("params.toml"),
        metavar="FILE.toml",
        help="where to write the fitted parameters (default: ./params.toml)",
    )
    d = DOCUMENTED_NOISE
    s.add_argument("--noise-position", type=float, default=d.position, help="std of x, y [m]")
    s.add_argument("--noise-angle", type=float, default=d.angle, help="std of alpha [rad]")
    s.add_argument(
        "--noise-speed", type=float, default=d.relative_speed, help="relative std of speeds"
    )
    s.add_argument(
        "--noise-current", type=float, default=d.relative_current, help="relative std of currents"
    )
    s.add_argument(
        "--segment",
        type=float,
        default=1.0,
        help="interval of the pose's restarts [s] (default: 1)",
    )
    s.add_argument(
        "--max-error",
        type=float,
        default=0.01,
        help="largest relative standard error of an identifiable parameter (default: 0.01)",
    )
    s.add_argument("--json", action="store_true", help="print the result as one JSON object")


def identify_command(args: argparse.Namespace) -> int:
    initial = RobotParams.from_toml(args.params) if args.params else RobotParams()
    noise = MeasurementNoise(
        position=args.noise_position,
        angle=args.noise_angle,
        relative_speed=args.noise_speed,
        relative_current=args.noise_current,
    )
    log = read_log(args.log)
    out: Path = args.out
    if out.is_dir():
        raise IsADirectoryError(f"--out {str(out)!r} is a directory; name a .toml file")
    res = identify(
        log, initial, args.fit, noise=noise, segment=args.segment, max_error=args.max_error
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    res.to_toml(out, comment=f"fitted by ddmpc identify from {args.log}")
    fitted = res.params.to_dict()
    if args.json:
        print(
            json.dumps(
                {
                    "params": fitted,
                    "fit": list(res.fit),
                    "standard_error": {
                        k: (v if math.isfinite(v) else None) for k, v in res.standard_error.items()
                    },
                    "identifiable": res.identifiable,
                    "rms_residual": res.rms_residual,
                    "samples": len(log),
                    "measured": log.measured,
                    "out": str(out),
                }
            )
        )
        return 0
    start = initial.to_dict()
    print(f"{len(log)} samples (T = {log.sample_time} s), measured {log.measured}")
    print(f"{'parameter':<10} {'initial':>12} {'fitted':>12} {'std error':>10}  identifiable")
    for n in res.fit:
        se = res.standard_error[n]
        se_text = f"{se / fitted[n]:.2%}" if math.isfinite(se) else "inf"
        print(
            f"{n:<10} {start[n]:>12.6g} {fitted[n]:>12.6g} {se_text:>10}  "
            f"{'yes' if res.identifiable[n] else 'no'}"
        )
    rms = ", ".join(f"{k} {v:.3g}" for k, v in res.rms_residual.items())
    print(f"rms residual   {rms}")
    print(f"wrote {out}")
    return 0
