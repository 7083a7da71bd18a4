"""ArrivalPredictor: when the next datagram of a periodic stream may first arrive."""

from __future__ import annotations

import pytest

from protocol.arrival import ArrivalPredictor

T = 0.02


def test_no_prediction_until_enough_arrivals() -> None:
    """Before min_seen arrivals there is no prediction; then one for the next cycle."""
    p = ArrivalPredictor(T, min_seen=3)
    assert p.next_due() is None
    p.observe(10, 100.0 + 10 * T + 0.003)
    p.observe(11, 100.0 + 11 * T + 0.004)
    assert p.next_due() is None
    p.observe(12, 100.0 + 12 * T + 0.005)
    due = p.next_due()
    assert due is not None
    assert due[0] == 13
    assert due[1] == pytest.approx(100.0 + 13 * T + 0.003)  # the earliest phase seen


def test_the_earliest_phase_of_the_kept_history_counts() -> None:
    """An early arrival sets the prediction until it falls out of the last ``keep`` arrivals."""
    p = ArrivalPredictor(T, keep=4, min_seen=1)
    p.observe(0, 0.001)  # phase 1 ms, the earliest
    for k in range(1, 4):
        p.observe(k, k * T + 0.004)
    due = p.next_due()
    assert due is not None and due[1] == pytest.approx(4 * T + 0.001)
    p.observe(4, 4 * T + 0.004)  # pushes the 1 ms phase out
    due = p.next_due()
    assert due is not None and due[1] == pytest.approx(5 * T + 0.004)


def test_lost_packets_keep_the_phase() -> None:
    """Cycles that never arrived (a gap in the numbers) do not move the prediction."""
    p = ArrivalPredictor(T, min_seen=2)
    p.observe(1, 1 * T + 0.002)
    p.observe(5, 5 * T + 0.002)
    due = p.next_due()
    assert due is not None and due[0] == 6 and due[1] == pytest.approx(6 * T + 0.002)


@pytest.mark.parametrize(
    ("cycle", "offset"),
    [(3, 0.002), (100, 0.012)],  # the counter went back (a restart); the phase jumped by T/2+
)
def test_a_jump_in_the_stream_starts_the_history_again(cycle: int, offset: float) -> None:
    """A restarted sender (cycle numbers go back) or a phase jump of half a period or more
    drops the history: no prediction until min_seen new arrivals."""
    p = ArrivalPredictor(T, min_seen=2)
    for k in range(5, 10):
        p.observe(k, k * T + 0.002)
    p.observe(cycle, cycle * T + offset)
    assert p.resets == 1 and p.next_due() is None
    p.observe(cycle + 1, (cycle + 1) * T + offset)
    due = p.next_due()
    assert due is not None and due[0] == cycle + 2
    assert due[1] == pytest.approx((cycle + 2) * T + offset)


def test_reset_forgets_the_stream() -> None:
    """reset() (the link was lost) leaves no prediction until new arrivals."""
    p = ArrivalPredictor(T, min_seen=1)
    p.observe(1, 0.5)
    p.reset()
    assert p.next_due() is None
    p.observe(1, 0.7)  # the same cycle number again is a new stream, not a restart
    assert p.resets == 0 and p.next_due() is not None


@pytest.mark.parametrize(
    "kwargs", [{"period_s": 0.0}, {"period_s": T, "keep": 0}, {"period_s": T, "min_seen": 0}]
)
def test_bad_arguments_are_refused(kwargs: dict[str, float]) -> None:
    """A non-positive period or an empty history is a programming error: ValueError."""
    with pytest.raises(ValueError):
        ArrivalPredictor(**kwargs)  # type: ignore[arg-type]
