"""Bag bombs: an MCAP chunk that declares, or inflates to, far more than its file holds is refused
by every bag reader of the suite before it is inflated, in one line naming the bag, the chunk and
the limit (exit 2), at bounded memory; a bag whose metadata.yaml counts disagree with its storage
is said to; a normal bag reads as before."""
import os
import subprocess
import sys

import pytest
import yaml

from bag_bomb import bomb_bag
from bag_fixtures import write_bag
from bag_io import read_raw
from node_procs import BIN
from kb_common.bag_limits import MAX_CHUNK_BYTES, BagLimitError, check_bag

TOOLS = {"kb_bag info": ["kb_bag", "info"], "kb_bag play": ["kb_bag", "play"],
         "kb_bag_analyze": ["kb_bag_analyze"], "kb_bag_recover": ["kb_bag_recover"]}
PEAK_KIB = 200 * 1024  # the peak memory a refusal may take (the bar: the bomb took 2-4 GB)
ADDRESS_SPACE = 2**30  # bytes a tool may map here: a refusal fits; a tool that inflated the bomb fails at once


@pytest.fixture(scope="module")
def bomb(tmp_path_factory):
    """The issue's bomb: one zstd chunk of 2 GiB of zeros, declared as such (a file of some 70 KB)."""
    return bomb_bag(tmp_path_factory.mktemp("bombs") / "bomb")


@pytest.mark.unit
def test_a_chunk_declaring_2_gib_is_refused_naming_the_bag_the_chunk_and_the_limit(bomb):
    assert sum(f.stat().st_size for f in bomb.iterdir()) < 200_000
    with pytest.raises(BagLimitError) as refused:
        check_bag(bomb)
    message = str(refused.value)
    assert "\n" not in message and str(bomb) in message
    assert f"chunk 1 (at byte " in message and "bomb.mcap) declares 2 GiB inflated" in message
    assert "past the limit of 64 MiB per chunk (kb_common.bag_limits.MAX_CHUNK_BYTES)" in message


@pytest.mark.unit
def test_a_chunk_that_inflates_past_what_it_declares_is_refused_without_inflating_it_whole(tmp_path):
    bag = bomb_bag(tmp_path / "liar", inflated=2**30, declared=2**20)  # 1 MiB declared, 1 GiB within
    with pytest.raises(BagLimitError, match=r"chunk 1 .* inflates past the 1 MiB it declares"):
        check_bag(bag)


@pytest.mark.unit
def test_chunks_inflating_past_the_ratio_to_their_file_are_refused(tmp_path):
    bag = bomb_bag(tmp_path / "dense", inflated=MAX_CHUNK_BYTES)  # within the cap, not within 100 x the file
    with pytest.raises(BagLimitError, match=r"past 100 times its .* \(kb_common.bag_limits.MAX_INFLATE_RATIO\)"):
        check_bag(bag)


@pytest.mark.unit
def test_an_index_that_does_not_describe_its_chunk_is_refused(tmp_path):
    bomb_bag(tmp_path / "indexed", inflated=2**16, index={})
    check_bag(tmp_path / "indexed")  # a summary that indexes its chunk faithfully
    bag = bomb_bag(tmp_path / "forged", inflated=2**16, index={"compressed_size": 10**6})
    with pytest.raises(BagLimitError, match=r"the summary of forged.mcap indexes a chunk at byte \d+ that it does not"):
        check_bag(bag)


@pytest.mark.unit
def test_rosbag2_file_compression_is_refused_before_it_is_inflated(tmp_path):
    bag = write_bag(tmp_path / "compressed", duration=0.1)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"].update(compression_mode="FILE", compression_format="zstd")
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(BagLimitError, match=r"compression mode 'file', which is inflated whole"):
        check_bag(bag)


@pytest.mark.unit
def test_a_bag_within_the_limits_reads_as_before(tmp_path):
    bag = write_bag(tmp_path / "normal", duration=1.0)
    check_bag(bag)
    check_bag(next(bag.glob("*.mcap")))
    assert len(read_raw(bag, "/force_reference")) == 100  # every message recorded, none lost


# The tool is forked from a small launcher, not from this test process: a child's peak resident memory
# (ru_maxrss) starts from the high-water mark of the process it was forked from, so a tool forked from a
# pytest worker would report the worker's size, not its own.
LAUNCHER = """
import os, resource, sys
limit = int(sys.argv[1])
pid = os.fork()
if pid == 0:
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
print(os.waitstatus_to_exitcode(status), usage.ru_maxrss)
"""


def run_measured(argv, env) -> tuple[int, str, int]:
    """A tool as a process in ADDRESS_SPACE: its exit status, stderr and peak resident memory (KiB, its own rusage)."""
    result = subprocess.run([sys.executable, "-c", LAUNCHER, str(ADDRESS_SPACE), *argv], env=env,
                            capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=120)
    code, peak_kib = (int(v) for v in result.stdout.split())
    return code, result.stderr, peak_kib


@pytest.mark.process
@pytest.mark.parametrize("tool", TOOLS)
def test_every_bag_tool_refuses_the_bomb_at_once_in_one_line(bomb, tool, tmp_path, ros_env):
    argv = [str(BIN / TOOLS[tool][0]), *TOOLS[tool][1:], str(bomb)]
    if tool in ("kb_bag_recover", "kb_bag_analyze"):
        argv += ["--out", str(tmp_path / "out")]
    code, err, peak_kib = run_measured(argv, ros_env)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(bomb) in lines[0] and "Traceback" not in err, err
    assert "chunk 1" in lines[0] and "past the limit of 64 MiB per chunk" in lines[0], err
    assert peak_kib < PEAK_KIB, f"{tool} peaked at {peak_kib} KiB"
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.process
def test_kb_bag_info_warns_of_metadata_counts_the_storage_does_not_hold(tmp_path, ros_env):
    bag = write_bag(tmp_path / "inflated_counts", duration=1.0)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    for topic in info["topics_with_message_count"]:
        topic["message_count"] = 999_999_999_999
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    result = subprocess.run([BIN / "kb_bag", "info", bag], env=ros_env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert ("Warning: metadata.yaml disagrees with the storage: /force_reference: 999999999999 in metadata.yaml, "
            "100 in the storage") in result.stdout
