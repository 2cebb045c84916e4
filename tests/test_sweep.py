"""dd.sweep: one table whatever the backend, rows equal to direct simulate calls, no result lost
when a worker dies, clear errors for bad specs."""

import math
import os
import signal
import sys

import numpy as np
import pandas as pd
import pytest

import ddmpc_rs as dd
from ddmpc_rs import sweep_backends
from ddmpc_rs.sweep import METRICS, TIMING_COLUMNS, TrajectorySpec, plan_sweep

P, C = dd.RobotParams(), dd.MpcConfig()
NAMES = list(P.QUANTITIES)
NOISE = dd.MeasurementNoise(position=0.005, angle=0.005, relative_speed=0.01)
TRAJS = ["paper", TrajectorySpec("circle", radius=1.0, angular_rate=1.0)]
# 2 trajectories x 4 grid points x 5 samples = 40 short runs
SWEEP_ARGS = {
    "samples": 5,
    "perturb": 0.2,
    "seed": 7,
    "grid": {"N": [5, 8], "max_current": [None, 4.0]},
    "t_end": 1.5,
    "noise": NOISE,
}
N_RUNS = 40


def stable(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=list(TIMING_COLUMNS))


def assert_same_table(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(stable(a), stable(b), check_exact=True)


@pytest.fixture(scope="module")
def reference() -> pd.DataFrame:
    return dd.sweep(P, C, TRAJS, workers=1, **SWEEP_ARGS)


@pytest.fixture(scope="module")
def client():  # a distributed.Client
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        yield c


def test_table_has_one_row_a_run_with_inputs_and_metrics(reference: pd.DataFrame) -> None:
    t = reference
    assert len(t) == N_RUNS and t["run"].tolist() == list(range(N_RUNS))
    for col in ["sample", "trajectory", *NAMES, "N", "max_current", "Qy_0", "Qy_2", *METRICS]:
        assert col in t.columns, col
    assert sorted(t["trajectory"].unique()) == ["circle(angular_rate=1.0, radius=1.0)", "paper"]
    assert t.groupby(["trajectory", "N"]).size().tolist() == [10, 10, 10, 10]
    assert sorted(t["max_current"].fillna(-1).unique()) == [-1.0, 4.0]
    # every parameter within +-20 % of nominal, and not all at nominal
    factors = t[NAMES].to_numpy() / np.array([P.to_dict()[k] for k in NAMES])
    assert factors.min() >= 0.8 and factors.max() <= 1.2
    assert np.all(np.abs(factors - 1).max(axis=0) > 0.05)
    # one robot per sample, the same for every trajectory and grid point
    per_sample = t.groupby("sample")[NAMES].nunique()
    assert (per_sample == 1).all().all()
    assert t.drop_duplicates("sample")[NAMES].drop_duplicates().shape[0] == 5
    assert t["noise_seed"].nunique() == 5
    m = t[list(METRICS)].to_numpy(dtype=float)
    assert np.all(np.isfinite(m))
    assert np.all(t["max_solve_time_us"] >= t["median_solve_time_us"])
    assert np.all(t["median_solve_time_us"] > 0)
    assert np.all(t["peak_current_between_samples_a"] >= t["peak_current_a"] - 1e-12)
    assert np.all(t["steps"] == 16)


def _config_of(row: pd.Series) -> dd.MpcConfig:
    fields = {}
    for k, v in C.to_dict().items():
        if isinstance(v, tuple):
            fields[k] = tuple(row[f"{k}_{i}"] for i in range(len(v)))
        else:
            x = row[k]
            fields[k] = None if x is None or (isinstance(x, float) and math.isnan(x)) else x
    fields["N"] = int(fields["N"])
    return dd.MpcConfig(**fields)


@pytest.mark.parametrize("run", [0, 13, 39])
def test_a_row_reproduces_exactly_with_a_direct_simulate(reference: pd.DataFrame, run: int) -> None:
    row = reference.iloc[run]
    plant = dd.RobotParams(**{k: float(row[k]) for k in NAMES})
    traj = (
        dd.trajectory.paper_s_curve()
        if row["trajectory"] == "paper"
        else dd.trajectory.circle(radius=1.0, angular_rate=1.0)
    )
    noise = dd.MeasurementNoise(
        position=row["noise_position"],
        angle=row["noise_angle"],
        relative_speed=row["noise_relative_speed"],
        relative_current=row["noise_relative_current"],
        seed=int(row["noise_seed"]),
    )
    res = dd.simulate(P, _config_of(row), traj, 1.5, plant_params=plant, noise=noise)
    assert res.rms_position_error == row["rms_position_error_m"]
    assert res.max_position_error == row["max_position_error_m"]
    assert res.peak_current == row["peak_current_a"]
    assert res.peak_current_between_samples == row["peak_current_between_samples_a"]
    assert res.u_min == row["applied_u_min"] and res.u_max == row["applied_u_max"]
    assert res.fallback_steps == row["fallback_steps"] and len(res) == row["steps"]


def test_samples_follow_the_documented_seed_sequence(reference: pd.DataFrame) -> None:
    # sample s: the s-th child of SeedSequence(seed) draws U(-1, 1) per parameter, then the seed
    children = np.random.SeedSequence(7).spawn(5)
    nominal = np.array([P.to_dict()[k] for k in NAMES])
    for s, child in enumerate(children):
        rng = np.random.default_rng(child)
        plant = nominal * (1 + 0.2 * rng.uniform(-1, 1, len(NAMES)))
        row = reference[reference["sample"] == s].iloc[0]
        np.testing.assert_array_equal(row[NAMES].to_numpy(dtype=float), plant)
        assert row["noise_seed"] == rng.integers(0, 2**63)


def test_per_parameter_perturbation_leaves_the_others_nominal() -> None:
    t = dd.sweep(P, C, "paper", samples=6, perturb={"m": 0.3, "JT": 0.1}, seed=1, t_end=0.5)
    for k in NAMES:
        if k in ("m", "JT"):
            assert t[k].nunique() == 6
        else:
            assert (t[k] == P.to_dict()[k]).all(), k
    assert np.all(np.abs(t["m"] / P.m - 1) <= 0.3) and np.all(np.abs(t["JT"] / P.JT - 1) <= 0.1)
    assert np.abs(t["m"] / P.m - 1).max() > 0.1


def test_the_controller_gets_the_perturbed_robot_only_when_asked() -> None:
    kw = {"samples": 3, "perturb": 0.2, "seed": 2, "t_end": 1.0}
    plant_only = dd.sweep(P, C, "paper", **kw)
    both = dd.sweep(P, C, "paper", perturbed="both", **kw)
    pd.testing.assert_frame_equal(plant_only[NAMES], both[NAMES], check_exact=True)
    row = both.iloc[1]
    robot = dd.RobotParams(**{k: float(row[k]) for k in NAMES})
    res = dd.simulate(robot, C, dd.trajectory.paper_s_curve(), 1.0)
    assert res.rms_position_error == row["rms_position_error_m"]
    assert not np.array_equal(plant_only["rms_position_error_m"], both["rms_position_error_m"])


def test_same_seed_same_table_whatever_the_threads_and_chunks(reference: pd.DataFrame) -> None:
    assert_same_table(dd.sweep(P, C, TRAJS, workers=2, **SWEEP_ARGS), reference)
    assert_same_table(dd.sweep(P, C, TRAJS, workers=2, chunk_size=1, **SWEEP_ARGS), reference)
    assert_same_table(dd.sweep(P, C, TRAJS, workers=3, chunk_size=7, **SWEEP_ARGS), reference)
    other = dd.sweep(P, C, TRAJS, workers=2, **{**SWEEP_ARGS, "seed": 8})
    assert not np.array_equal(other["m"], reference["m"])


def test_processes_give_the_same_table(reference: pd.DataFrame) -> None:
    assert_same_table(
        dd.sweep(P, C, TRAJS, backend="processes", workers=2, **SWEEP_ARGS), reference
    )


def test_dask_local_cluster_gives_the_same_table(reference: pd.DataFrame, client) -> None:
    pids = set(client.run(os.getpid).values())
    assert len(pids) == 2 and os.getpid() not in pids  # real worker processes
    assert_same_table(dd.sweep(P, C, TRAJS, backend="dask", client=client, **SWEEP_ARGS), reference)
    address = client.scheduler.address
    assert_same_table(
        dd.sweep(P, C, TRAJS, backend="dask", client=address, **SWEEP_ARGS), reference
    )


# Slower runs (finer plant sub-steps), so that the sweep is still going when a worker dies.
SLOW = {**SWEEP_ARGS, "grid": {"N": [5, 8]}, "plant_substep": 1e-5}


@pytest.fixture(scope="module")
def slow_reference() -> pd.DataFrame:
    return dd.sweep(P, C, TRAJS, **SLOW)


def _consume_killing_one_worker(rows, kill) -> pd.DataFrame:
    got = [next(rows)]
    kill()
    got += list(rows)
    return pd.DataFrame(sorted(got, key=lambda r: r["run"]))


def _killed_dask_sweep(distributed, allowed_failures: int) -> pd.DataFrame:
    import dask

    with (
        dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}),
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        victim = next(iter(c.run(os.getpid).values()))
        plan = plan_sweep(P, C, TRAJS, backend="dask", **SLOW)
        rows = plan.iter(client=c, chunk_size=1)
        table = _consume_killing_one_worker(rows, lambda: os.kill(victim, signal.SIGKILL))
        assert victim not in c.run(os.getpid).values()  # the nanny started a new worker
    return table


