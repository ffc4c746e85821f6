"""One worker process of the server's own, for headless runs a button starts (the
side-by-side views): spawned at the first call, kept for the next. Two
headless trials of CPU each, which on the server's own interpreter took the GIL from the
viser loop and the physics thread (issue 16's 32-client run). A worker that dies is
replaced at the next call."""

from __future__ import annotations

import concurrent.futures
import concurrent.futures.process
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from typing import Any


class WorkerProcess:
    """One spawned worker process running module-level functions, one call at a time."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None

    def _pool_now(self) -> concurrent.futures.ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:  # spawn: the server's threads must not be forked
                context = multiprocessing.get_context("spawn")
                self._pool = concurrent.futures.ProcessPoolExecutor(1, mp_context=context)
            return self._pool

    def map(self, function: Callable[..., Any], calls: Sequence[tuple]) -> list[Any]:
        """``function(*arguments)`` for each call, in the worker, in order (waits for them);
        ``function`` is a module-level function (it is sent to the worker by name)."""
        pool = self._pool_now()
        try:
            futures = [pool.submit(function, *arguments) for arguments in calls]
            return [future.result() for future in futures]
        except concurrent.futures.process.BrokenProcessPool:
            with self._lock:
                if self._pool is pool:
                    self._pool = None
            raise RuntimeError("the replay process died; press the button again") from None

    def worker_pid(self) -> int:
        """The worker's process id (starting it if none runs)."""
        return self._pool_now().submit(os.getpid).result()

    def close(self) -> None:
        """Stop the worker (after the call it runs, if any); the next call starts one."""
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
