"""What the recorder tells of a run of the node pipeline that does not complete: messages lost,
the node a stall waits for and its inputs, topics still short at a stop, why the loop has not
started. Functions of the Recorder (its counts, covered periods and last stamps) and the period."""
from __future__ import annotations

import time

from kb_common.qos import LOOP_DEPTH
from kb_common.stamps import NS
from kb_common.topics import CLOCK, PUBLISHES, SUBSCRIBES, loop_topics, publisher_of

CATCH_UP_S = 5.0  # s wall the recorder may take at a stop to receive what was published (catch_up)


def lost(recorder, step: int) -> dict:
    """Messages the recorder lost, by topic: periods missing below a stamped topic's newest one,
    or (a headerless topic) fewer than the same node's stamped topic: DDS dropped them (a reader
    more than LOOP_DEPTH messages behind) or had not delivered them yet (an overloaded machine)."""
    r, out = recorder, {}
    for topic, _ in loop_topics():
        if topic in r.covered:
            missing = (r.last_ns[topic] // step + 1 - r.covered[topic]) if topic in r.last_ns else 0
        else:
            sibling = next(t for t, _ in PUBLISHES[publisher_of(topic)] if t in r.covered)
            missing = r.covered[sibling] - r.counts[topic]
        if missing > 0:
            out[topic] = missing
    return out


def stall_message(recorder, step: int) -> str:
    """Why the loop stopped: messages the recorder lost, or the node whose output for the period is
    missing and the inputs it waits for."""
    missing_msgs = lost(recorder, step)
    if missing_msgs:
        return (f"the recorder lost {', '.join(f'{n} message(s) of {t}' for t, n in missing_msgs.items())}, and "
                "the loop stalled: DDS did not deliver them (it drops what a reader falls more than "
                f"{LOOP_DEPTH} messages behind on, and delivers late on an overloaded machine); the bag is "
                "incomplete")
    last = {t: recorder.last_ns.get(t, -1) for t, _ in loop_topics() if t in recorder.covered}
    newest = max(last.values())
    behind = [t for t in last if last[t] < newest]
    topic, at = (behind[0], newest) if behind else (CLOCK, newest + step)  # all there: the plant's turn
    node = publisher_of(topic)
    wanted = at - step if node == "d2m2_plant" else at  # the plant steps on the previous period's inputs
    waits = [t for t in SUBSCRIBES[node] if last.get(t, -1) < wanted]
    inputs = (f"it waits for {', '.join(waits)}" if waits else
              f"its inputs for that period ({', '.join(SUBSCRIBES[node])}) were all published")
    return f"the loop stalled at t = {at / NS:.3f} s: node {node} published no {topic} for that period; {inputs}"


def lagging(recorder, step: int) -> list:
    """Stamped loop topics the recorder holds to an older period than the newest (by more than
    the one period in progress)."""
    last = recorder.last_ns
    stamped = [t for t, _ in loop_topics() if t in recorder.covered]
    newest = max((last.get(t, -1) for t in stamped), default=-1)
    return [t for t in stamped if last.get(t, -1) < newest - step]


def catch_up(recorder, step: int, say):
    """Before the nodes stop (a signal, a failure): let the recorder receive what they have
    published. Reliable DDS on a starved machine delivers a topic seconds late after a gap
    (found in CI: a topic hundreds of periods short of the rest), and ending its publisher
    first would lose it. A topic still short after CATCH_UP_S is named through say()."""
    deadline = time.monotonic() + CATCH_UP_S
    while lagging(recorder, step) and time.monotonic() < deadline:
        time.sleep(0.05)
    short = lagging(recorder, step)
    if short:
        ends = ", ".join(f"{t} (t = {recorder.last_ns.get(t, -1) / NS:.3f} s)" for t in short)
        say(f"warning: the bag ends early on {ends}: the recorder had not received their last "
            f"periods within {CATCH_UP_S:g} s")


def not_started(recorder, ready, timeout: float) -> str:
    """Why the loop has not started: who has not announced itself ready (kb_common.lockstep)."""
    missing, unmatched = ready.missing(), recorder.unmatched()
    parts = [f"not ready: {', '.join(missing)} (a node is ready once it is active and each of its inputs "
             "is matched with a publisher)"] if missing else []
    if unmatched:
        parts.append(f"kb_recorder has no publisher of {', '.join(unmatched)} "
                     f"(nodes {', '.join(sorted({publisher_of(t) for t in unmatched}))})")
    return f"the loop did not start within {timeout:g} s: " + "; ".join(parts or ["the plant published nothing"])
