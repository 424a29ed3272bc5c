"""A rosbag2 (MCAP) bag written with rosbags that a full disk leaves closed or recoverable.

rosbags' MCAP writer holds a chunk of up to 1 MiB in memory and writes it whole: a full disk
(ENOSPC) lost the chunk (about 0.57 s of a run), left its first bytes in the file and the bag
unclosed, and the next write or close raised again (a traceback). Here chunks are CHUNK_BYTES
(about 0.04 s of the suite's loop) and the file is written unbuffered, each write whole or an
OSError, so the file always ends at a known whole chunk. On a full disk the file is cut back to
that chunk, the messages not yet in a whole chunk are dropped (the disk could not hold them),
and the bag is closed if the freed room holds its summary and metadata.yaml; otherwise its MCAP
stays cut at the whole chunk, which kb_bag_recover reads. Either way BagError (DiskFull) says
which, in one line naming the device.
"""
from __future__ import annotations

import contextlib
import errno
import os
from collections import defaultdict
from io import BytesIO
from pathlib import Path
from typing import NamedTuple

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import PendingChunk
from rosbags.typesys import Stores, get_typestore

CHUNK_BYTES = 64 * 1024  # bytes of messages per MCAP chunk: at most this much is lost when the disk fills
_FULL = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


class BagError(RuntimeError):
    """The bag could not be opened or written; the message says why."""


class DiskFull(BagError):
    """The bag's disk is full; the message names the device and what the bag holds."""


def open_bag(path: str, topics, custom_data: dict):
    """A rosbag2 (MCAP) writer at path with custom_data, and its connection per (topic, msgtype);
    BagError if the bag cannot be made (e.g. the path exists: rosbags never writes into one)."""
    try:
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
    except Exception as err:  # noqa: BLE001 - rosbags' WriterError, or the OSError beneath it
        raise BagError(f"cannot open the bag {path}: {err}") from None
    for key, value in custom_data.items():
        writer.set_custom_data(key, value)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    return writer, {topic: writer.add_connection(topic, msgtype, typestore=typestore) for topic, msgtype in topics}


def device_of(path: str) -> str:
    """The device and mount point of the file system holding path, e.g. "tmpfs (mounted at /mnt/b)"."""
    mount = Path(os.path.abspath(path))
    while not mount.exists() or not os.path.ismount(mount):
        mount = mount.parent
    with contextlib.suppress(OSError), open("/proc/self/mounts", encoding="utf-8") as f:
        for line in f:
            device, point, *_ = line.split()
            if point.replace("\\040", " ") == str(mount):
                return f"{device} (mounted at {mount})"
    return f"the file system mounted at {mount}"


class _WholeWrites:
    """The MCAP file unbuffered, each write whole or an OSError (rosbags ignores short writes)."""

    def __init__(self, raw):
        self.raw = raw

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        while view:
            written = self.raw.write(view)
            if not written:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            view = view[written:]
        return len(data)

    def tell(self) -> int:
        return self.raw.tell()

    def close(self):
        self.raw.close()


class InlineBag:
    """write(topic, ns, data) / close() on a bag written in the caller's thread; on a full disk
    DiskFull once, and nothing more (a later write or close does nothing)."""

    def __init__(self, path: str, topics, custom_data: dict):
        self.path = path
        self._writer, self._conns = open_bag(path, topics, custom_data)
        self._mcap = self._writer.storage
        self._failed = False
        try:
            self._mcap.bio = _WholeWrites(self._mcap.bio.detach())  # detach writes the header
        except OSError as err:
            self._writer.storage = None  # nothing to keep: not even the header was written
            raise BagError(f"cannot open the bag {path} on {device_of(path)}: {err.strerror}") from None
        self._mark()

    def write(self, topic: str, ns: int, data: bytes):
        if self._failed:
            return
        try:
            self._writer.write(self._conns[topic], ns, data)
            if self._mcap.chunk.bio.tell() > CHUNK_BYTES:
                self._close_chunk()
        except OSError as err:
            self._fail(err)

    def close(self):
        if self._failed:
            return
        self._failed = True  # closed: nothing more is written
        try:
            if self._mcap.chunk.bio.tell():
                self._close_chunk()
            self._writer.close()
        except OSError as err:
            self._fail(err)

    def _close_chunk(self):
        self._mcap.close_chunk()
        self._mark()

    def _mark(self):
        """The file ends at a whole chunk now: what a full disk cuts it back to, with the counts
        and times of the messages in it (rosbags counts a message when it is queued)."""
        w, m = self._writer, self._mcap
        self._whole = _Whole(m.bio.tell(), len(m.chunks), dict(w.counts), dict(m.channel_stats),
                             (w.min_timestamp, w.max_timestamp, m.message_start_time, m.message_end_time))

    def _cut_back(self):
        """The file and the writer as they were at the last whole chunk; what came after is dropped."""
        w, m, whole = self._writer, self._mcap, self._whole
        w.counts.update(whole.counts)
        m.channel_stats.update(whole.channel_stats)
        w.min_timestamp, w.max_timestamp, m.message_start_time, m.message_end_time = whole.times
        del m.chunks[whole.chunks:]
        m.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        os.truncate(m.path, whole.end)

    def _close_in_room(self) -> str:
        """Close the cut-back bag if the room left holds its summary and metadata.yaml, else cut
        it back again (kb_bag_recover reads it); what the bag is now."""
        w, m = self._writer, self._mcap
        upto = f"every message up to log time {w.max_timestamp / 1e9:.3f} s" if sum(w.counts.values()) else "no message"
        try:
            if w.storage is None:  # its summary was written, then metadata.yaml failed
                raise OSError(errno.ENOSPC, "metadata.yaml")
            m.bio.raw.seek(self._whole.end)
            w.close()
            return f"the bag is closed with {upto}"
        except OSError:
            os.truncate(m.path, self._whole.end)
            with contextlib.suppress(OSError, ValueError):
                m.bio.close()
            with contextlib.suppress(OSError):
                w.metapath.with_suffix(".yaml.tmp").unlink(missing_ok=True)
            return (f"the bag is not closed: its MCAP holds {upto}; `kb_bag_recover {self.path} --out DIR` "
                    "with DIR on a disk with room makes it readable")

    def _fail(self, err: OSError):
        """Cut the file back to its last whole chunk, close the bag if there is room; BagError."""
        self._failed = True
        self._cut_back()
        held = self._close_in_room()
        if err.errno not in _FULL:
            raise BagError(f"writing the bag {self.path} failed: {err.strerror or err}; {held}") from None
        raise DiskFull(f"no space left on {device_of(self.path)} writing {self.path}; {held}") from None


class _Whole(NamedTuple):
    end: int  # bytes of the file
    chunks: int  # chunks in it
    counts: dict  # rosbags' message count per connection (metadata.yaml)
    channel_stats: dict  # the MCAP summary's message count per channel
    times: tuple  # first and last log times, ns: the writer's, then the MCAP's
