"""bench.loopback_legs joins the two daemons' trace rows into legs that add up to the round trip."""

from __future__ import annotations

import pytest

from bench.loopback_legs import join, summarize


def _rows(ref_after_sendto: bool) -> tuple[list[list[object]], list[list[object]]]:
    woke, stamped, built, sent = 10.0, 10.002, 10.0022, 10.0023
    r_kernel, r_rx, r_called, r_sent = 10.00222, 10.0025, 10.0030, 10.0031
    m_kernel, m_rx = 10.00305, 10.0034
    ref = sent if ref_after_sendto else stamped
    mas = [
        ["mas_tx", 5, woke, stamped, built, sent],
        ["mas_rx", -1, m_kernel, m_rx, (m_rx - ref) * 1e3],
        ["mas_rx", -1, None, 11.0, 0.5],  # an answer with no matching packet: ignored
    ]
    rcs = [["rcs_rx", 5, stamped, r_kernel, r_rx, r_called, r_sent]]
    return mas, rcs


@pytest.mark.parametrize("after_sendto", [False, True])
def test_legs_add_up_to_the_stamp_to_answer_time(after_sendto: bool) -> None:
    """Each leg is the difference of consecutive stamps; together they make stamp_to_answer,
    and rtt (whichever time the MAS counted from) is matched to the right packet."""
    mas, rcs = _rows(after_sendto)
    legs = join(mas, rcs)
    assert legs["rtt"] and len(legs["rtt"]) == 1
    parts = ("mas_build", "mas_deliver", "rcs_wakeup", "rcs_decide", "rcs_deliver", "mas_wakeup")
    assert sum(legs[k][0] for k in parts) == pytest.approx(legs["stamp_to_answer"][0])
    assert legs["rcs_decide"][0] == pytest.approx(0.5)
    want = "sendto_to_answer" if after_sendto else "stamp_to_answer"
    assert legs["rtt"][0] == pytest.approx(legs[want][0])
    assert summarize(legs)["packets"] == 1
