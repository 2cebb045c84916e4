"""rosbag2 logs (sqlite3 or MCAP) with standard messages, written and read by ``rosbags``
(pure Python, no ROS installation): Foxglove and RViz open them (``docs/real-robot.md``)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import _core

if TYPE_CHECKING:
    from .identification import RunLog
    from .simulation import SimulationResult

#: The topics, by role: the robot's pose and velocity (``nav_msgs/Odometry``, point B in
#: ``odom``), the same pose as a transform (``tf2_msgs/TFMessage``), the motor shaft speeds
#: (``sensor_msgs/JointState`` of the joints ``left_motor``, ``right_motor``, rad/s), the
#: input ``[uL, uR]`` (fractions of ``U0``) and the currents ``[iL, iR]`` [A]
#: (``std_msgs/Float64MultiArray``), the reference path once (``nav_msgs/Path``) and the
#: reference pose at every sample (``geometry_msgs/PoseStamped``).
TOPICS: dict[str, str] = {
    "odometry": "/odom",
    "tf": "/tf",
    "joint_states": "/joint_states",
    "input": "/motor/input",
    "current": "/motor/current",
    "reference": "/reference/path",
    "reference_pose": "/reference/pose",
}

#: Message type of each role.
MSGTYPES: dict[str, str] = {
    "odometry": "nav_msgs/msg/Odometry",
    "tf": "tf2_msgs/msg/TFMessage",
    "joint_states": "sensor_msgs/msg/JointState",
    "input": "std_msgs/msg/Float64MultiArray",
    "current": "std_msgs/msg/Float64MultiArray",
    "reference": "nav_msgs/msg/Path",
    "reference_pose": "geometry_msgs/msg/PoseStamped",
}

#: Frames: the fixed one and the robot's (at point B, x forward).
ODOM_FRAME, BASE_FRAME = "odom", "base_link"
JOINTS = ("left_motor", "right_motor")
STORAGES = ("mcap", "sqlite3")


def _rosbags() -> Any:
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError as e:
        raise ImportError(
            "rosbag logs need rosbags: pip install 'ddmpc_rs[ros]' (or pip install rosbags)"
        ) from e
    return rosbags


def _typestore() -> Any:
    rb = _rosbags()
    return rb.typesys.get_typestore(rb.typesys.Stores.ROS2_HUMBLE)


def write_rosbag(
    result: SimulationResult,
    path: str | os.PathLike[str],
    *,
    storage: str = "mcap",
    start_time_ns: int = 0,
) -> Path:
    """Writes ``result`` as a rosbag2 directory at ``path`` (which must not exist): one message
    per sample on every topic of :data:`TOPICS` but the reference path (one message), stamped
    ``start_time_ns + t[k]`` in the header and in the bag.

    Raises
    ------
    InvalidValueError
        If ``storage`` is not one of :data:`STORAGES`.
    FileExistsError
        If ``path`` exists.
    ImportError
        If ``rosbags`` is not installed.
    """
    if storage not in STORAGES:
        raise _core.InvalidValueError(
            f"invalid `storage` = {storage!r}: expected one of {', '.join(STORAGES)}"
        )
    if isinstance(start_time_ns, bool) or not isinstance(start_time_ns, int):
        raise _core.InvalidValueError(
            f"invalid `start_time_ns` = {start_time_ns!r}: expected an int"
        )
    out = Path(path)
    if out.exists():
        raise FileExistsError(f"{os.fspath(out)!r} exists; a bag is written to a new path")
    rb = _rosbags()
    ts = _typestore()
    plugin = (
        rb.rosbag2.StoragePlugin.MCAP if storage == "mcap" else rb.rosbag2.StoragePlugin.SQLITE3
    )
    stamps = [start_time_ns + round(float(t) * 1e9) for t in result.t]
    with rb.rosbag2.Writer(out, version=9, storage_plugin=plugin) as w:
        conn = {
            role: w.add_connection(TOPICS[role], MSGTYPES[role], typestore=ts) for role in TOPICS
        }

        def put(role: str, stamp: int, msg: Any) -> None:
            w.write(conn[role], stamp, ts.serialize_cdr(msg, MSGTYPES[role]))

        ref = result.reference
        path_msg = ts.types["nav_msgs/msg/Path"](
            header=_header(ts, stamps[0], ODOM_FRAME),
            poses=[_pose_stamped(ts, s, *ref[k]) for k, s in enumerate(stamps)],
        )
        put("reference", stamps[0], path_msg)
        for k, stamp in enumerate(stamps):
            iL, iR, wL, wR, x, y, alpha = (float(v) for v in result.state[k])
            v, omega = (float(q) for q in result.velocity[k])
            put("odometry", stamp, _odometry(ts, stamp, x, y, alpha, v, omega))
            put("tf", stamp, _tf(ts, stamp, x, y, alpha))
            put("joint_states", stamp, _joint_state(ts, stamp, wL, wR))
            put("input", stamp, _array(ts, result.u[k], "uL,uR"))
            put("current", stamp, _array(ts, (iL, iR), "iL,iR"))
            put("reference_pose", stamp, _pose_stamped(ts, stamp, *ref[k]))
    return out


def _time(ts: Any, stamp: int) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9)


def _header(ts: Any, stamp: int, frame: str) -> Any:
    return ts.types["std_msgs/msg/Header"](stamp=_time(ts, stamp), frame_id=frame)


def _quaternion(ts: Any, alpha: float) -> Any:
    # a rotation by alpha about z
    return ts.types["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(alpha / 2), w=math.cos(alpha / 2)
    )


def _pose(ts: Any, x: float, y: float, alpha: float) -> Any:
    point = ts.types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)
    return ts.types["geometry_msgs/msg/Pose"](position=point, orientation=_quaternion(ts, alpha))


def _pose_stamped(ts: Any, stamp: int, x: float, y: float, alpha: float) -> Any:
    return ts.types["geometry_msgs/msg/PoseStamped"](
        header=_header(ts, stamp, ODOM_FRAME), pose=_pose(ts, x, y, float(alpha))
    )


def _odometry(ts: Any, stamp: int, x: float, y: float, alpha: float, v: float, omega: float) -> Any:
    t = ts.types
    vec = t["geometry_msgs/msg/Vector3"]
    twist = t["geometry_msgs/msg/Twist"](
        linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=omega)
    )
    return t["nav_msgs/msg/Odometry"](
        header=_header(ts, stamp, ODOM_FRAME),
        child_frame_id=BASE_FRAME,
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            pose=_pose(ts, x, y, alpha), covariance=np.zeros(36)
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def _tf(ts: Any, stamp: int, x: float, y: float, alpha: float) -> Any:
    t = ts.types
    transform = t["geometry_msgs/msg/Transform"](
        translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
        rotation=_quaternion(ts, alpha),
    )
    return t["tf2_msgs/msg/TFMessage"](
        transforms=[
            t["geometry_msgs/msg/TransformStamped"](
                header=_header(ts, stamp, ODOM_FRAME),
                child_frame_id=BASE_FRAME,
                transform=transform,
            )
        ]
    )


def _joint_state(ts: Any, stamp: int, wL: float, wR: float) -> Any:
    return ts.types["sensor_msgs/msg/JointState"](
        header=_header(ts, stamp, ""),
        name=list(JOINTS),
        position=np.zeros(0),
        velocity=np.array([wL, wR]),
        effort=np.zeros(0),
    )


def _array(ts: Any, values: Any, label: str) -> Any:
    t = ts.types
    dim = t["std_msgs/msg/MultiArrayDimension"](label=label, size=2, stride=2)
    return t["std_msgs/msg/Float64MultiArray"](
        layout=t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0),
        data=np.asarray(values, dtype=np.float64),
    )


def read_rosbag(path: str | os.PathLike[str], *, topics: Mapping[str, str] | None = None) -> RunLog:
    """The log of a bag with the topics of :data:`TOPICS` (``topics`` renames some roles).

    The input topic sets the samples (its bag timestamps; the log's ``t`` counts from the
    first of them); the odometry and the joint states
    are matched to each by their header stamp, the currents by their bag timestamp, each
    within half a sample. Without a current topic the log has no currents.

    Raises
    ------
    InvalidValueError
        If a topic is missing or a sample has no message, naming them.
    FileNotFoundError
        If there is no bag at ``path``.
    """
    from .identification import RunLog

    names = dict(TOPICS)
    for role, topic in (topics or {}).items():
        if role not in TOPICS:
            raise _core.InvalidValueError(
                f"invalid `topics` key {role!r}: expected one of {', '.join(TOPICS)}"
            )
        names[role] = topic
    rb = _rosbags()
    ts = _typestore()
    p = Path(path)
    wanted = {names[r]: r for r in ("odometry", "joint_states", "input", "current")}
    found: dict[str, list[tuple[int, Any]]] = {r: [] for r in wanted.values()}
    try:
        with rb.rosbag2.Reader(p) as reader:
            conns = [c for c in reader.connections if c.topic in wanted]
            for c in conns:
                role = wanted[c.topic]
                if c.msgtype != MSGTYPES[role]:
                    raise _core.InvalidValueError(
                        f"invalid topic {c.topic} in {os.fspath(p)!r}: type {c.msgtype}, "
                        f"expected {MSGTYPES[role]}"
                    )
            for c, stamp, raw in reader.messages(connections=conns):
                found[wanted[c.topic]].append((stamp, ts.deserialize_cdr(raw, c.msgtype)))
    except rb.rosbag2.ReaderError as e:
        raise _core.InvalidValueError(f"invalid bag {os.fspath(p)!r}: {e}") from None
    for role in ("odometry", "joint_states", "input"):
        if not found[role]:
            raise _core.InvalidValueError(
                f"invalid bag {os.fspath(p)!r}: no messages on {names[role]} "
                f"({MSGTYPES[role]}, the {role.replace('_', ' ')})"
            )
    inputs = sorted(found["input"], key=lambda m: m[0])
    t_ns = np.array([s for s, _ in inputs], dtype=np.int64)
    u = np.array([_values(m, 2, names["input"]) for _, m in inputs])
    half = int(np.median(np.diff(t_ns)) // 2) if len(t_ns) > 1 else 0

    def stamp_of(msg: Any) -> int:
        return int(msg.header.stamp.sec) * 10**9 + int(msg.header.stamp.nanosec)

    def match(role: str, stamped: list[tuple[int, Any]]) -> list[Any]:
        times = np.array([s for s, _ in stamped], dtype=np.int64)
        order = np.argsort(times, kind="stable")
        times = times[order]
        out = []
        for t in t_ns:
            j = int(np.searchsorted(times, t))
            near = [i for i in (j - 1, j) if 0 <= i < len(times)]
            best = min(near, key=lambda i: abs(int(times[i]) - int(t)), default=None)
            if best is None or abs(int(times[best]) - int(t)) > half:
                raise _core.InvalidValueError(
                    f"invalid bag {os.fspath(p)!r}: no {names[role]} message within half a "
                    f"sample of t = {t / 1e9!r} s"
                )
            out.append(stamped[int(order[best])][1])
        return out

    odom = match("odometry", [(stamp_of(m), m) for _, m in found["odometry"]])
    joints = match("joint_states", [(stamp_of(m), m) for _, m in found["joint_states"]])
    state = np.full((len(t_ns), 7), np.nan)
    for k, (o, j) in enumerate(zip(odom, joints, strict=True)):
        q = o.pose.pose.orientation
        state[k, 4:] = (o.pose.pose.position.x, o.pose.pose.position.y, 2 * math.atan2(q.z, q.w))
        state[k, 2:4] = _values_of(j.velocity, 2, names["joint_states"] + " velocity")
    if found["current"]:
        for k, m in enumerate(match("current", found["current"])):
            state[k, :2] = _values(m, 2, names["current"])
    # from the first sample: seconds since the epoch in a float keep only 0.2 µs
    return RunLog((t_ns - t_ns[0]) / 1e9, u, state)


def _values(msg: Any, n: int, topic: str) -> NDArray[np.float64]:
    return _values_of(msg.data, n, topic)


def _values_of(data: Any, n: int, topic: str) -> NDArray[np.float64]:
    a = np.asarray(data, dtype=np.float64)
    if a.shape != (n,):
        raise _core.InvalidValueError(f"invalid message on {topic}: {a.size} values, expected {n}")
    return a
