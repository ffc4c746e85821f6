"""A task's per-step telemetry history in one preallocated array (a ring of rows).

The plots read a task's whole history ten times a second (`app.runtime.frames`); a deque
of tuples is turned into an array element by element (2.6 ms for 10 s of 500 Hz steps of
six numbers, measured), this ring by one copy of its rows (10 µs). It holds the newest
``capacity`` rows; the oldest are overwritten (as a deque with ``maxlen``). Reading is the
deque's: ``len``, ``history[-1]``, iteration (rows as tuples of floats, oldest first),
``clear``; ``np.array(history)`` gives the (rows, columns) array oldest first.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np


class TelemetryHistory:
    """The newest ``capacity`` rows of ``columns`` floats each, oldest first."""

    def __init__(self, capacity: int, columns: int) -> None:
        if capacity < 1 or columns < 1:
            raise ValueError(f"need a positive capacity and columns, got {capacity}, {columns}")
        self._rows = np.zeros((capacity, columns))
        self._next = 0  # the row the next append writes
        self._count = 0

    @property
    def capacity(self) -> int:
        return len(self._rows)

    def append(self, row: Sequence[float]) -> None:
        self._rows[self._next] = row
        self._next = (self._next + 1) % len(self._rows)
        self._count = min(self._count + 1, len(self._rows))

    def clear(self) -> None:
        self._next = self._count = 0

    def __len__(self) -> int:
        return self._count

    def __getitem__(self, index: int) -> tuple[float, ...]:
        """Row ``index`` (0 the oldest, -1 the newest) as a tuple of floats."""
        if not -self._count <= index < self._count:
            raise IndexError(f"history index {index} out of range ({self._count} rows)")
        start = self._next - self._count
        return tuple(self._rows[(start + index % self._count) % len(self._rows)].tolist())

    def __iter__(self) -> Iterator[tuple[float, ...]]:
        return iter([tuple(row) for row in self.array().tolist()])

    def array(self) -> np.ndarray:
        """The rows oldest first, (len, columns): a copy."""
        if self._count < len(self._rows):
            return self._rows[: self._count].copy()
        return np.concatenate([self._rows[self._next :], self._rows[: self._next]])

    def __array__(self, dtype: np.dtype | None = None, copy: bool | None = None) -> np.ndarray:
        rows = self.array()
        return rows if dtype is None else rows.astype(dtype)
