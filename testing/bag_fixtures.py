"""Write small synthetic rosbag2 bags in the suite's layout, with rosbags (no rclpy).

The force error is chosen by the caller, so metrics can be checked against values computed by
hand. Fd follows the paper's eq. 26 and Fe = Fd + error(t). /diagnostics is written only when asked
(`diagnostics=`, e.g. :func:`suite_diagnostics`), as older bags and foreign bags lack it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterable

import numpy as np
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
U_SPIKE = -12.5
WALL_CLOCK_NS = 1_797_340_000_000_000_000  # a wall-clock time (2026-12) in ns

PARAMETERS = {
    "tissue_sim": {"alpha": 0.0567, "beta": 30.705, "gamma": 100.65},
    "d2m2_plant": {"control_rate": 100.0},
    "adaptive_force_controller": {"k": 3.0, "a": 0.5, "L1": 0.2, "L2": 0.2, "L3": 1.5,
                                  "theta_hat_0": [0.04, 0.5, 50.0]},
}


def default_error(t: float) -> float:
    """0.1 N before 10 s, 0.01 N after, except -0.04 N at exactly t = 15 s."""
    if abs(t - 15.0) < 1e-9:
        return -0.04
    return 0.1 if t < 10.0 - 1e-9 else 0.01


def fd_of(t: float) -> float:
    return 3 + 1.2 * np.sin(1.5 * t) + 0.5 * np.sin(t) + 0.8 * np.sin(2 * t)


def _header(ns: int):
    Header = TS.types["std_msgs/msg/Header"]
    Time = TS.types["builtin_interfaces/msg/Time"]
    return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id="world")


def _vec(x=0.0, y=0.0, z=0.0):
    return TS.types["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def _wrench(ns: int, fz: float, fx: float = 0.0):
    T = TS.types
    return T["geometry_msgs/msg/WrenchStamped"](
        header=_header(ns), wrench=T["geometry_msgs/msg/Wrench"](force=_vec(fx, 0, fz), torque=_vec()))


def _pose(ns: int, x: float, y: float, z: float):
    T = TS.types
    return T["geometry_msgs/msg/PoseStamped"](
        header=_header(ns),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))


def _accel(ns: int, az: float):
    T = TS.types
    return T["geometry_msgs/msg/AccelStamped"](
        header=_header(ns), accel=T["geometry_msgs/msg/Accel"](linear=_vec(0, 0, az), angular=_vec()))


def _f64array(values: Iterable[float]):
    T = TS.types
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return T["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array(list(values), dtype=np.float64))


def _clock(ns: int):
    T = TS.types
    return T["rosgraph_msgs/msg/Clock"](clock=T["builtin_interfaces/msg/Time"](
        sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))


def _param_event(ns: int, node: str, name: str, value: float, new: bool = False):
    T = TS.types
    prm = T["rcl_interfaces/msg/Parameter"](name=name, value=T["rcl_interfaces/msg/ParameterValue"](
        type=3, bool_value=False, integer_value=0, double_value=float(value), string_value="",
        byte_array_value=np.array([], dtype=np.uint8),
        bool_array_value=np.array([], dtype=bool), integer_array_value=np.array([], dtype=np.int64),
        double_array_value=np.array([], dtype=np.float64), string_array_value=[]))
    wall_ns = WALL_CLOCK_NS + ns  # a node's ParameterEvent carries its wall clock (no sim time)
    return T["rcl_interfaces/msg/ParameterEvent"](
        stamp=T["builtin_interfaces/msg/Time"](sec=wall_ns // 10**9, nanosec=wall_ns % 10**9), node=node,
        new_parameters=[prm] if new else [], changed_parameters=[] if new else [prm],
        deleted_parameters=[])


CONTROLLER = "adaptive_force_controller"
NODE_NAMES = ("d2m2_plant", "tissue_sim", "force_filter", "force_reference", CONTROLLER)
OK, ERROR = 0, 2


def diag_status(name: str, level: int, message: str, **values):
    T = TS.types
    return T["diagnostic_msgs/msg/DiagnosticStatus"](
        level=level, name=name, message=message, hardware_id="kb_force_control_suite",
        values=[T["diagnostic_msgs/msg/KeyValue"](key=k.replace("_", " "), value=str(v))
                for k, v in values.items()])


def diag_array(ns: int, *statuses):
    """A DiagnosticArray stamped `ns` (a node stamps it with the latest sim time it has seen)."""
    return TS.types["diagnostic_msgs/msg/DiagnosticArray"](header=_header(ns), status=list(statuses))


def safe_stop_message(t: float, reason: str) -> str:
    """The controller's status message when stopped (controller_node._status)."""
    return f"SAFE STOP since t = {t:.3f} s: {reason}"


