"""SimulationResult.to_rosbag read back by rosbags itself (both storages): types, counts,
stamps and values; identify from the bag equals identify from the CSV; the command line."""

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ddmpc_rs as dd
from ddmpc_rs.identification import perturbed
from ddmpc_rs.rosbag import MSGTYPES, TOPICS

rosbag2 = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")

NOMINAL = dd.RobotParams()
TRUE = perturbed(NOMINAL, 0.2, 2)
START_NS = 1_700_000_000_123_456_789
PER_SAMPLE = [r for r in TOPICS if r != "reference"]


@pytest.fixture(scope="module")
def run() -> dd.SimulationResult:
    # the circle turns through ±π, so the bag's wrapped heading meets the CSV's unwrapped one
    traj = dd.trajectory.circle(radius=1.0, angular_rate=1.0, duration=8.0)
    return dd.simulate(NOMINAL, dd.MpcConfig(), traj, plant_params=TRUE)


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def bag(
    request: pytest.FixtureRequest,
    run: dd.SimulationResult,
    tmp_path_factory: pytest.TempPathFactory,
) -> Path:
    path = tmp_path_factory.mktemp("bags") / f"run_{request.param}"
    assert run.to_rosbag(path, request.param, start_time_ns=START_NS) == path
    suffix = {"mcap": ".mcap", "sqlite3": ".db3"}[request.param]
    assert (path / "metadata.yaml").is_file() and list(path.glob(f"*{suffix}"))
    return path


def read_all(path: Path) -> dict[str, list[tuple[int, object]]]:
    store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    out: dict[str, list[tuple[int, object]]] = {}
    with rosbag2.Reader(path) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {TOPICS[r]: MSGTYPES[r] for r in TOPICS}
        for c, stamp, raw in reader.messages():
            out.setdefault(c.topic, []).append((stamp, store.deserialize_cdr(raw, c.msgtype)))
        assert reader.message_count == sum(len(v) for v in out.values())
    return out


def stamp_ns(msg: object) -> int:
    s = msg.header.stamp  # type: ignore[attr-defined]
    return int(s.sec) * 10**9 + int(s.nanosec)


def yaw(q: object) -> float:
    return 2 * math.atan2(q.z, q.w)  # type: ignore[attr-defined]


def wrapped(a: np.ndarray) -> np.ndarray:
    return np.asarray((a + math.pi) % (2 * math.pi) - math.pi)


def test_the_bag_reads_back_with_rosbags(bag: Path, run: dd.SimulationResult) -> None:
    msgs = read_all(bag)
    n = len(run)
    want_ns = [START_NS + round(k * 0.1 * 1e9) for k in range(n)]
    for role in PER_SAMPLE:
        got = msgs[TOPICS[role]]
        assert len(got) == n, role
        assert [s for s, _ in got] == want_ns, role
    assert len(msgs[TOPICS["reference"]]) == 1
    odom = [m for _, m in msgs["/odom"]]
    assert [stamp_ns(m) for m in odom] == want_ns
    assert {(m.header.frame_id, m.child_frame_id) for m in odom} == {("odom", "base_link")}
    pose = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for m in odom])
    np.testing.assert_array_equal(pose, run.state[:, 4:6])
    heading = np.array([yaw(m.pose.pose.orientation) for m in odom])
    np.testing.assert_allclose(wrapped(heading - run.state[:, 6]), 0.0, atol=1e-12)
    assert np.ptp(run.state[:, 6]) > 2 * math.pi  # the heading really wrapped
    twist = np.array([[m.twist.twist.linear.x, m.twist.twist.angular.z] for m in odom])
    np.testing.assert_array_equal(twist, run.velocity)
    tf = [m.transforms[0] for _, m in msgs["/tf"]]
    np.testing.assert_array_equal(
        np.array([[t.transform.translation.x, t.transform.translation.y] for t in tf]), pose
    )
    joints = [m for _, m in msgs["/joint_states"]]
    assert all(list(m.name) == ["left_motor", "right_motor"] for m in joints)
    np.testing.assert_array_equal(np.array([m.velocity for m in joints]), run.state[:, 2:4])
    np.testing.assert_array_equal(np.array([m.data for _, m in msgs["/motor/input"]]), run.u)
    currents = np.array([m.data for _, m in msgs["/motor/current"]])
    np.testing.assert_array_equal(currents, run.state[:, :2])
    path = msgs["/reference/path"][0][1]
    assert len(path.poses) == n and stamp_ns(path.poses[-1]) == want_ns[-1]
    ref = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses])
    np.testing.assert_array_equal(ref, run.reference[:, :2])
    ref_pose = [m for _, m in msgs["/reference/pose"]]
    ref_yaw = np.array([yaw(m.pose.orientation) for m in ref_pose])
    np.testing.assert_allclose(wrapped(ref_yaw - run.reference[:, 2]), 0.0, atol=1e-12)


def test_identify_from_the_bag_equals_identify_from_the_csv(
    bag: Path, run: dd.SimulationResult, tmp_path: Path
) -> None:
    run.to_csv(tmp_path / "run.csv")
    log = dd.read_log(bag)
    assert log.measured == "full"
    np.testing.assert_array_equal(log.state[:, :6], run.state[:, :6])
    np.testing.assert_allclose(log.t, run.t, rtol=0, atol=1e-15)
    fit = ("R", "Rz", "K", "kv", "kw")
    start = TRUE.replace(**{n: NOMINAL.to_dict()[n] for n in fit})
    a = dd.identify(bag, start, fit)
    b = dd.identify(tmp_path / "run.csv", start, fit)
    for n in fit:
        assert a.params.to_dict()[n] == pytest.approx(b.params.to_dict()[n], rel=1e-10), n
        # the finite-difference Jacobian feels the heading's last bits (quaternion)
        assert a.standard_error[n] == pytest.approx(b.standard_error[n], rel=1e-4), n
    assert a.identifiable == b.identifiable
    # and the fit is the plant's: a noise-free closed loop
    for n in fit:
        assert a.params.to_dict()[n] == pytest.approx(TRUE.to_dict()[n], rel=1e-3), n


