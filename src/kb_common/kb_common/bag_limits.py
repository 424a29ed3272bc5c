"""What every bag reader of the suite checks before it inflates anything: a bag is a file a user
may have received from anyone, and a 65 KB MCAP can hold one zstd chunk that inflates to 2 GiB.

check_bag(path) walks each MCAP file of a bag record by record (seeking past what it does not
need, so its memory is bounded by PIECE_BYTES whatever the file) and refuses, with a
BagLimitError of one line naming the bag, the chunk and the limit:

- a chunk that declares more than MAX_CHUNK_BYTES inflated (a reader holds one chunk inflated);
- chunks that declare, together, more than MAX_INFLATE_RATIO times the file's size;
- a chunk whose compressed data inflates past what it declares (inflated in pieces of PIECE_BYTES
  and counted, never kept; rosbags and the mcap library inflate a chunk whole, whatever it declares);
- a summary's chunk index that does not describe the chunk it points to (rosbags reads a chunk
  by its index);
- a metadata.yaml of more than MAX_METADATA_BYTES, and a bag whose metadata.yaml asks for
  rosbag2's per-file or per-message compression (rosbags inflates those whole, unchecked;
  the suite records MCAP chunk compression only).

A record cut short (an unclosed or truncated bag) ends the walk: the readers report it as before
(kb_bag_recover reads up to it). count_mismatches(reader) names the topics whose message count in
metadata.yaml disagrees with the storage files'."""
from __future__ import annotations

import struct
from pathlib import Path

import lz4.frame

try:
    from compression import zstd  # Python 3.14
except ImportError:  # pragma: no cover - the Python of the suite's .venv
    from backports import zstd

MAX_CHUNK_BYTES = 64 * 2**20  # bytes inflated per MCAP chunk: 85 times rosbag2's default chunk (768 KiB)
MAX_INFLATE_RATIO = 100  # the chunks of a file inflate, together, to at most this many times its size
MAX_METADATA_BYTES = 16 * 2**20  # a bag's metadata.yaml (the suite's: a few KiB)
PIECE_BYTES = 2**20  # bytes read or inflated at a time while checking a chunk

MAGIC = b"\x89MCAP0\r\n"
CHUNK, CHUNK_INDEX = 0x06, 0x08
DECOMPRESSORS = {"zstd": zstd.ZstdDecompressor, "lz4": lz4.frame.LZ4FrameDecompressor}


class BagLimitError(ValueError):
    """A bag that would make its reader inflate past a limit; the message is one line."""


def size_text(n: int) -> str:
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} B"


def check_bag(path: str | Path) -> None:
    """BagLimitError if the bag at path (a bag directory, or one storage file) is past a limit."""
    path = Path(path)
    if path.is_dir():
        _check_metadata(path / "metadata.yaml", path)
        files = sorted(p for p in path.iterdir() if p.is_file())
    else:
        files = [path] if path.is_file() else []
    for file in files:
        _check_mcap(file, path)


def _check_metadata(meta: Path, bag: Path) -> None:
    import yaml

    if not meta.is_file():
        return
    if meta.stat().st_size > MAX_METADATA_BYTES:
        raise BagLimitError(f"{bag}: metadata.yaml is {size_text(meta.stat().st_size)}, past the limit of "
                            f"{size_text(MAX_METADATA_BYTES)} (kb_common.bag_limits.MAX_METADATA_BYTES)")
    try:
        info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        mode = str(info.get("compression_mode") or "").lower()
    except Exception:  # noqa: BLE001 - a malformed metadata.yaml is the reader's to report
        return
    if mode not in ("", "none"):
        raise BagLimitError(f"{bag}: metadata.yaml asks for rosbag2 compression mode {mode!r}, which is inflated "
                            "whole before it can be checked; the suite reads MCAP chunk compression only "
                            f"(`ros2 bag convert` writes it)")


