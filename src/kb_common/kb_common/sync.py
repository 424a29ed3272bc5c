"""Lock-step synchronizer: calls back once every input has a message with the same stamp."""
from __future__ import annotations

from typing import Callable

from kb_common.stamps import to_ns


class StampSync:
    """Collects messages per input name, keyed by header stamp (ns).

    When all inputs hold a message for one stamp, `on_complete(stamp_ns, {name: msg})` runs and
    that stamp and every older one are dropped. Messages older than the last completed stamp are
    stale and refused (counted), never used.
    """

    def __init__(self, names, on_complete: Callable[[int, dict], None], stamp_of=None):
        self._names = tuple(names)
        self._pending: dict[int, dict] = {}
        self._on_complete = on_complete
        self._stamp_of = stamp_of or (lambda msg: to_ns(msg.header.stamp))
        self.last_ns: int | None = None
        self.stale = 0

    def add(self, name: str, msg, ns: int | None = None) -> bool:
        """Store msg for `name` at stamp ns (default: its header stamp); msg may be None, a
        placeholder for a rejected message. Returns False if refused as stale or duplicate."""
        ns = self._stamp_of(msg) if ns is None else ns
        if self.last_ns is not None and ns <= self.last_ns:
            self.stale += 1
            return False
        slot = self._pending.setdefault(ns, {})
        if name in slot:
            self.stale += 1
            return False
        slot[name] = msg
        if len(slot) == len(self._names):
            self._complete(ns)
        return True

    def newest_pending(self) -> tuple:
        """(stamp, names held) of the newest incomplete period, or (None, set())."""
        if not self._pending:
            return None, set()
        ns = max(self._pending)
        return ns, set(self._pending[ns])

    def pending_messages(self, ns: int) -> dict:
        return dict(self._pending.get(ns, {}))

    def holds(self, name: str, ns: int) -> bool:
        """Whether a message of `name` is held for stamp ns."""
        return name in self._pending.get(ns, ())

    def pending(self, ns: int) -> set:
        """Names of the inputs already held for stamp ns."""
        return set(self._pending.get(ns, {}))

    def _complete(self, ns: int):
        msgs = self._pending.pop(ns)
        self._pending = {k: v for k, v in self._pending.items() if k > ns}
        self.last_ns = ns
        self._on_complete(ns, msgs)
