"""Sim-time stamps as integer nanoseconds, the key of the lock-step loop (no rclpy import)."""

NS = 1_000_000_000


def period_ns(rate_hz: float) -> int:
    """The control period in ns; the rate must give a whole number of ns."""
    ns = round(NS / rate_hz)
    if ns <= 0 or abs(ns - NS / rate_hz) > 1e-6:
        raise ValueError(f"control_rate={rate_hz!r} Hz gives a period of {NS / rate_hz:.3f} ns; the loop needs a "
                         "whole number of ns (e.g. 1000, 2000, 2500, 5000 Hz)")
    return ns


def to_ns(stamp) -> int:
    """builtin_interfaces/Time -> ns."""
    return stamp.sec * NS + stamp.nanosec


def set_stamp(stamp, ns: int):
    """Write ns into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(ns, NS)


def seconds(ns: int) -> float:
    return ns / NS
