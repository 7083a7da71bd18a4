"""bench/envelope_bench.py reports what the envelope adds to the MAS cycle; the reason codes
are documented where the console engineer and the protocol reader look for them."""

from pathlib import Path

from bench.envelope_bench import run
from mas.safety import EnvelopeReason
from protocol.messages import Envelope

DOCS = Path(__file__).resolve().parents[2] / "docs" / "envelope.md"


def test_bench_reports_added_cycle_time():
    """run() gives the envelope's own per-cycle time (wall and CPU) and the on/off call times."""
    out = run(scenarios=("steep-descent",), modes=("none",))
    assert out["cycles"] > 0
    for key in ("envelope_added_ms", "envelope_added_cpu_ms"):
        assert 0.0 < out[key]["p50"] <= out[key]["p99"]
    assert out["motor_output_us"]["on"]["p50"] > out["motor_output_us"]["off"]["p50"] > 0


def test_every_reason_code_is_documented():
    """Each EnvelopeReason (code and label) appears in the Envelope docstring and the docs."""
    doc = Envelope.__doc__ or ""
    text = DOCS.read_text()
    for r in EnvelopeReason:
        assert f"{r.value} {r.label}" in doc, r
        assert f"| {r.value} | `{r.label}` |" in text, r
