"""kb_bag_recover: a readable bag from one whose MCAP was never closed or was cut short
(`ros2 bag reindex`'s job).

    kb_bag_recover BAG [--out DIR]

A run whose recorder was killed (kb_run --engine nodes killed with SIGKILL, a power cut) or whose
disk filled leaves BAG/NAME.mcap without its summary and no metadata.yaml; a closed bag whose
.mcap was truncated later (a copy cut short) keeps its metadata.yaml but has lost its summary:
rosbags and kb_bag_analyze cannot open either. This reads the file record by record (the mcap
library's stream reader), keeps every message that was written whole, up to the first record
cut short, and writes them as a new, closed bag at DIR (default BAG_recovered), with the same
topics and types; its custom_data `kb.recovered` says from where. A closed bag's own custom_data
(kb.parameters, kb.run) is carried over from its metadata.yaml; an unclosed one has none (it is
written at the close): BAG.logs/run_overrides.yaml has the runner's settings.

Errors (no such bag, no MCAP in it, not an MCAP file, a closed bag whose MCAP is whole, DIR
exists, a bag past the suite's input limits: kb_common.bag_limits) print one line `kb_bag_recover: error: ...` on stderr and exit 2; BAG is never changed.
"""
from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from kb_bringup.bag_writer import BagError, open_bag
from kb_common.bag_limits import BagLimitError, check_bag

PROG = "kb_bag_recover"
MCAP_MAGIC = b"\x89MCAP0\r\n"


class RecoverError(Exception):
    """The bag cannot be recovered; the message says why."""


def storage_of(bag: Path) -> Path:
    """The MCAP file of BAG (a directory, or the .mcap itself); RecoverError."""
    if bag.is_file():
        return bag
    if not bag.is_dir():
        raise RecoverError(f"no bag at {bag}")
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise RecoverError(f"{bag} holds {len(files)} .mcap files; give the one to recover")
    if (bag / "metadata.yaml").exists() and _whole(files[0]):
        raise RecoverError(f"{bag} was closed and its MCAP is whole: kb_bag_analyze reads it as it is")
    return files[0]


def _whole(path: Path) -> bool:
    """True if the MCAP ends with its closing magic and its summary reads (closed, not cut)."""
    try:
        with path.open("rb") as f:
            if path.stat().st_size < 2 * len(MCAP_MAGIC):
                return False
            f.seek(-len(MCAP_MAGIC), 2)
            if f.read() != MCAP_MAGIC:
                return False
            f.seek(0)
            return make_reader(f).get_summary() is not None
    except (McapError, EOFError, struct.error, ValueError, OSError):
        return False


def closed_custom_data(bag: Path) -> dict:
    """The custom_data of a closed bag's metadata.yaml (kb.parameters, kb.run); {} if none."""
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        custom = info.get("custom_data") or {}
    except (OSError, yaml.YAMLError, TypeError, KeyError, AttributeError, UnicodeDecodeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def read_whole(path: Path) -> tuple[dict, list, str]:
    """({channel id: (topic, msgtype)}, [(channel id, log ns, data)], how the file ended)."""
    schemas, channels, messages = {}, {}, []
    try:
        with path.open("rb") as f:
            try:
                for record in StreamReader(f, emit_chunks=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                    elif isinstance(record, Message) and record.channel_id in channels:
                        messages.append((record.channel_id, record.log_time, record.data))
                ended = "at its end"
            except (McapError, EOFError, struct.error, ValueError) as err:  # a file cut anywhere
                if not channels and not messages:
                    raise RecoverError(f"{path} is not an MCAP file, or holds nothing whole ({err!r})") from None
                ended = f"at a record cut short ({type(err).__name__})"
    except OSError as err:
        raise RecoverError(f"cannot read {path}: {err.strerror}") from None
    return channels, messages, ended


def recover(bag: Path, out: Path) -> str:
    """Write the whole messages of bag's MCAP as a closed bag at out; a one-line account."""
    try:
        check_bag(bag)  # before the mcap library inflates a chunk (kb_common.bag_limits)
    except BagLimitError as err:
        raise RecoverError(str(err)) from None
    except OSError as err:
        raise RecoverError(f"cannot read {bag}: {err.strerror}") from None
    path = storage_of(bag)
    if out.exists():
        raise RecoverError(f"{out} exists: give another --out")
    channels, messages, ended = read_whole(path)
    custom = {**closed_custom_data(path.parent),
              "kb.recovered": yaml.safe_dump({"from": str(path), "messages": len(messages), "ended": ended})}
    try:
        writer, conns = open_bag(str(out), sorted(set(channels.values())), custom)
    except BagError as err:
        raise RecoverError(str(err)) from None
    try:
        for channel_id, log_ns, data in messages:
            writer.write(conns[channels[channel_id][0]], log_ns, data)
    finally:
        writer.close()
    span = f", log time {messages[0][1] / 1e9:.3f} to {messages[-1][1] / 1e9:.3f} s" if messages else ""
    return (f"recovered {len(messages)} message(s) on {len(set(channels.values()))} topic(s) from {path} "
            f"(read {ended}){span} into {out}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", type=Path, help="the bag directory (or its .mcap file)")
    p.add_argument("--out", type=Path, help="the recovered bag to write (default: BAG_recovered)")
    args = p.parse_args(argv)
    out = args.out or args.bag.with_name(args.bag.name.removesuffix(".mcap") + "_recovered")
    try:
        print(recover(args.bag, out))
    except RecoverError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