def test_a_bag_without_currents_reads_as_such(bag: Path) -> None:
    log = dd.read_log(bag, topics={"current": "/not/recorded"})
    assert log.measured == "no_currents" and np.isnan(log.state[:, :2]).all()
    with pytest.raises(dd.InvalidValueError, match=r"no messages on /robot/odom"):
        dd.read_log(bag, topics={"odometry": "/robot/odom"})
    with pytest.raises(dd.InvalidValueError, match=r"`topics` key 'speed'"):
        dd.read_log(bag, topics={"speed": "/x"})
    with pytest.raises(dd.InvalidValueError, match=r"topic /tf .* type tf2_msgs/msg/TFMessage"):
        dd.read_log(bag, topics={"odometry": "/tf"})


def test_bad_bags_and_paths(run: dd.SimulationResult, tmp_path: Path) -> None:
    run.to_rosbag(tmp_path / "once")
    with pytest.raises(FileExistsError, match="once"):
        run.to_rosbag(tmp_path / "once")
    with pytest.raises(dd.InvalidValueError, match=r"`storage` = 'bag'"):
        run.to_rosbag(tmp_path / "other", "bag")
    with pytest.raises(FileNotFoundError):
        dd.read_log(tmp_path / "missing.mcap")
    (tmp_path / "broken.mcap").write_bytes(b"not a bag")
    with pytest.raises(dd.InvalidValueError, match=r"broken\.mcap"):
        dd.read_log(tmp_path / "broken.mcap")


def test_without_rosbags_the_error_says_what_to_install(
    run: dd.SimulationResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "rosbags", None)
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    with pytest.raises(ImportError, match=r"pip install 'ddmpc_rs\[ros\]'"):
        run.to_rosbag(tmp_path / "bag")
    assert not (tmp_path / "bag").exists()


def ddmpc(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("ddmpc")
    cmd = [exe] if exe else [sys.executable, "-m", "ddmpc_rs.cli"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_the_command_line_logs_identifies_and_runs_with_the_fit(tmp_path: Path) -> None:
    # a 30 s excitation log of a perturbed robot, with the documented noise, as CSV
    noise = dd.MeasurementNoise(0.01, 0.01, 0.02, 0.02, seed=4)
    true = perturbed(NOMINAL, 0.2, 4)
    dd.open_loop(true, dd.excitation(0.1, 30.0, 4), 0.1, noise=noise).to_csv(tmp_path / "log.csv")
    start = true.replace(**{n: NOMINAL.to_dict()[n] for n in ("R", "K", "kv", "kw")})
    (tmp_path / "start.toml").write_text(
        "".join(f"{k} = {getattr(start, k)!r}\n" for k in dd.RobotParams.QUANTITIES)
    )
    p = ddmpc(
        "identify", "log.csv", "--fit", "R,K,kv,kw", "--params", "start.toml", "--out",
        "fit.toml", cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert "301 samples (T = 0.1 s), measured full" in p.stdout and "wrote fit.toml" in p.stdout
    fitted = dd.RobotParams.from_toml(tmp_path / "fit.toml")
    want = dd.identify(tmp_path / "log.csv", start, ("R", "K", "kv", "kw"))
    assert fitted == want.params
    for n in ("R", "K", "kv", "kw"):
        assert fitted.to_dict()[n] == pytest.approx(true.to_dict()[n], rel=0.03), n

    p = ddmpc(
        "simulate", "--params", "fit.toml", "--no-figures", "--json", "--rosbag", "run_bag",
        "--rosbag-storage", "sqlite3", cwd=tmp_path,
    )  # fmt: skip
    assert p.returncode == 0, p.stderr
    bag = tmp_path / "ddmpc-out" / "run_bag"
    assert str(bag.relative_to(tmp_path)) in p.stdout and list(bag.glob("*.db3"))
    res = dd.simulate(fitted, dd.MpcConfig(), dd.trajectory.paper_s_curve())
    np.testing.assert_array_equal(dd.read_log(bag).state[:, :6], res.state[:, :6])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["identify", "log.csv", "--fit", "R,Q"], "`fit` entry 'Q': not a parameter"),
        (["identify", "nothing.csv"], "nothing.csv"),
        (["identify", "log.csv", "--noise-position", "0"], "`noise.position` = 0.0"),
        (["simulate", "--no-figures", "--rosbag", "taken"], "--rosbag 'ddmpc-out/taken' exists"),
    ],
)
def test_command_line_errors_are_one_line_and_status_2(
    tmp_path: Path, args: list[str], message: str
) -> None:
    dd.open_loop(NOMINAL, dd.excitation(0.1, 3.0, 0), 0.1).to_csv(tmp_path / "log.csv")
    (tmp_path / "ddmpc-out" / "taken").mkdir(parents=True)
    p = ddmpc(*args, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("ddmpc: error: "), p.stderr
    assert message in p.stderr and "Traceback" not in p.stderr
