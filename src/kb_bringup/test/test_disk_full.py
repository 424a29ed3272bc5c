"""A full disk: one line naming the device and the bag, exit 1, the bag closed or recoverable with
everything the disk could hold."""
import subprocess

import pytest

from bag_io import read_raw, read_topics, topic_types
from kb_bringup import bag_recover
from kb_bringup.bag_writer import CHUNK_BYTES, DiskFull, InlineBag
from kb_bringup.run_setup import RECORD_WINDOW
from kb_common.topics import loop_topics

pytestmark = pytest.mark.process

SIZE = 3 * 1024 * 1024  # bytes of the tmpfs: a 4 s run writes about 8 MB
# bytes an MCAP message adds to its data: its record (opcode, length, channel, sequence, times), 31,
# and its entry in the chunk's message index (time, offset), 16
RECORD = 31 + 16


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MiB tmpfs mounted for the test (root only), unmounted at teardown."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={SIZE}", "tmpfs", str(mnt)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here (needs root and mount permission): {done.stderr.strip()}")
    yield mnt
    if subprocess.run(["umount", str(mnt)], capture_output=True).returncode != 0:
        subprocess.run(["umount", "-l", str(mnt)], check=False)  # still busy: detach it now, freed when unused


def _readable(bag, tmp_path):
    """The bag as closed, else as kb_bag_recover writes it to a disk with room."""
    if (bag / "metadata.yaml").exists():
        return bag
    assert bag_recover.main([str(bag), "--out", str(tmp_path / "recovered")]) == 0
    return tmp_path / "recovered"


def _held_bytes(bag) -> int:
    """Bytes of the messages the bag holds, as its MCAP's chunks store them."""
    return sum(len(data) + RECORD for topic in topic_types(bag) for _, data in read_raw(bag, topic))


@pytest.mark.parametrize("engine", ["inprocess", "composed", "nodes"])
def test_a_full_disk_ends_the_run_in_one_line_with_the_bag_closed_or_recoverable(procs, tmp_path, small_disk, engine):
    bag = small_disk / "b"
    result = procs.run("kb_run", "--engine", engine, "--duration", "4", "--bag", bag, "--quiet")
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout  # neither kb_run's nor the bag writer's
    assert result.stderr.splitlines() == [result.stderr.strip()], result.stderr
    assert result.stderr.startswith(f"kb_run: error: no space left on tmpfs (mounted at {small_disk}) writing {bag}")
    readable = _readable(bag, tmp_path)
    # every period up to the last one written, on every loop topic: nothing lost before the disk filled
    topics = read_topics(readable, {t for t, _ in loop_topics()})
    periods = len(topics["/clock"])
    assert periods > 1000
    for topic in ("/clock", "/tissue/contact_wrench", "/force_sensor/wrench_raw", "/d2m2/wrench_command"):
        stamps = [ns for ns, _ in topics[topic]]
        # the disk may fill while the recorder is behind on some topics by up to the loop's window
        assert stamps == [i * 1_000_000 for i in range(len(stamps))] and abs(len(stamps) - periods) <= RECORD_WINDOW, topic
    # all that the disk held but at most a chunk, the bag's summary and the logs (rosbags' 1 MiB
    # chunks lost the chunk in progress, and a chunk cut short was all lost)
    assert _held_bytes(readable) > SIZE - 4 * CHUNK_BYTES


def test_a_full_disk_that_leaves_no_room_to_close_leaves_a_recoverable_bag(tmp_path, small_disk):
    bag = small_disk / "b"
    # custom_data larger than any chunk: the room a cut-back chunk frees cannot hold the summary
    writer = InlineBag(str(bag), [("/clock", "rosgraph_msgs/msg/Clock")], {"kb.big": "x" * (4 * CHUNK_BYTES)})
    data = bytes(12) + bytes(988)  # a CDR header and stamp, then padding: 1000 bytes a message
    written = 0
    with pytest.raises(DiskFull) as err:
        for i in range(SIZE // 1000 + 1):
            writer.write("/clock", i, data)
            written += 1
    assert f"no space left on tmpfs (mounted at {small_disk}) writing {bag}; the bag is not closed" in str(err.value)
    assert f"`kb_bag_recover {bag} --out DIR`" in str(err.value)
    writer.close()  # nothing more after the error, and no second one
    writer.write("/clock", written, data)
    assert not (bag / "metadata.yaml").exists() and not (bag / "metadata.yaml.tmp").exists()
    kept = read_raw(_readable(bag, tmp_path), "/clock")
    assert [ns for ns, _ in kept] == list(range(len(kept)))
    assert len(kept) * (1000 + RECORD) > SIZE - 2 * CHUNK_BYTES  # all that the disk held but a chunk
