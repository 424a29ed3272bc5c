"""Hostile bags built with the mcap library: a real bag's metadata.yaml, schemas and channels
around chunks that declare, or inflate to, far more than their file holds."""
from __future__ import annotations

import shutil
from pathlib import Path

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Chunk, ChunkIndex, DataEnd, Footer, Header, Statistics

from bag_fixtures import write_bag

MAGIC = b"\x89MCAP0\r\n"
PIECE = b"\0" * 2**20


def zeros_zstd(n_bytes: int) -> bytes:
    """n_bytes of zeros as one zstd frame that declares its size (compressed in pieces)."""
    out = zstandard.ZstdCompressor(level=3).compressobj(size=n_bytes)
    parts = [out.compress(PIECE[:min(len(PIECE), n_bytes - k)]) for k in range(0, n_bytes, len(PIECE))]
    return b"".join(parts) + out.flush()


def bomb_bag(path: Path, inflated: int = 2**31, declared: int | None = None, index: dict | None = None) -> Path:
    """A bag at path: the metadata.yaml of a real (short) bag, and an MCAP with its schemas and
    channels, one zstd chunk of `inflated` zeros that declares `declared` bytes (default: the
    truth), footer and magic. No summary (rosbags then scans the chunks as it opens the file, the
    mcap library's stream reader as it reads it), unless `index` is given: a summary indexing the
    chunk, those fields of the index replaced."""
    real = write_bag(path.with_name(path.name + "_real"), duration=0.1)
    shutil.copytree(real, path, ignore=shutil.ignore_patterns("*.mcap"))
    with next(real.glob("*.mcap")).open("rb") as f:
        summary = make_reader(f).get_summary()
    data = zeros_zstd(inflated)
    declared = inflated if declared is None else declared
    out = RecordBuilder()
    Header(profile="ros2", library="kb test: a bag bomb").write(out)
    for record in [*summary.schemas.values(), *summary.channels.values()]:
        record.write(out)
    chunk_at = len(MAGIC) + out.count
    Chunk(message_start_time=0, message_end_time=10**8, uncompressed_size=declared, uncompressed_crc=0,
          compression="zstd", data=data).write(out)
    chunk_length = len(MAGIC) + out.count - chunk_at
    DataEnd(data_section_crc=0).write(out)
    summary_at = len(MAGIC) + out.count if index is not None else 0
    if index is not None:
        _summary(out, summary, chunk_at, chunk_length, len(data), declared, index)
    Footer(summary_start=summary_at, summary_offset_start=0, summary_crc=0).write(out)
    (path / f"{path.name}.mcap").write_bytes(MAGIC + out.end() + MAGIC)
    meta = path / "metadata.yaml"
    meta.write_text(meta.read_text().replace(real.name, path.name))
    return path


def _summary(out: RecordBuilder, summary, chunk_at: int, chunk_length: int, compressed: int, declared: int,
             index: dict):
    for record in [*summary.schemas.values(), *summary.channels.values()]:
        record.write(out)
    ChunkIndex(**{**dict(message_start_time=0, message_end_time=10**8, chunk_start_offset=chunk_at,
                         chunk_length=chunk_length, message_index_offsets={}, message_index_length=0,
                         compression="zstd", compressed_size=compressed, uncompressed_size=declared),
                  **(index or {})}).write(out)
    Statistics(message_count=1000, schema_count=len(summary.schemas), channel_count=len(summary.channels),
               attachment_count=0, metadata_count=0, chunk_count=1, message_start_time=0,
               message_end_time=10**8, channel_message_counts={c: 1 for c in summary.channels}).write(out)
