"""The driver emulator's bag: the true contact force and each period's command latency (rosbags).

/tissue/contact_wrench (WrenchStamped, force.z = Fe, each period's stamp) and
/d2m2/command_latency (sensor_msgs/TimeReference: header.stamp = the state's stamp, time_ref =
that stamp plus the latency of its command, source = "wrench_command"; only periods whose command
arrived), and the final statistics as one /diagnostics message.
"""
from __future__ import annotations

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from kb_common import cdr, topics
from kb_common.latency import CommandLatency, describe
from kb_common.stamps import NS

LATENCY_TOPIC = "/d2m2/command_latency"
TIME_REFERENCE = "sensor_msgs/msg/TimeReference"


def _time(store, ns: int):
    return store.types["builtin_interfaces/msg/Time"](sec=ns // NS, nanosec=ns % NS)


def write_bag(path: str, trace, latency: CommandLatency, summary: dict, frame_id: str):
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        force = writer.add_connection(topics.CONTACT_WRENCH, topics.WRENCH, typestore=store)
        lat = writer.add_connection(LATENCY_TOPIC, TIME_REFERENCE, typestore=store)
        diag = writer.add_connection(topics.DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", typestore=store)
        for ns, f_e in trace:
            writer.write(force, ns, cdr.wrench(ns, frame_id, (0.0, 0.0, f_e)))
        for ns, delay in latency.answered:
            msg = T[TIME_REFERENCE](header=T["std_msgs/msg/Header"](stamp=_time(store, ns), frame_id=frame_id),
                                    time_ref=_time(store, ns + delay), source="wrench_command")
            writer.write(lat, ns, store.serialize_cdr(msg, TIME_REFERENCE))
        values = [T["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v)) for k, v in summary.items()]
        status = T["diagnostic_msgs/msg/DiagnosticStatus"](level=0, name="d2m2_plant", message=describe(summary),
                                                            hardware_id="driver_emulator", values=values)
        end = trace[-1][0] if trace else 0
        array = T["diagnostic_msgs/msg/DiagnosticArray"](
            header=T["std_msgs/msg/Header"](stamp=_time(store, end), frame_id=""), status=[status])
        writer.write(diag, end, store.serialize_cdr(array, "diagnostic_msgs/msg/DiagnosticArray"))
