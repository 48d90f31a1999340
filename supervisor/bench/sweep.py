"""A benchmark's trials through a ``concurrent.futures`` executor: in this process, on the
machine's cores, or on a Dask cluster.

Every bench builds its list of trial jobs (a module-level function and its arguments, each
job seeded by its own arguments), hands it to `run_trials`, and gets the results back in
the jobs' order, whatever ran them:

- ``--workers 1``: an in-process executor (`InlineExecutor`), no pickling, no start-up;
- ``--workers N`` (default: the machine's cores): a ``ProcessPoolExecutor`` of N processes;
- ``--scheduler ADDRESS``: a Dask ``distributed`` client on that scheduler (the
  ``dualtip[dask]`` extra, imported only then; missing, the bench says so in one line and
  exits 2).

A trial is a pure function of its arguments (its seed among them), so the results are the
same for a seed whatever the backend. A worker that dies (killed, out of memory, a crash in
native code) takes the trials it was running with it: those are run again, each in a fresh
single-process pool, up to ``retries`` times; a trial that still does not come back is
returned as `Lost` with the reason, never dropped. A trial that raises is `Lost` at once
(running it again would raise again).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from dualtip.supervisor.inputs.yaml_lines import InputError
from dualtip.supervisor.registry import describe

__all__ = ["InlineExecutor", "Lost", "add_options", "run_trials"]

RETRIES = 2
"""How many more times a trial whose worker died is run before it is reported lost."""


@dataclass(frozen=True, slots=True)
class Lost:
    """A trial that produced no result: its job's index in the sweep and why."""

    index: int
    reason: str


class InlineExecutor(Executor):
    """A ``concurrent.futures.Executor`` that runs each call at ``submit``, in this process."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # the future carries it, as a pool's would
            future.set_exception(exc)
        return future


def add_options(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` and ``--scheduler ADDRESS`` on a bench's parser."""
    from dualtip.supervisor.cli.main import positive

    parser.add_argument("--workers", type=positive(int), default=None, metavar="N",
                        help="processes running trials on this machine (default: its cores, "
                             f"{os.cpu_count() or 1}; 1: in this process)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the trials on the Dask scheduler at ADDRESS "
                             "(tcp://host:8786; needs the dask extra)")


def _dask_client(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler", None, "", "needs Dask's distributed, which is not "
                         "installed (pip install 'dualtip[dask]')") from None
    return Client(address, set_as_default=False)


def _is_worker_death(exc: BaseException) -> bool:
    """Whether ``exc`` says the worker running the trial died (not the trial's own error)."""
    if isinstance(exc, BrokenProcessPool):
        return True
    return type(exc).__name__ in ("KilledWorker", "CommClosedError", "FutureCancelledError")


def _collect(futures: dict[int, Future], results: list, dead: dict[int, str],
             done: Callable[[int, object], None] | None = None) -> None:
    for index, future in futures.items():
        try:
            results[index] = future.result()
        except BaseException as exc:
            if _is_worker_death(exc):
                dead[index] = describe(exc)
                continue
            results[index] = Lost(index, f"raised {describe(exc)}")
        if done is not None:
            done(index, results[index])


def _submit(executor: Executor, fn: Callable, jobs: Sequence[tuple],
            indices) -> dict[int, Future]:
    return {index: executor.submit(fn, *jobs[index]) for index in indices}


def run_trials(fn: Callable, jobs: Sequence[tuple], *, workers: int | None = None,
               scheduler: str | None = None, retries: int = RETRIES,
               done: Callable[[int, object], None] | None = None) -> list:
    """``[fn(*job) for job in jobs]`` on the chosen backend; a result that never came back
    is a `Lost` (see the module's docstring). ``workers`` None: the machine's cores.
    ``done(index, result)`` is called as each result is collected (progress)."""
    results: list = [None] * len(jobs)
    dead: dict[int, str] = {}
    if scheduler is not None:
        client = _dask_client(scheduler)
        try:
            executor = client.get_executor()
            _collect(_submit(executor, fn, jobs, range(len(jobs))), results, dead, done)
        finally:
            client.close()
        for index, reason in dead.items():  # Dask already retried it on other workers
            results[index] = Lost(index, f"its worker died ({reason})")
            if done is not None:
                done(index, results[index])
        return results
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(jobs) <= 1:
        executor = InlineExecutor()
        _collect(_submit(executor, fn, jobs, range(len(jobs))), results, dead, done)
        return results
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        _collect(_submit(pool, fn, jobs, range(len(jobs))), results, dead, done)
    for _ in range(retries):
        for index in list(dead):
            with ProcessPoolExecutor(max_workers=1) as alone:
                retry: dict[int, str] = {}
                _collect(_submit(alone, fn, jobs, (index,)), results, retry, done)
            if index in retry:
                dead[index] = retry[index]
            else:
                del dead[index]
    for index, reason in dead.items():
        results[index] = Lost(index, f"its worker died {retries + 1} times ({reason})")
        if done is not None:
            done(index, results[index])
    return results