def test_a_dask_worker_killed_mid_sweep_loses_no_result(slow_reference: pd.DataFrame) -> None:
    distributed = pytest.importorskip("distributed")
    assert_same_table(_killed_dask_sweep(distributed, 3), slow_reference)
    # the kill did take a running task down: with no second chance the sweep fails
    with pytest.raises(distributed.KilledWorker):
        _killed_dask_sweep(distributed, 0)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the process tree")
def test_a_worker_process_killed_mid_sweep_loses_no_result(
    slow_reference: pd.DataFrame, monkeypatch: pytest.MonkeyPatch
) -> None:
    psutil = pytest.importorskip("psutil")

    def kill_a_worker() -> None:
        # the pool's workers are the fork server's children (Dask's are spawned directly)
        servers = [
            p for p in psutil.Process().children() if any("forkserver" in a for a in p.cmdline())
        ]
        workers = [w for server in servers for w in server.children()]
        assert workers, "no worker process found"
        workers[0].send_signal(signal.SIGKILL)

    plan = plan_sweep(P, C, TRAJS, backend="processes", **SLOW)
    table = _consume_killing_one_worker(plan.iter(workers=2, chunk_size=1), kill_a_worker)
    assert_same_table(table, slow_reference)
    # the kill did break the pool mid-sweep: without a restart the sweep fails
    monkeypatch.setattr(sweep_backends, "MAX_POOL_RESTARTS", 0)
    with pytest.raises(
        dd.DdmpcError, match="worker processes died and the pool was restarted 0 times"
    ):
        _consume_killing_one_worker(plan.iter(workers=2, chunk_size=1), kill_a_worker)


