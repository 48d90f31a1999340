"""``dualtip.supervisor.bench.sweep``: a bench's trials give the same results on every backend,
and a trial whose worker dies is run again or reported lost, never dropped."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from dualtip.supervisor.bench.guide import guide_bench
from dualtip.supervisor.bench.sweep import Lost, run_trials
from dualtip.supervisor.cli.main import main


def _draws(seed: int, n: int) -> list[float]:
    return np.random.default_rng(seed).normal(size=n).tolist()


def _dies_for(seed: int, doomed: int) -> int:
    if seed == doomed:
        os._exit(3)  # the worker process dies, as a crash in native code would kill it
    return seed * seed


def _dies_once(seed: int, marker: str) -> int:
    path = Path(marker)
    if seed == 1 and not path.exists():
        path.write_text("died")
        os._exit(3)
    return seed + 100


def _raises(seed: int) -> int:
    if seed == 2:
        raise ValueError("no such sphere")
    return seed


JOBS = [(seed, 4) for seed in range(5)]
EXPECTED = [_draws(*job) for job in JOBS]


def test_in_process_and_process_pool_give_the_same_results_in_the_jobs_order():
    assert run_trials(_draws, JOBS, workers=1) == EXPECTED
    assert run_trials(_draws, JOBS, workers=2) == EXPECTED


def test_a_trial_whose_worker_always_dies_is_reported_lost_and_the_others_return():
    results = run_trials(_dies_for, [(seed, 2) for seed in range(4)], workers=2)
    assert [r for r in results if not isinstance(r, Lost)] == [0, 1, 9]
    lost = results[2]
    assert isinstance(lost, Lost) and lost.index == 2
    assert "died 3 times" in lost.reason


def test_a_trial_whose_worker_died_once_is_run_again(tmp_path):
    marker = str(tmp_path / "died")
    assert run_trials(_dies_once, [(seed, marker) for seed in range(3)], workers=2) == [
        100, 101, 102]
    assert Path(marker).read_text() == "died"


def test_a_trial_that_raises_is_lost_with_its_error_at_once():
    results = run_trials(_raises, [(seed,) for seed in range(3)], workers=1)
    assert results[:2] == [0, 1]
    assert results[2] == Lost(2, "raised ValueError: no such sphere")


def test_a_scheduler_without_dask_installed_is_one_line_and_exit_2(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["bench", "guide", "--tip", "I", "--trials", "1",
                 "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scheduler" in err[0] and "dualtip[dask]" in err[0]


def test_the_guide_bench_reports_lost_trials_as_failures(monkeypatch, capsys):
    import dualtip.supervisor.bench.guide as guide

    monkeypatch.setattr(guide, "run_trials",
                        lambda fn, jobs, **kw: [Lost(i, "its worker died") for i in
                                                range(len(jobs))])
    assert main(["bench", "guide", "--tip", "II", "--trials", "3", "--estimator",
                 "known_radius", "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["estimators"]
    assert (row["trials"], row["failures"], row["lost"], row["rms_nm"]) == (3, 3, 3, None)


# -- on Dask: last in the module, so that no process pool forks while its threads run ----


@pytest.fixture(scope="module")
def dask_scheduler():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_a_dask_cluster_gives_the_same_results(dask_scheduler):
    assert run_trials(_draws, JOBS, scheduler=dask_scheduler) == EXPECTED


def test_the_guide_bench_rows_are_identical_in_process_and_on_dask(dask_scheduler):
    sweep = {"tips": ("I",), "n": 6, "d": 0.3e-6, "trials": 2, "estimators": ("known_radius",),
             "seed": 5}
    inline = guide_bench(**sweep, workers=1)
    assert inline == guide_bench(**sweep, scheduler=dask_scheduler)
    assert (inline[0]["trials"], inline[0]["failures"], inline[0]["lost"]) == (2, 0, 0)
