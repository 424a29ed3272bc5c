"""Same seed, same recorded values: across runs of the node pipeline, and with the in-process engine.

The nodes and the engine call the same kernels on the same operands (float64 messages carry every
bit), so on one machine their values are equal to the last bit: compared exactly. The one exception
is the harmonic tissue estimator, whose capture times the nodes compute from other operands
(within HARMONIC_GAP_N)."""
import numpy as np
import pytest

from bag_io import read_raw, read_topics
from node_procs import CONFIG
from kb_suite import engine
from kb_common import topics
from kb_suite.suite import loop_topics
from kb_suite.scenario import make_plan

pytestmark = pytest.mark.process

DURATION = 0.6


def forces(bag, topic):
    return np.array([m.wrench.force.z for _, m in read_topics(bag, {topic})[topic]])


def run(procs, bag, seed, *extra):
    result = procs.run("kb_run", "--duration", DURATION, "--seed", seed, "--bag", bag, "--quiet", *extra)
    assert result.returncode == 0, result.stderr
    return bag


def test_same_seed_same_values_other_seed_other_noise(procs, tmp_path):
    a, b, c = (run(procs, tmp_path / name, seed) for name, seed in (("a", 3), ("b", 3), ("c", 4)))
    for topic in ("/tissue/contact_wrench", "/force_sensor/wrench_raw", "/d2m2/wrench_command"):
        assert np.array_equal(forces(a, topic), forces(b, topic)), topic
    assert not np.array_equal(forces(a, "/force_sensor/wrench_raw"), forces(c, "/force_sensor/wrench_raw"))


def test_the_in_process_engine_gives_the_pipelines_contact_force(procs, tmp_path):
    """The paper's adaptive law (the default law, kb_identified, is compared in the world test below)."""
    bag = run(procs, tmp_path / "pipeline", 5, "--controller", "adaptive")
    plan = make_plan("paper", "adaptive", duration=DURATION, seed=5)
    trace = engine.run(plan.values, DURATION)
    pipeline = forces(bag, "/tissue/contact_wrench")
    assert pipeline.shape == trace.f_e.shape
    assert np.array_equal(pipeline, trace.f_e)
    assert np.max(np.abs(pipeline)) > 0.1  # the comparison is not between two zero series


def test_kb_run_inprocess_writes_the_pipelines_topics_and_values(procs, tmp_path):
    nodes = run(procs, tmp_path / "nodes", 6)
    result = procs.run("kb_run", "--engine", "inprocess", "--duration", DURATION, "--seed", 6,
                       "--bag", tmp_path / "inprocess")
    assert result.returncode == 0, result.stderr
    a, b = read_topics(nodes), read_topics(tmp_path / "inprocess")
    for topic in set(a) - {"/parameter_events", "/diagnostics"}:
        assert len(a[topic]) == len(b[topic]), topic
    for topic in ("/tissue/contact_wrench", "/d2m2/wrench_command", "/force_sensor/wrench_filtered"):
        stamps_a = [(log, m.header.stamp.sec, m.header.stamp.nanosec) for log, m in a[topic]]
        stamps_b = [(log, m.header.stamp.sec, m.header.stamp.nanosec) for log, m in b[topic]]
        assert stamps_a == stamps_b, topic
        assert np.array_equal(forces(nodes, topic), forces(tmp_path / "inprocess", topic)), topic


def test_the_composed_process_gives_the_same_bag_as_the_in_process_engine(procs, tmp_path):
    composed = procs.run("kb_run", "--engine", "composed", "--duration", DURATION, "--seed", 7,
                         "--bag", tmp_path / "composed", "--quiet")
    assert composed.returncode == 0, composed.stderr
    assert "started kb_composed" not in composed.stdout  # --quiet
    inprocess = procs.run("kb_run", "--engine", "inprocess", "--duration", DURATION, "--seed", 7,
                          "--bag", tmp_path / "inprocess")
    assert inprocess.returncode == 0, inprocess.stderr
    for topic, _ in loop_topics():  # the same messages to the last byte (the engine's writer process encodes them)
        a, b = read_raw(tmp_path / "composed", topic), read_raw(tmp_path / "inprocess", topic)
        assert len(a) == len(b) == round(DURATION * 1000), topic
        assert [data for _, data in a] == [data for _, data in b], topic


# N, the harmonic mode's nodes against the engine (see the case below): 7.2e-14 N apart over these 600
# periods here; 1e-9 N leaves four orders of magnitude for another CPU, far below the 1e-3 N the world
# itself moves the force by (asserted below)
HARMONIC_GAP_N = 1e-9
WORLD = {"tissue_sim": "    model: hunt_crossley\n    tracking_rate: 100.0\n    tracking_noise: 1.0e-4\n"
                       "    tracking_delay: 0.005\n",
         "d2m2_plant": "    command_delay: 1\n", "force_reference": "    profile: steps\n"}


@pytest.mark.parametrize("mode", ["continuous", "sampled", "harmonic"])
def test_nodes_and_engine_agree_in_a_world_beyond_the_papers(procs, tmp_path, mode):
    """Another tissue model, an inexact tracker (the controller's own filter, in each of its modes;
    the harmonic estimator's capture times: the tracker's in the engine, the held report's periods
    less estimator_latency in the nodes), a delay, steps of Fd; the scenario's own law,
    kb_identified (in its warm-up: eq. 14 with θ̂(0) while the online fit runs)."""
    text = (CONFIG / "paper.yaml").read_text()
    controller = f"    tissue_filter_mode: {mode}\n    estimator_latency: 0.005\n"  # the tracker's, for the lock-step nodes
    for node, lines in {**WORLD, "adaptive_force_controller": controller}.items():
        text = text.replace(f"{node}:\n  ros__parameters:\n", f"{node}:\n  ros__parameters:\n{lines}")
    scenario = tmp_path / "world.yaml"
    scenario.write_text(text)
    result = procs.run("kb_run", "--scenario", scenario, "--duration", DURATION, "--bag", tmp_path / "nodes", "--quiet")
    assert result.returncode == 0, result.stderr
    plan = make_plan(str(scenario), duration=DURATION)
    assert plan.values["adaptive_force_controller"]["law"] == "kb_identified"
    assert plan.values["adaptive_force_controller"]["tissue_filter_mode"] == mode
    trace = engine.run(plan.values, DURATION)
    pipeline = forces(tmp_path / "nodes", "/tissue/contact_wrench")
    if mode == "harmonic":  # its capture times: the tracker's stamp in the engine, the held report's
        # period less estimator_latency in the nodes: equal in exact arithmetic, not always to the last
        # bit, and the harmonic filter's phase carries a last-bit difference on through the loop
        assert np.max(np.abs(pipeline - trace.f_e)) <= HARMONIC_GAP_N and np.max(pipeline) > 0.1
    else:
        assert np.array_equal(pipeline, trace.f_e) and np.max(pipeline) > 0.1
    default = engine.run(make_plan("paper", duration=DURATION).values, DURATION)
    assert np.max(np.abs(trace.f_e - default.f_e)) > 1e-3  # the world reached the loop
    tracked = read_topics(tmp_path / "nodes", {topics.TRACKER_POSE})[topics.TRACKER_POSE]
    assert len(tracked) == pipeline.size and np.max(np.abs(np.diff([m.pose.position.z for _, m in tracked]))) > 0
