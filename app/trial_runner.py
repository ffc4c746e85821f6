"""Running independent headless trials over worker processes, with a progress bar.

The assessments (`assess catch`, `assess contact`) hand their trials here. Every trial is
seeded by its own arguments, so the rows do not depend on the number of workers; they come
back in the order of the jobs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from tqdm import tqdm


def run_trials(
    trial: Callable[[tuple], dict[str, Any]],
    jobs: Sequence[tuple],
    workers: int,
    desc: str,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """``trial(job)`` for every job (a module-level function, so it can be sent to a worker)."""
    rows: list[dict[str, Any]] = []
    with tqdm(total=len(jobs), desc=desc, disable=not progress) as bar:
        if workers > 1:
            with ProcessPoolExecutor(workers) as pool:
                for row in pool.map(trial, jobs, chunksize=2):
                    rows.append(row)
                    bar.update()
        else:
            for job in jobs:
                rows.append(trial(job))
                bar.update()
    return rows