def test_a_native_trajectory_runs_on_threads_and_is_refused_by_processes() -> None:
    circle = dd.trajectory.circle(radius=1.0, angular_rate=1.0)
    kw = {"samples": 2, "perturb": 0.1, "seed": 0, "t_end": 1.0}
    native = dd.sweep(P, C, circle, **kw)
    by_name = dd.sweep(P, C, TrajectorySpec("circle", radius=1.0, angular_rate=1.0), **kw)
    assert (native["trajectory"] == "circle").all()
    assert_same_table(native.drop(columns="trajectory"), by_name.drop(columns="trajectory"))
    with pytest.raises(dd.InvalidValueError, match="native Trajectory cannot be sent"):
        dd.sweep(P, C, circle, backend="processes", **kw)
    # the paper S has no arguments, so it travels by name
    paper = dd.sweep(P, C, dd.trajectory.paper_s_curve(), backend="processes", workers=1, **kw)
    assert (paper["trajectory"] == "paper").all()


def test_waypoint_trajectories_travel_to_processes() -> None:
    t = np.linspace(0, 4, 9)
    spec = TrajectorySpec("waypoints", t=t, x=np.cos(t), y=np.sin(t))
    kw = {"samples": 2, "perturb": 0.1, "seed": 0, "t_end": 2.0}
    a = dd.sweep(P, C, spec, **kw)
    b = dd.sweep(P, C, spec, backend="processes", workers=1, **kw)
    assert_same_table(a, b)
    assert a["trajectory"].iloc[0] == "waypoints(t=<9 values>, x=<9 values>, y=<9 values>)"


