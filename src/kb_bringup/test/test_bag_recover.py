"""kb_bag_recover: the whole messages of an MCAP that was never closed, as a bag that opens."""
import os
import shutil
import signal

import pytest

from bag_io import read_raw, read_topics, topic_types
from node_procs import wait_for
from kb_bringup import bag_recover


@pytest.fixture(scope="module")
def closed_bag(tmp_path_factory):
    """A 5 s in-process run: several MCAP chunks."""
    from kb_bringup.engine_bag import BagWriter
    from kb_suite.engine import Loop, run
    from kb_suite.scenario import make_plan
    bag = tmp_path_factory.mktemp("closed") / "run"
    plan = make_plan("paper", "adaptive", duration=5.0)
    loop = Loop(plan.values)
    writer = BagWriter(str(bag), plan.values, {}, loop)
    try:
        run(plan.values, plan.duration, on_step=writer, loop=loop)
    finally:
        writer.close()
    return bag


@pytest.mark.process
def test_a_file_cut_short_gives_back_every_whole_message_in_order(closed_bag, tmp_path):
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (closed_bag / "run.mcap").read_bytes()
    (cut / "cut.mcap").write_bytes(data[:int(len(data) * 0.6)])  # as a killed writer leaves it: no summary
    assert bag_recover.main([str(cut)]) == 0
    recovered = tmp_path / "cut_recovered"
    assert topic_types(recovered) == topic_types(closed_bag)
    for topic in ("/tissue/contact_wrench", "/d2m2/wrench_command", "/diagnostics"):
        original, kept = read_raw(closed_bag, topic), read_raw(recovered, topic)
        assert 0 < len(kept) < len(original) or topic == "/diagnostics"
        assert kept == original[:len(kept)], topic  # the same bytes and log times, a prefix
    assert not (cut / "metadata.yaml").exists() and (cut / "cut.mcap").stat().st_size == int(len(data) * 0.6)


@pytest.mark.process
def test_a_nodes_run_killed_with_sigkill_is_recovered_and_analysed(procs, tmp_path):
    bag = tmp_path / "bag"
    proc = procs.node("kb_run", "--duration", "60", "--bag", bag)
    wait_for(lambda: any(bag.glob("*.mcap")) and (bag / "bag.mcap").stat().st_size > 3_000_000
             or proc.poll() is not None, 120, "a few MB of bag")
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    assert not (bag / "metadata.yaml").exists()  # what the kill leaves
    result = procs.run("kb_bag_recover", bag)
    assert result.returncode == 0, result.stderr
    assert f"into {tmp_path / 'bag_recovered'}" in result.stdout and "cut short" in result.stdout
    forces = read_topics(tmp_path / "bag_recovered", {"/tissue/contact_wrench"})["/tissue/contact_wrench"]
    assert len(forces) > 100
    analysed = procs.run("kb_bag_analyze", tmp_path / "bag_recovered", "--out", tmp_path / "out")
    assert analysed.returncode == 0, analysed.stderr
    assert (tmp_path / "out" / "report.md").is_file()


@pytest.mark.process
def test_a_closed_bag_whose_mcap_was_cut_to_half_is_recovered_and_analysed(procs, tmp_path):
    bag = tmp_path / "run"
    assert procs.run("kb_run", "--engine", "inprocess", "--duration", "4", "--bag", bag).returncode == 0
    mcap = bag / "run.mcap"
    full = read_topics(bag, {"/tissue/contact_wrench"})["/tissue/contact_wrench"]
    mcap.write_bytes(mcap.read_bytes()[:mcap.stat().st_size // 2])  # metadata.yaml kept: a closed bag, cut
    refused = procs.run("kb_bag_analyze", bag, "--out", tmp_path / "o")
    assert refused.returncode != 0 and f"`kb_bag_recover {bag}`" in refused.stderr
    result = procs.run("kb_bag_recover", bag)
    assert result.returncode == 0, result.stderr
    assert "cut short" in result.stdout and f"into {tmp_path / 'run_recovered'}" in result.stdout
    kept = read_topics(tmp_path / "run_recovered", {"/tissue/contact_wrench"})["/tissue/contact_wrench"]
    assert 1000 < len(kept) < len(full)
    analysed = procs.run("kb_bag_analyze", tmp_path / "run_recovered", "--out", tmp_path / "out")
    assert analysed.returncode == 0, analysed.stderr
    assert "inprocess" in (tmp_path / "out" / "report.md").read_text()  # kb.run carried over from metadata.yaml


@pytest.mark.unit
@pytest.mark.parametrize("make, message", [
    (lambda p: None, "no bag at"),
    (lambda p: p.mkdir(), "holds 0 .mcap files"),
    (lambda p: (p.mkdir(), (p / "metadata.yaml").write_text("x")), "holds 0 .mcap files"),
    (lambda p: (p.mkdir(), (p / "b.mcap").write_bytes(b"not an mcap at all")), "is not an MCAP file"),
    (lambda p: (p.mkdir(), (p / "b.mcap").write_bytes(b"")), "is not an MCAP file"),
])
def test_what_cannot_be_recovered_gets_one_line_and_exit_2(capsys, tmp_path, make, message):
    bag = tmp_path / "b"
    make(bag)
    assert bag_recover.main([str(bag)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("kb_bag_recover: error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "b_recovered").exists()


@pytest.mark.process
def test_an_existing_output_is_never_overwritten(capsys, closed_bag, tmp_path):
    cut = tmp_path / "cut"
    shutil.copytree(closed_bag, cut)
    os.remove(cut / "metadata.yaml")
    (tmp_path / "mine").mkdir()
    assert bag_recover.main([str(cut), "--out", str(tmp_path / "mine")]) == 2
    assert "exists: give another --out" in capsys.readouterr().err and not any((tmp_path / "mine").iterdir())


@pytest.mark.process
def test_a_closed_bag_whose_mcap_is_whole_is_left_as_it_is(capsys, closed_bag, tmp_path):
    assert bag_recover.main([str(closed_bag), "--out", str(tmp_path / "r")]) == 2
    assert "was closed and its MCAP is whole: kb_bag_analyze reads it as it is" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