def suite_diagnostics(duration: float, safe_stop: tuple[float, str] | None = None,
                      every_s: float = 1.0) -> list:
    """[(log_ns, DiagnosticArray)] as the suite's nodes publish them: each node's own status every
    `every_s` (one array per node), and the controller's at once when the safe stop (t, reason)
    latches, then ERROR with the same message at every later publication."""
    out = []
    stop_ns = None if safe_stop is None else int(round(safe_stop[0] * 1e9))
    if stop_ns is not None:
        out.append((stop_ns, diag_array(stop_ns, diag_status(
            CONTROLLER, ERROR, safe_stop_message(*safe_stop), mode="safe stop: retracting"))))
    step = int(round(every_s * 1e9))
    for ns in range(0, int(round(duration * 1e9)), step):
        for name in NODE_NAMES:
            if name != CONTROLLER:
                status = diag_status(name, OK, "ok", periods=ns // 10_000_000)
            elif stop_ns is not None and ns >= stop_ns:
                status = diag_status(name, ERROR, safe_stop_message(*safe_stop), mode="safe stop: holding")
            else:
                status = diag_status(name, OK, "tracking the force reference", mode="tracking")
            out.append((ns, diag_array(ns, status)))
    return sorted(out, key=lambda x: x[0])


def write_bag(path: Path, *, duration: float = 20.0, rate: float = 100.0,
              storage: str = "mcap",
              error: Callable[[float], float] = default_error,
              omit: Iterable[str] = (),
              wrong_type: dict[str, str] | None = None,
              rename: dict[str, str] | None = None,
              drop_reference: Iterable[int] = (),
              drop_control: Iterable[int] = (),
              drop_estimates: Iterable[int] = (),
              custom: bool = True,
              controller: str = "adaptive",
              parameters: dict | None = None,
              run: dict | None = None,
              diagnostics: Iterable[tuple[int, object]] | None = None) -> Path:
    """Write a bag at `path` and return it.

    omit: topics not written; wrong_type: topic -> message type written instead (std_msgs Float64);
    rename: topic -> name under which it is written; drop_reference / drop_control: sample indices
    left out of /force_reference / of the control input and estimates (missed periods; stamps
    then unmatched); drop_estimates: indices left out of the parameter estimates only; run: entries
    of kb.run replaced (e.g. a planned "duration" longer than the bag: a run stopped early);
    diagnostics: (log_ns, DiagnosticArray or raw bytes written as they are) on /diagnostics.
    """
    omit, wrong_type, rename = set(omit), dict(wrong_type or {}), dict(rename or {})
    drop_reference, drop_control = set(drop_reference), set(drop_control)
    drop_estimates = set(drop_estimates)
    n = int(round(duration * rate))
    period_ns = int(round(1e9 / rate))
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    topics = {
        "/clock": "rosgraph_msgs/msg/Clock",
        "/tissue/pose": "geometry_msgs/msg/PoseStamped",
        "/tissue/contact_wrench": "geometry_msgs/msg/WrenchStamped",
        "/force_reference": "geometry_msgs/msg/WrenchStamped",
        "/d2m2/wrench_command": "geometry_msgs/msg/WrenchStamped",
        "/adaptive_force_controller/parameter_estimates": "std_msgs/msg/Float64MultiArray",
        "/adaptive_force_controller/control_input": "geometry_msgs/msg/AccelStamped",
        "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
    }
    pending_diag = sorted(diagnostics, key=lambda x: x[0]) if diagnostics is not None else []
    if diagnostics is not None:
        topics["/diagnostics"] = "diagnostic_msgs/msg/DiagnosticArray"
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {}
        for topic, msgtype in topics.items():
            if topic in omit:
                continue
            msgtype = wrong_type.get(topic, msgtype)
            conns[topic] = writer.add_connection(rename.get(topic, topic), msgtype, typestore=TS)
        if custom:
            writer.set_custom_data("kb.parameters", yaml.safe_dump(parameters or PARAMETERS))
            writer.set_custom_data("kb.run", yaml.safe_dump(
                {"scenario": "synthetic", "controller": controller, "duration": duration,
                 "rate": rate, "seed": 1, **(run or {})}))

        def put(topic: str, ns: int, msg) -> None:
            if topic not in conns:
                return
            if topic in wrong_type:
                msg = TS.types["std_msgs/msg/Float64"](data=0.0)
                writer.write(conns[topic], ns, TS.serialize_cdr(msg, wrong_type[topic]))
                return
            if isinstance(msg, (bytes, bytearray, memoryview)):      # malformed on purpose
                writer.write(conns[topic], ns, bytes(msg))
                return
            writer.write(conns[topic], ns, TS.serialize_cdr(msg, conns[topic].msgtype))

        def put_diagnostics(until_ns: int | None) -> None:
            while pending_diag and (until_ns is None or pending_diag[0][0] <= until_ns):
                put("/diagnostics", *pending_diag.pop(0))

        th0 = np.array([0.04, 0.5, 50.0])
        th_end = np.array([-0.1, 0.8, 20.0])
        for k in range(n):
            ns = k * period_ns
            t = ns * 1e-9
            fd = float(fd_of(t))
            fe = fd + error(t)
            put("/clock", ns, _clock(ns))
            put_diagnostics(ns)
            if k == 0:
                put("/parameter_events", ns, _param_event(ns, "/tissue_sim", "alpha", 0.0567,
                                                          new=True))
            if k == n // 2:   # a live change half way, as `ros2 param set` would make
                put("/parameter_events", ns, _param_event(ns, "/adaptive_force_controller",
                                                          "k", 2.5))
            put("/tissue/pose", ns, _pose(ns, 0.1 + 0.005 * np.sin(2 * np.pi * 1.2 * t),
                                          -0.002 + 0.0015 * np.sin(2 * np.pi * 0.25 * t),
                                          0.05 + 0.005 * np.sin(2 * np.pi * 1.2 * t + 1.0)
                                          + 0.002 * np.sin(2 * np.pi * 0.25 * t)))
            put("/tissue/contact_wrench", ns, _wrench(ns, fe))
            if k not in drop_reference:
                put("/force_reference", ns, _wrench(ns, fd))
            put("/d2m2/wrench_command", ns, _wrench(ns, -fe))
            if k not in drop_control:
                frac = 1.0 - np.exp(-t / 5.0)
                u = 8.0 * np.sin(2 * np.pi * 1.2 * t) * np.exp(-t / 20) + 1.0
                if k == n // 4:
                    u = U_SPIKE  # the largest |u| of the run, known by hand
                put("/adaptive_force_controller/control_input", ns, _accel(ns, -u))
                if k not in drop_estimates:
                    put("/adaptive_force_controller/parameter_estimates", ns,
                        _f64array(th0 + (th_end - th0) * frac))
        put_diagnostics(None)
    return path
