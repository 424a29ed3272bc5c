"""Sim-time stamps as integer nanoseconds, the key of the lock-step loop (no rclpy import)."""

NS = 1_000_000_000


def period_ns(rate_hz: float) -> int:
    """The control period in ns; the rate must give a whole number of ns."""
    ns = round(NS / rate_hz)
    if ns <= 0 or abs(ns - NS / rate_hz) > 1e-6:
        raise ValueError(f"control rate {rate_hz} Hz does not give a whole period in ns")
    return ns


def to_ns(stamp) -> int:
    """builtin_interfaces/Time -> ns."""
    return stamp.sec * NS + stamp.nanosec


def set_stamp(stamp, ns: int):
    """Write ns into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(ns, NS)


def seconds(ns: int) -> float:
    return ns / NS
