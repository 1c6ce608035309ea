"""core.lockstep: which sample each input gives a cycle, and when a cycle may run."""

import pytest

from tablis_teleop.core.lockstep import (
    Exact,
    Inbox,
    Latest,
    LockstepStall,
    Released,
    Waiting,
    cycle_dt_s,
    grid_floor,
)
from tablis_teleop.core.network.profiles import Direction, LinkProfile, PerDirection
from tablis_teleop.core.network.sim_link import SimLink

P = 2_000_000  # 2 ms


def test_cycle_dt_is_the_stamp_difference_clamped_to_half_and_max_periods():
    assert cycle_dt_s(10 * P, None, P) == 0.002
    assert cycle_dt_s(11 * P, 10 * P, P) == 0.002  # exactly the literal (integer / 1e9)
    assert cycle_dt_s(10 * P + 1, 10 * P, P) == 0.001
    assert cycle_dt_s(100 * P, 10 * P, P, max_periods=5.0) == 0.010


def test_grid_floor_and_exact_stamps():
    assert grid_floor(5 * P + 3, P) == 5 * P
    assert Exact(P).stamp_for(7 * P) == 7 * P
    assert Exact(P, lag_ns=P).stamp_for(7 * P) == 6 * P
    assert Exact(2 * P).stamp_for(7 * P) == 6 * P  # a producer at half the rate
    with pytest.raises(ValueError):
        Exact(0)


def _inbox():
    return Inbox(
        "sensors", {"sensors": Exact(P), "command": Exact(P), "feedback": Exact(P, lag_ns=P)}
    )


def test_a_cycle_runs_only_with_every_input_of_its_stamp():
    inbox = _inbox()
    inbox.put("sensors", 0, "s0")
    assert list(inbox.cycles()) == []
    assert inbox.waiting == Waiting("command", 0)
    inbox.put("command", 0, "c0")
    (cycle,) = inbox.cycles()
    # The first cycle has no previous one: its feedback is None, not waited for.
    assert cycle.t_ns == 0 and cycle.inputs == {"sensors": "s0", "command": "c0", "feedback": None}
    inbox.put("sensors", P, "s1")
    inbox.put("command", P, "c1")
    assert list(inbox.cycles()) == []
    assert inbox.waiting == Waiting("feedback", 0)
    inbox.put("feedback", 0, "f0")
    (cycle,) = inbox.cycles()
    assert cycle.inputs == {"sensors": "s1", "command": "c1", "feedback": "f0"}
    assert inbox.waiting is None


def test_an_older_sample_never_stands_in_for_a_late_one():
    inbox = _inbox()
    for k in range(3):
        inbox.put("sensors", k * P, f"s{k}")
    inbox.put("command", 0, "c0")
    inbox.put("command", 2 * P, "c2")  # c1 is late
    assert [c.t_ns for c in inbox.cycles()] == [0]
    assert inbox.waiting == Waiting("command", P)
    inbox.put("feedback", 0, "f0")
    inbox.put("command", P, "c1")
    inbox.put("feedback", P, "f1")
    assert [(c.t_ns, c.inputs["command"]) for c in inbox.cycles()] == [(P, "c1"), (2 * P, "c2")]


def test_arrival_order_does_not_change_the_cycles():
    # Each producer publishes in stamp order over a reliable stream; how the
    # streams interleave is up to the transport and must not matter.
    primary = [("sensors", k * P, f"s{k}") for k in range(4)]
    others = [("command", k * P, f"c{k}") for k in range(4)]
    others += [("feedback", k * P, f"f{k}") for k in range(4)]
    runs = []
    for order in (primary + others, others + primary,
                  sorted(primary + others, key=lambda s: (s[1], s[0]))):  # fmt: skip
        inbox = _inbox()
        got = []
        for name, stamp, value in order:
            inbox.put(name, stamp, value)
            got += [(c.t_ns, tuple(sorted(c.inputs.items()))) for c in inbox.cycles()]
        runs.append(got)
    assert runs[0] == runs[1] == runs[2]
    assert len(runs[0]) == 4


