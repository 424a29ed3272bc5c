"""kb_bag record / info / play (and analyze, recover by name): a ros2run-started graph recorded and
played back into kb_topic echo; a suite bag played with --clock drives a node."""
from __future__ import annotations

import math
import signal

import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from cli_calls import error, ok, parallel
from node_procs import BIN, stop, wait_for
from sim_clock import clock  # noqa: F401 - the fixture: /clock from this test, 1 ms of sim time per tick

pytestmark = pytest.mark.process

REF = "force_reference"


def fd(t: float) -> float:
    """Fd(t) of force_reference with its defaults (eq. 26)."""
    return 3.0 + 1.2 * math.sin(1.5 * t) + 0.5 * math.sin(t) + 0.8 * math.sin(2.0 * t)


def info_field(text: str, label: str) -> str:
    return next(line.split(":", 1)[1].strip() for line in text.splitlines() if line.startswith(label + ":"))


def topic_count(text: str, topic: str) -> int:
    line = next(line for line in text.splitlines() if f"Topic: {topic} " in line)
    return int(line.split("Count: ")[1].split(" ")[0])


def sqlite_bag(path):
    """A rosbag2 SQLite 3 bag of two std_msgs/String at t = 1 s and 3.5 s (not one of the suite's)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    String = store.types["std_msgs/msg/String"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        for ns in (1_000_000_000, 3_500_000_000):
            writer.write(conn, ns, store.serialize_cdr(String(data="hi"), "std_msgs/msg/String"))


def test_bag_info_of_any_bag_the_forwarded_tools_and_play_with_clock_drives_a_node(procs, tmp_path):
    bag = tmp_path / "run"
    assert procs.run("kb_run", "--engine", "inprocess", "--duration", "0.2", "--bag", bag).returncode == 0
    sqlite_bag(tmp_path / "other")
    suite, other, nowhere, text_file, analyzed, recovered = parallel(
        procs, ["kb_bag", "info", str(bag)], ["kb_bag", "info", str(tmp_path / "other")],
        ["kb_bag", "info", str(tmp_path / "nowhere")], ["kb_bag", "info", __file__],
        ["kb_bag", "analyze", str(bag), "--out", str(tmp_path / "out")], ["kb_bag", "recover", str(bag)])
    text = ok(suite)
    assert info_field(text, "Duration") == "0.199000000s"  # periods t = 0 ... 0.199 s
    assert info_field(text, "Storage id") == "mcap" and info_field(text, "Files") == "run.mcap"
    assert topic_count(text, "/tissue/contact_wrench") == 200 and topic_count(text, "/clock") == 200
    assert "Type: geometry_msgs/msg/WrenchStamped | Count: 200 | Serialization Format: cdr" in text
    text = ok(other)
    assert info_field(text, "Storage id") == "sqlite3" and info_field(text, "Duration") == "2.500000000s"
    assert info_field(text, "Start").endswith("(1.000000000)") and topic_count(text, "/chatter") == 2
    error(nowhere, f"no bag at {tmp_path / 'nowhere'}")
    error(text_file, "cannot read the bag", "Unrecognized storage format '.py'")
    assert analyzed.returncode == 0 and (tmp_path / "out" / "metrics.json").is_file(), analyzed.stderr
    assert recovered.returncode == 2 and "was closed and its MCAP is whole" in recovered.stderr

    # --clock: the bag's (sim) time on /clock; force_reference, which follows /clock, publishes Fd at it
    procs.node("ros2run", "kb_force_control", REF)
    assert "offset" in ok(procs.run("kb_param", "list", REF, "--timeout", "20")).split()
    echo = procs.start([BIN / "kb_topic", "echo", "/force_reference", "-n", "3", "--timeout", "60"])
    play = procs.start([BIN / "kb_bag", "play", bag, "--clock", "200", "--loop", "--topics", "/tissue/pose"])
    out, err = echo.communicate(timeout=90)
    assert echo.returncode == 0, err
    for doc in out.split("---\n")[:3]:
        body = yaml.safe_load(doc)
        t = body["header"]["stamp"]["sec"] + body["header"]["stamp"]["nanosec"] * 1e-9
        assert 0.0 <= t < 0.2 and body["wrench"]["force"]["z"] == pytest.approx(fd(t))
    play.send_signal(signal.SIGINT)
    _, err = play.communicate(timeout=30)
    assert play.returncode == 0 and "the bag's /clock is not replayed" in err and "Traceback" not in err, err


def test_record_a_ros2run_graph_and_play_it_back_into_echo(procs, tmp_path, clock):  # noqa: F811
    bag = tmp_path / "graph"
    reference = procs.node("ros2run", "kb_force_control", REF)
    assert "offset" in ok(procs.run("kb_param", "list", REF, "--timeout", "20")).split()
    record = procs.start([BIN / "kb_bag", "record", "/force_reference", "/clock", "-o", bag])
    record_all = procs.start([BIN / "kb_bag", "record", "-a", "-o", tmp_path / "all"])
    for recorder in (record, record_all):
        seen = []
        wait_for(lambda: seen.append(recorder.stderr.readline()) or sum(
            "kb_bag: recording /force_reference " in s or "kb_bag: recording /clock " in s for s in seen) == 2,
            60.0, "kb_bag record to subscribe to /force_reference and /clock")
    ok(procs.run("kb_topic", "echo", "/force_reference", "-n", "20", "--timeout", "20"))  # the graph runs on
    for recorder, path in ((record, bag), (record_all, tmp_path / "all")):
        recorder.send_signal(signal.SIGINT)
        _, err = recorder.communicate(timeout=30)
        assert recorder.returncode == 0 and "Traceback" not in err, err
        assert (path / "metadata.yaml").is_file() and f"kb_bag: closed {path}:" in err
    everything = ok(procs.run("kb_bag", "info", tmp_path / "all"))
    assert "Topic: /clock " in everything and "Topic: /force_reference " in everything  # -a: the graph's topics
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"] for t in meta["topics_with_message_count"]}
    assert qos["/force_reference"][0]["durability"] == "transient_local"  # as force_reference offers it
    text = ok(procs.run("kb_bag", "info", bag))
    assert topic_count(text, "/force_reference") >= 1 and topic_count(text, "/clock") >= 1
    stop(reference)  # from now on only the bag publishes /force_reference
    recorded = clock[0]  # ticks published so far: every stamp the bag can hold is below it

    echo = procs.start([BIN / "kb_topic", "echo", "/force_reference", "-n", "3", "--timeout", "60"])
    play = procs.start([BIN / "kb_bag", "play", bag, "--loop", "--rate", "2"])
    out, err = echo.communicate(timeout=90)
    assert echo.returncode == 0, err
    for doc in out.split("---\n")[:3]:
        body = yaml.safe_load(doc)
        t = body["header"]["stamp"]["sec"] + body["header"]["stamp"]["nanosec"] * 1e-9
        assert t < recorded * 1e-3 and body["wrench"]["force"]["z"] == pytest.approx(fd(t))
    play.send_signal(signal.SIGINT)
    _, err = play.communicate(timeout=30)
    assert play.returncode == 0 and "Traceback" not in err, err
    bad = procs.run("kb_bag", "record", "-o", tmp_path / "x")
    assert bad.returncode == 2 and "give either -a or the topics" in bad.stderr
    error(procs.run("kb_bag", "record", "-a", "-o", bag), "cannot open the bag")
    error(procs.run("kb_bag", "play", bag, "--topics", "/nope"), "has no topic /nope")
