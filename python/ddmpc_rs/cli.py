"""``ddmpc simulate``: the paper scenario (or another trajectory), its figures and its data."""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import _core, identify_cli, sweep_cli, trajectory
from ._cli_options import Parser, add_config_options, config_from_args, quiet_broken_pipe
from ._toml import load_table
from .params import RobotParams
from .plotting import FORMATS
from .simulation import SimulationResult, simulate
from .trajectory import Trajectory

TRAJECTORIES: dict[str, Callable[[], Trajectory]] = {
    "paper": trajectory.paper_s_curve,
    "circle": trajectory.circle,
    "figure-eight": trajectory.figure_eight,
    "lemniscate": trajectory.lemniscate,
}

#: Runs expected to take longer than this show progress on stderr [s].
PROGRESS_AFTER_S = 1.0


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="ddmpc", description="Model predictive control of a differential-drive robot.")
    p.add_argument("--version", action="version", version=f"ddmpc {_core.__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser(
        "simulate",
        help="run the closed loop, write figures 6-9 and the tracking error, and the run (CSV)",
        description="Runs the controller on the simulated robot (the paper scenario by "
        "default), writes the paper's figures 6-9 and a tracking-error figure (PNG unless "
        "--format says otherwise) and the run as CSV into --out, and prints the metrics. "
        "The circle runs on to the first sample past the end of its lap, so the lap closes.",
    )
    s.add_argument(
        "--out",
        type=Path,
        default=Path("ddmpc-out"),
        help="output directory (default: ./ddmpc-out)",
    )
    s.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    s.add_argument(
        "--trajectory",
        choices=sorted(TRAJECTORIES),
        default="paper",
        help="reference trajectory with its default shape (default: paper)",
    )
    s.add_argument(
        "--t-end",
        type=float,
        default=None,
        help="end time [s] (default: the trajectory's duration)",
    )
    add_config_options(s)
    s.add_argument(
        "--params",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="robot parameters (paper symbols as keys); others keep defaults",
    )
    s.add_argument(
        "--plant-params",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="the simulated robot's parameters where they differ from the controller's "
        "model (--params); others keep the model's",
    )
    s.add_argument(
        "--initial-offset",
        type=_offset,
        default=(0.0, 0.0, 0.0),
        metavar="DX,DY,DALPHA",
        help="start this far from the reference's initial pose [m, m, rad] (default: 0,0,0)",
    )
    s.add_argument("--no-figures", action="store_true", help="write the CSV only")
    s.add_argument(
        "--format",
        dest="formats",
        action="append",
        choices=FORMATS,
        default=None,
        help="figure format; repeat for several (default: png)",
    )
    s.add_argument("--dpi", type=float, default=110.0, help="resolution of PNG figures")
    s.add_argument(
        "--animate",
        nargs="?",
        const="animation.gif",
        default=None,
        metavar="FILE",
        help="also write an animation of the robot: a .gif (default animation.gif in --out) "
        "or a .mp4 (needs ffmpeg)",
    )
    s.add_argument(
        "--rosbag",
        type=Path,
        default=None,
        metavar="PATH",
        help="also write the run as a rosbag2 (a new directory; a bare name goes into --out), "
        "which Foxglove and RViz open and `ddmpc identify` reads (needs rosbags)",
    )
    s.add_argument(
        "--rosbag-storage",
        choices=("mcap", "sqlite3"),
        default="mcap",
        help="storage of --rosbag (default: mcap)",
    )
    sweep_cli.add_parser(sub)
    identify_cli.add_parser(sub)
    return p


def _offset(text: str) -> tuple[float, float, float]:
    vals = tuple(float(v) for v in text.split(","))
    if len(vals) != 3:
        raise argparse.ArgumentTypeError("expected 3 comma-separated numbers")
    return vals[0], vals[1], vals[2]


_offset.__name__ = "DX,DY,DALPHA"


def check_out_dir(out: Path) -> None:
    """Creates ``out`` and checks that files can be written there, once the arguments are
    checked and before the run: an unwritable ``--out`` fails in a second, not after the
    whole run. Raises ``OSError``."""
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=out):
        pass


class _Progress:
    """Past :data:`PROGRESS_AFTER_S` reports the elapsed time on stderr from a thread of its
    own (one updating line on a terminal, a line every 10 s in a log), while the main thread
    runs the simulation and so receives Ctrl-C."""

    def __init__(self, steps: int) -> None:
        self.steps = steps
        self.done = threading.Event()
        self.start = time.monotonic()
        self.shown = False
        self.thread = threading.Thread(target=self._report, daemon=True)

    def __enter__(self) -> _Progress:
        self.thread.start()
        return self

    def _report(self) -> None:
        tty = sys.stderr.isatty()
        wait = PROGRESS_AFTER_S
        while not self.done.wait(wait):
            elapsed = time.monotonic() - self.start
            end = "" if tty else "\n"
            msg = f"\rsimulating {self.steps} steps ... {elapsed:.0f} s"
            print(msg, end=end, file=sys.stderr, flush=True)
            self.shown = True
            wait = 1.0 if tty else 10.0

    def __exit__(self, *exc: object) -> None:
        self.done.set()
        self.thread.join()
        if self.shown:
            lead = "\r" if sys.stderr.isatty() else ""
            took = time.monotonic() - self.start
            print(f"{lead}simulated {self.steps} steps in {took:.1f} s", file=sys.stderr)


