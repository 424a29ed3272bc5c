"""kb_topic bw TOPIC: the bandwidth a topic uses (serialized bytes per wall second), as ros2 topic bw."""
from __future__ import annotations

import time

from kb_ros2cli.api.sampling import Window, add_sampling_arguments, check_sampling, sample
from kb_ros2cli.api.tool import tool_node

HELP = "print the bandwidth of a topic"
check = check_sampling


def add_arguments(parser):
    add_sampling_arguments(parser, "bandwidth")


def size_text(n: float) -> str:
    for unit, scale in (("MB", 1e6), ("KB", 1e3)):
        if n >= scale:
            return f"{n / scale:.2f} {unit}"
    return f"{n:.0f} B"


def bandwidth_lines(times: list, sizes: list) -> list[str]:
    """ros2 topic bw's two lines over the window: rate (the bytes after the first arrival, over
    the time since it), then the mean, min and max message size."""
    span = (times[-1] - times[0]) / 1e9
    rate = sum(sizes[1:]) / span if span > 0 else 0.0
    mean = sum(sizes) / len(sizes)
    return [f"{size_text(rate)}/s from {len(sizes)} messages",
            f"\tMessage size mean: {size_text(mean)} min: {size_text(min(sizes))} max: {size_text(max(sizes))}"]


def run(args) -> int:
    times, sizes = Window(args.window), Window(args.window)

    def on_message(data: bytes):
        times.add(time.monotonic_ns())
        sizes.add(len(data))

    def report():
        if len(sizes.values) >= 2:
            print("\n".join(bandwidth_lines(times.values, sizes.values)), flush=True)

    with tool_node(args.prog) as (node, executor):
        sample(node, executor, args, on_message, report, raw=True)
    return 0