def test_repeated_and_stale_primary_samples():
    inbox = Inbox("x", {"x": Exact(P)})
    inbox.put("x", 0, "a")
    inbox.put("x", P, "b")
    assert [c.t_ns for c in inbox.cycles()] == [0, P]
    inbox.put("x", P, "b again")
    (repeat,) = inbox.cycles()
    assert repeat.repeat and repeat.t_ns == P
    inbox.put("x", 0, "old")
    assert list(inbox.cycles()) == [] and inbox.stale == 1


def test_latest_never_waits_and_gives_the_newest():
    inbox = Inbox("x", {"x": Latest(), "y": Latest()})
    inbox.put("x", 5, "x5")
    (cycle,) = inbox.cycles()
    assert cycle.inputs == {"x": "x5", "y": None}
    inbox.put("y", 1, "y1")
    inbox.put("y", 3, "y3")
    inbox.put("x", 9, "x9")
    (cycle,) = inbox.cycles()
    assert cycle.inputs == {"x": "x9", "y": "y3"}
    assert inbox.latest("y") == "y3"


def test_latest_takes_a_sample_stamped_earlier_than_the_newest_as_received():
    # A restarted producer (its stamps start over): the newest received is used, and the
    # consumer judges the stamp; it used to leave nothing held and the cycle raised KeyError.
    inbox = Inbox("x", {"x": Latest(), "y": Latest()})
    inbox.put("y", 20, "y20")
    inbox.put("y", 10, "y10")
    assert inbox.latest("y") == "y10"
    inbox.put("x", 5, "x5")
    (cycle,) = inbox.cycles()
    assert cycle.inputs == {"x": "x5", "y": "y10"}
    inbox.put("y", 10, "y10 again")  # a repeat of the held stamp: the first copy counts
    assert inbox.latest("y") == "y10"


def _delayed_link(delay_ms: float, jitter_ms: float = 0.0) -> SimLink:
    profile = LinkProfile(
        name="t", delay_ms=PerDirection(delay_ms, delay_ms), jitter_ms=jitter_ms,
        distribution="normal" if jitter_ms else "none",
    )  # fmt: skip
    return SimLink(profile, seed=3, direction=Direction.FORWARD, stream="/m", sender_period_ns=P)


def test_a_released_input_is_the_newest_the_link_delivered_by_t():
    inbox = Inbox("clock", {"clock": Exact(P), "remote": Released(_delayed_link(10.0))})
    # Lookahead: with a 10 ms link the first cycles need no remote sample at all.
    for k in range(5):
        inbox.put("clock", k * P, None)
    assert [c.inputs["remote"] for c in inbox.cycles()] == [None] * 5
    inbox.put("clock", 5 * P, None)
    assert list(inbox.cycles()) == []
    assert inbox.waiting.input == "remote"
    for k in range(4):
        inbox.put("remote", k * P, f"m{k}")
    cycles = list(inbox.cycles())
    # Cycle 10 ms sees the sample sent at 0 (delay exactly 10 ms); then it waits again.
    assert [(c.t_ns, c.inputs["remote"]) for c in cycles] == [(5 * P, "m0")]
    inbox.put("clock", 6 * P, None)
    inbox.put("clock", 7 * P, None)
    assert [c.inputs["remote"] for c in inbox.cycles()] == ["m1", "m2"]


def test_released_inputs_are_the_same_whatever_the_arrival_timing():
    def run(batch: int) -> list:
        link = _delayed_link(3.0, jitter_ms=1.0)
        inbox = Inbox("clock", {"clock": Exact(P), "remote": Released(link)})
        got, sent = [], 0
        for k in range(200):
            inbox.put("clock", k * P, None)
            while sent <= k + batch and sent < 200:  # the sender runs ahead by ``batch``
                inbox.put("remote", sent * P, sent)
                sent += 1
                got += [(c.t_ns, c.inputs["remote"]) for c in inbox.cycles()]
            got += [(c.t_ns, c.inputs["remote"]) for c in inbox.cycles()]
        return got

    assert run(0) == run(1) == run(7)
    assert len(run(0)) == 200


def test_stall_error_names_stage_topic_and_stamp():
    error = LockstepStall("slave_stabilizer", "/slave/whole_body_command", 1_234_000_000, 61.0)
    assert str(error) == (
        "lockstep stall: slave_stabilizer waited 61.0 s for /slave/whole_body_command "
        "stamped 1.234 s (deadlock guard)"
    )