def test_progress_bar_on_stderr(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.setattr(sweep_backends, "PROGRESS_AFTER_S", 0.0)
    dd.sweep(P, C, "paper", samples=4, perturb=0.1, seed=0, t_end=0.5, progress=True)
    err = capsys.readouterr().err
    assert "4/4 runs" in err and "ran 4 runs in" in err
    dd.sweep(P, C, "paper", samples=4, perturb=0.1, seed=0, t_end=0.5, progress=False)
    assert capsys.readouterr().err == ""


BAD = [
    ({"perturb": {"mass": 0.1}}, "invalid `perturb` = 'mass': unknown RobotParams field"),
    ({"grid": {"horizon": [5]}}, "invalid `grid` = 'horizon': unknown MpcConfig field"),
    ({"grid": {"N": 5}}, r"invalid `grid\['N'\]` = 5: expected a list of values"),
    ({"grid": {"N": []}}, r"invalid `grid\['N'\]` = \[\]: needs at least one value"),
    ({"grid": {"N": [5, 0]}}, "invalid `N` = 0"),
    ({"perturb": -0.1}, "invalid `perturb` = -0.1: must be >= 0"),
    ({"perturb": {"m": -0.1}}, r"invalid `perturb\['m'\]` = -0.1: must be >= 0"),
    ({"perturb": 1.0}, "invalid `perturb` = 1.0: must be < 1"),
    ({"perturb": float("nan")}, "invalid `perturb` = nan: must be >= 0"),
    ({"samples": 0}, "invalid `samples` = 0: must be >= 1"),
    ({"samples": 2.5}, "invalid `samples` = 2.5: expected an integer"),
    ({"seed": -1}, "invalid `seed` = -1: must be >= 0"),
    ({"backend": "gpu"}, "invalid `backend` = 'gpu': must be one of 'threads', 'processes'"),
    ({"workers": 0}, "invalid `workers` = 0: must be >= 1"),
    ({"client": "tcp://127.0.0.1:1"}, "invalid `client` = 'tcp://127.0.0.1:1': needs backend"),
    ({"perturbed": "model"}, "invalid `perturbed` = 'model'"),
    ({"trajectory": "spiral"}, "invalid `trajectory` = 'spiral': unknown trajectory"),
    ({"trajectory": []}, "invalid `trajectory` = \\[\\]: needs at least one"),
    ({"trajectory": 3}, "invalid `trajectory` = 3: expected a Trajectory"),
    ({"noise": 0.01}, "invalid `noise` = 0.01: expected a MeasurementNoise"),
    ({"t_end": "1"}, "invalid `t_end` = '1': expected a number"),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_specs_get_clear_errors(change: dict, message: str) -> None:
    kw = {"samples": 2, "perturb": 0.1, "seed": 0, "trajectory": "paper", **change}
    traj = kw.pop("trajectory")
    with pytest.raises(dd.InvalidValueError, match=message):
        dd.sweep(P, C, traj, **kw)


def test_bad_trajectory_arguments_fail_before_any_run() -> None:
    with pytest.raises(dd.InvalidValueError, match="invalid `radius` = -1"):
        plan_sweep(P, C, TrajectorySpec("circle", radius=-1), samples=1, perturb=0.1, seed=0)
    with pytest.raises(dd.InvalidValueError, match="unexpected keyword argument 'size'"):
        plan_sweep(P, C, TrajectorySpec("circle", size=2.0), samples=1, perturb=0.1, seed=0)


def test_a_failing_run_names_itself() -> None:
    short = TrajectorySpec("circle", duration=0.5)
    with pytest.raises(dd.InvalidValueError, match=r"run \d+: invalid `t_end` = 2: beyond"):
        dd.sweep(P, C, short, samples=3, perturb=0.1, seed=0, t_end=2.0, workers=1)