def _run(args: argparse.Namespace, out: Path) -> SimulationResult:
    params = RobotParams.from_toml(args.params) if args.params else RobotParams()
    plant = None
    if args.plant_params:
        table = load_table(args.plant_params, "robot")
        plant = RobotParams.from_mapping(
            {**params.to_dict(), **table}, source=str(args.plant_params)
        )
    config = config_from_args(args)
    if args.trajectory == "circle" and args.t_end is not None:
        traj = trajectory.circle(duration=args.t_end)  # a circle can run for any time
    else:
        traj = TRAJECTORIES[args.trajectory]()
        if args.trajectory == "circle":
            # Run on to the first sample at or past the lap's end, so the lap closes.
            lap = math.ceil(traj.duration / config.T - 1e-9) * config.T
            traj = trajectory.circle(duration=lap)
    t_end = args.t_end if args.t_end is not None else traj.duration
    # only for the progress line: simulate itself refuses a t_end that is not a number of
    # samples it can hold
    steps = math.floor(t_end / config.T + 1e-9) + 1 if math.isfinite(t_end) else 0
    # the arguments are good: now `out`, so that a bad one fails before the run
    check_out_dir(out)
    if args.animate is not None:
        from .plotting import check_animation_path

        check_animation_path(_in_out(Path(args.animate), out))  # no ffmpeg: fails here
    bag = _bag_path(args, out)
    if bag is not None:
        if bag.exists():
            raise FileExistsError(f"--rosbag {str(bag)!r} exists; a bag is written to a new path")
        from .rosbag import _rosbags

        _rosbags()  # fails here, before the run, without rosbags
    with _Progress(steps):
        return simulate(
            params,
            config,
            traj,
            t_end,
            plant_params=plant,
            initial_offset=args.initial_offset,
        )


def _in_out(path: Path, out: Path) -> Path:
    """A bare file name goes into ``out``."""
    return path if path.parent != Path() else out / path


def _bag_path(args: argparse.Namespace, out: Path) -> Path | None:
    return None if args.rosbag is None else _in_out(args.rosbag, out)


def _print_metrics(m: dict[str, Any], files: Sequence[Path]) -> None:
    print(
        f"steps                          {m['steps']} (T = {m['T']} s, "
        f"N = {m['N']}, model {m['model']})"
    )
    if m["offset_free"] or m["measured"] != "full":
        est = f"offset-free {m['offset_free']}, measured {m['measured']}"
        print(f"estimator                      {est}")
    print(f"rms position error             {m['rms_position_error_m']:.4f} m")
    print(f"max position error             {m['max_position_error_m']:.4f} m")
    print(f"input range                    [{m['u_min']:.3f}, {m['u_max']:.3f}]")
    print(f"peak current at samples        {m['peak_current_a']:.3f} A")
    print(f"peak current between samples   {m['peak_current_between_samples_a']:.3f} A")
    print(f"median solve time              {m['median_solve_time_us']:.0f} us")
    print(f"fallback steps                 {m['fallback_steps']}")
    for f in files:
        print(f"wrote {f}")


def simulate_command(args: argparse.Namespace) -> int:
    out: Path = args.out
    res = _run(args, out)
    files: list[Path] = []
    if not args.no_figures:
        import matplotlib

        matplotlib.use("Agg")
        from .plotting import save_figures

        files += save_figures(res, out, dpi=args.dpi, formats=args.formats or ["png"])
    if args.animate is not None:
        from .plotting import animate

        files.append(animate(res, _in_out(Path(args.animate), out)))
    bag = _bag_path(args, out)
    if bag is not None:
        files.append(res.to_rosbag(bag, args.rosbag_storage))
    csv_path = out / "run.csv"
    res.to_csv(csv_path)
    files.append(csv_path)
    metrics = res.metrics()
    metrics["trajectory"] = args.trajectory
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    files.append(out / "metrics.json")
    if args.json:
        metrics["files"] = [str(f) for f in files]
        print(json.dumps(metrics))
    else:
        _print_metrics(metrics, files)
    return 0


def _dispatch(argv: Sequence[str] | None) -> int:
    try:
        args = _parser().parse_args(argv)
        if args.command == "sweep":
            return sweep_cli.sweep_command(args)
        if args.command == "identify":
            return identify_cli.identify_command(args)
        return simulate_command(args)
    except BrokenPipeError:
        raise
    except (_core.InvalidValueError, _core.DdmpcError, OSError, MemoryError, ImportError) as e:
        print(f"ddmpc: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ddmpc: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    """Runs ``ddmpc``. An argument error is one line and a pointer to ``--help`` on stderr,
    a user error (a bad value or file, an unwritable ``--out``, a missing optional package)
    one line; both exit with status 2. Ctrl-C is status 130, a closed stdout
    (``ddmpc simulate | head``) a quiet 141; none prints a traceback."""
    try:
        try:
            code = _dispatch(argv)
        except SystemExit as e:  # --help, --version and argument errors
            code = e.code if isinstance(e.code, int) else int(e.code is not None)
        # a closed pipe shows here, not in the interpreter's last flush
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        return quiet_broken_pipe()


if __name__ == "__main__":
    sys.exit(main())
