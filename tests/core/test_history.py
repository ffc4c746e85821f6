"""`TelemetryHistory` reads as the deque with ``maxlen`` it replaces, before and after it wraps."""

from __future__ import annotations

import collections

import numpy as np
import pytest

from app.core.history import TelemetryHistory


@pytest.mark.parametrize("appended", [0, 1, 4, 5, 6, 13])
def test_the_ring_reads_as_a_bounded_deque(appended: int) -> None:
    ring, deque = TelemetryHistory(5, 3), collections.deque(maxlen=5)
    for k in range(appended):
        row = (0.5 * k, -float(k), k / 3.0)
        ring.append(row)
        deque.append(row)
    assert len(ring) == len(deque) and bool(ring) == bool(deque)
    assert list(ring) == list(deque)
    expected = np.array(deque) if deque else np.zeros((0, 3))
    np.testing.assert_array_equal(ring.array(), expected)
    np.testing.assert_array_equal(np.array(ring), expected)
    for index in range(-len(deque), len(deque)):
        assert ring[index] == deque[index]
    with pytest.raises(IndexError):
        ring[len(deque)]


def test_a_cleared_ring_starts_again_and_copies_are_its_own() -> None:
    ring = TelemetryHistory(3, 2)
    for k in range(7):
        ring.append((k, 2 * k))
    rows = ring.array()
    ring.clear()
    assert len(ring) == 0 and not ring and ring.array().shape == (0, 2)
    ring.append((9.0, 8.0))
    assert list(ring) == [(9.0, 8.0)] and ring[-1] == (9.0, 8.0)
    np.testing.assert_array_equal(rows, [[4, 8], [5, 10], [6, 12]])  # unchanged by the ring
    with pytest.raises(ValueError):
        TelemetryHistory(0, 2)