def _check_mcap(file: Path, bag: Path) -> None:
    size = file.stat().st_size
    with file.open("rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            return  # not an MCAP (a .db3, a log): nothing is inflated from it
        chunks, indexes, declared = {}, [], 0
        while (head := f.read(9)) and len(head) == 9:
            offset = f.tell() - 9
            opcode, length = struct.unpack("<BQ", head)
            end = f.tell() + length
            if end > size:
                return  # a record cut short: the readers report it (kb_bag_recover reads up to it)
            if opcode == CHUNK:
                chunk = _chunk(f, end)
                where = f"{bag}: chunk {len(chunks) + 1} (at byte {offset} of {file.name})"
                declared += chunk[2]
                _check_chunk(f, chunk, declared, size, where)
                chunks[offset] = chunk
            elif opcode == CHUNK_INDEX:
                indexes.append(_chunk_index(f.read(length)))
            f.seek(end)
    for offset, chunk in indexes:
        if chunks.get(offset) != chunk:
            raise BagLimitError(f"{bag}: the summary of {file.name} indexes a chunk at byte {offset} that it does "
                                "not describe (compression, sizes): the file is corrupt or forged")


def _string(data: bytes, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", data, at)
    return data[at + 4:at + 4 + n].decode("utf-8", "replace"), at + 4 + n


def _chunk(f, end: int) -> tuple[str, int, int]:
    """(compression, compressed bytes, declared inflated bytes) of the chunk record f is in; f at its data."""
    fixed = f.read(min(32, end - f.tell()))
    if len(fixed) < 32:
        return "", 0, 0
    (declared,) = struct.unpack_from("<Q", fixed, 16)
    (n,) = struct.unpack_from("<I", fixed, 28)
    compression = f.read(min(n, end - f.tell())).decode("utf-8", "replace")
    length = f.read(8)
    compressed = struct.unpack("<Q", length)[0] if len(length) == 8 else 0
    return compression, min(compressed, end - f.tell()), declared


def _chunk_index(data: bytes) -> tuple[int, tuple[str, int, int]]:
    """(chunk offset, (compression, compressed bytes, declared inflated bytes)) of a chunk index record."""
    try:
        (offset,) = struct.unpack_from("<Q", data, 16)
        (n,) = struct.unpack_from("<I", data, 32)
        compression, at = _string(data, 36 + n + 8)
        compressed, declared = struct.unpack_from("<QQ", data, at)
    except struct.error:
        return -1, ("", 0, 0)
    return offset, (compression, compressed, declared)


def _check_chunk(f, chunk: tuple[str, int, int], declared_total: int, file_size: int, where: str) -> None:
    compression, compressed, declared = chunk
    if declared > MAX_CHUNK_BYTES:
        raise BagLimitError(f"{where} declares {size_text(declared)} inflated, past the limit of "
                            f"{size_text(MAX_CHUNK_BYTES)} per chunk (kb_common.bag_limits.MAX_CHUNK_BYTES)")
    if declared_total > MAX_INFLATE_RATIO * file_size:
        raise BagLimitError(f"{where} brings the file's chunks to {size_text(declared_total)} inflated, past "
                            f"{MAX_INFLATE_RATIO} times its {size_text(file_size)} "
                            "(kb_common.bag_limits.MAX_INFLATE_RATIO)")
    if compression in DECOMPRESSORS and _inflated(f, compressed, compression, declared) > declared:
        raise BagLimitError(f"{where} inflates past the {size_text(declared)} it declares "
                            "(checked in pieces; the readers inflate a chunk whole)")


def _inflated(f, compressed: int, compression: str, limit: int) -> int:
    """The bytes f's next `compressed` bytes inflate to, counted in pieces up to just past limit
    (frames one after the other, as the readers inflate them); a corrupt stream: the count so far."""
    make = DECOMPRESSORS[compression]
    inflater, count = make(), 0
    try:
        while compressed > 0:
            data = f.read(min(PIECE_BYTES, compressed))
            compressed -= len(data)
            while data is not None:
                count += len(inflater.decompress(data, max_length=PIECE_BYTES))
                if count > limit:
                    return count
                if inflater.eof:
                    data, inflater = (inflater.unused_data or None), make()
                else:
                    data = None if inflater.needs_input else b""
    except Exception:  # noqa: BLE001 - zstd/lz4 errors on corrupt data: the readers report it
        return count
    return count


def count_mismatches(reader) -> list[str]:
    """For a rosbags rosbag2 Reader of a bag directory: "TOPIC: N in metadata.yaml, M in the storage"
    for each topic (and the total) whose count in metadata.yaml is not the storage files' own."""
    storages = getattr(reader.storage, "storages", None)
    if not storages:
        return []  # a storage file alone: its counts are its own
    stored: dict[str, int] = {}
    for storage in storages:
        for conn in storage.connections:
            stored[conn.topic] = stored.get(conn.topic, 0) + conn.msgcount
    said = [f"{c.topic}: {c.msgcount} in metadata.yaml, {stored.get(c.topic, 0)} in the storage"
            for c in reader.connections if c.msgcount != stored.get(c.topic, 0)]
    if reader.message_count != sum(stored.values()):
        said.append(f"all topics: {reader.message_count} in metadata.yaml, {sum(stored.values())} in the storage")
    return said
