"""The seeded fault model: each impairment does what it says, repeatably."""

from __future__ import annotations

import pytest

from protocol.faults import FaultConfig, FaultModel, directional_models

DATA = bytes(range(64))


def run(model: FaultModel, n: int = 2000, dt: float = 0.01) -> list[list[tuple[float, bytes]]]:
    return [model.process(DATA, i * dt) for i in range(n)]


def test_clean_model_delivers_everything_at_once() -> None:
    """With no impairments each datagram is delivered once, unchanged, immediately."""
    out = run(FaultModel(), 100)
    assert all(o == [(i * 0.01, DATA)] for i, o in enumerate(out))
    assert FaultModel().counts().seen == 0


def test_same_seed_same_faults() -> None:
    """Two models with the same seed and config make identical decisions; another seed differs."""
    cfg = FaultConfig(drop=0.2, jitter_s=0.005, duplicate=0.1, reorder=0.1, corrupt=0.1)
    assert run(FaultModel(cfg, 5)) == run(FaultModel(cfg, 5))
    assert run(FaultModel(cfg, 5)) != run(FaultModel(cfg, 6))


def test_drop_rate() -> None:
    """drop=0.2 loses about a fifth of 2000 datagrams, and counts them."""
    m = FaultModel(FaultConfig(drop=0.2), 1)
    out = run(m)
    lost = sum(1 for o in out if not o)
    assert 320 <= lost <= 480
    assert m.counts().dropped == lost and m.counts().seen == 2000


def test_duplicate_makes_two_copies() -> None:
    """duplicate=1 delivers every datagram twice."""
    m = FaultModel(FaultConfig(duplicate=1.0), 1)
    assert all(len(o) == 2 and o[0][1] == o[1][1] == DATA for o in run(m, 50))
    assert m.counts().delivered == 100


def test_delay_and_jitter_bounds() -> None:
    """Delivery is delay +/- jitter after the offer, never before the offer."""
    m = FaultModel(FaultConfig(delay_s=0.02, jitter_s=0.005), 3)
    delays = [o[0][0] - i * 0.01 for i, o in enumerate(run(m, 500))]
    assert min(delays) >= 0.015 - 1e-12 and max(delays) <= 0.025 + 1e-12
    assert max(delays) - min(delays) > 0.008  # jitter actually varies
    big_jitter = FaultModel(FaultConfig(delay_s=0.001, jitter_s=0.05), 3)
    assert all(o[0][0] >= i * 0.01 for i, o in enumerate(run(big_jitter, 500)))


def test_reorder_holds_back() -> None:
    """A reordered datagram is held reorder_s longer, so a later one overtakes it."""
    m = FaultModel(FaultConfig(reorder=0.5, reorder_s=0.05), 2)
    out = run(m, 200)
    held = [o[0][0] - i * 0.01 for i, o in enumerate(out)]
    assert set(round(h, 9) for h in held) == {0.0, 0.05}
    assert m.counts().reordered == sum(1 for h in held if h > 0)


def test_corrupt_flips_bits() -> None:
    """corrupt=1 changes every copy by 1 to 3 bits, keeping its length."""
    m = FaultModel(FaultConfig(corrupt=1.0), 4)
    for o in run(m, 200):
        ((_, d),) = o
        assert len(d) == len(DATA)
        flipped = sum(bin(a ^ b).count("1") for a, b in zip(d, DATA, strict=True))
        assert 1 <= flipped <= 3


def test_blackout_drops_until_time() -> None:
    """blackout(until) drops everything offered before ``until``, then traffic resumes."""
    m = FaultModel()
    m.blackout(1.0)
    assert m.process(DATA, 0.5) == [] and m.process(DATA, 1.0) == [(1.0, DATA)]
    assert m.counts().blacked_out == 1


def test_directions_are_independent() -> None:
    """The two directions get different random streams from one seed."""
    cfg = FaultConfig(drop=0.5)
    c2s, s2c = directional_models(cfg, cfg, 1)
    assert run(c2s, 100) != run(s2c, 100)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"drop": 1.5},
        {"corrupt": -0.1},
        {"delay_s": -1.0},
        {"jitter_s": float("nan")},
        {"reorder_s": 61.0},
    ],
)
def test_config_validated(kwargs: dict[str, float]) -> None:
    """Probabilities outside [0, 1] and bad times are refused when the config is made."""
    with pytest.raises(ValueError):
        FaultConfig(**kwargs)
