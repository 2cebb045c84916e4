"""The wall-clock figures of hostile inputs (huge sizes, Ctrl-C, long ranges), which tests do not
assert:

    python benches/hostile_inputs.py

- the time from SIGINT to ``KeyboardInterrupt`` in a 10⁵-step ``dd.simulate`` (fresh
  processes, one signal each; the target is 0.2 s);
- the cost of ``Trajectory.append`` at 1 000 and at 20 000 waypoints while a controller
  follows the path (the target: within twice);
- how long a sweep waits for a Dask scheduler that does not answer (``connect_timeout``).
"""

import contextlib
import json
import math
import signal
import statistics
import subprocess
import sys
import time

import ddmpc_rs as dd

CHILD = """
import json, math, sys, time
import ddmpc_rs as dd
print("go", flush=True)
try:
    dd.simulate(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.circle(duration=math.inf),
                t_end=1e4)
except KeyboardInterrupt:
    print(json.dumps(time.monotonic()), flush=True)
"""


def sigint_latency_s() -> float:
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "go"
    time.sleep(1.0)
    sent = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    return float(json.loads(out.strip().splitlines()[-1])) - sent


def append_cost_us(points: int, batch: int = 1000) -> float:
    """Median cost of one append once the path has ``points`` waypoints, a controller holding
    a copy (handed over every 50 appends, as a streaming planner would)."""
    w = dd.trajectory.waypoints([0.0, 0.1], [0.0, 0.05], [0.0, 0.0])
    ctrl = dd.Controller(dd.RobotParams(), dd.MpcConfig(), w)
    i = 2
    while i < points:
        w.append(0.1 * i, 0.05 * i, 0.2 * math.sin(0.01 * i))
        if i % 50 == 0:
            ctrl.set_trajectory(w, 0)
        i += 1
    costs = []
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(batch):
            w.append(0.1 * i, 0.05 * i, 0.2 * math.sin(0.01 * i))
            i += 1
        costs.append((time.perf_counter() - start) / batch * 1e6)
        ctrl.set_trajectory(w, 0)
    return statistics.median(costs)


def dask_timeout_s(timeout: float) -> float:
    start = time.monotonic()
    with contextlib.suppress(dd.DdmpcError):
        dd.sweep(
            dd.RobotParams(),
            dd.MpcConfig(),
            "paper",
            samples=1,
            perturb=0.0,
            seed=0,
            backend="dask",
            client="tcp://127.0.0.1:1",
            connect_timeout=timeout,
        )
    return time.monotonic() - start


def main() -> None:
    lat = [sigint_latency_s() for _ in range(5)]
    print(
        f"SIGINT -> KeyboardInterrupt: median {statistics.median(lat) * 1e3:.0f} ms, "
        f"max {max(lat) * 1e3:.0f} ms over {len(lat)} runs"
    )
    small, large = append_cost_us(1_000), append_cost_us(20_000)
    print(
        f"append: {small:.2f} us at 1 000 points, {large:.2f} us at 20 000 "
        f"(ratio {large / small:.2f})"
    )
    print(f"dead Dask scheduler, connect_timeout=5: fails after {dask_timeout_s(5.0):.1f} s")


if __name__ == "__main__":
    main()
