"""Computations off the tick (``dualtip.supervisor.tick.offload``): on a virtual clock computed
between ticks or when due, in a helper process on the wall clock; the result and the
exception are a direct call's either way."""

import os

import pytest
from dualtip.supervisor.estimation.sphere_fit import FitRefused, Refusal
from dualtip.supervisor.tick.offload import Offload, ticks_for


def refuse(detail: str):
    raise FitRefused(Refusal.Y0_ILL_DETERMINED, detail)


def taken(offload: Offload, job) -> object:
    """Poll ``job`` as the due ticks would, between them letting the offload idle."""
    while not offload.ready(job):
        offload.idle()
    return job.result()


@pytest.mark.parametrize(("latency", "dt", "ticks"), [(0.02, 1e-3, 20), (0.02, 2.5e-4, 80),
                                                      (1e-4, 1e-3, 1)],
                         ids=["1kHz", "4kHz", "under-a-tick"])
def test_the_latency_in_ticks(latency, dt, ticks):
    assert ticks_for(latency, dt) == ticks


def test_on_a_virtual_clock_a_job_is_computed_between_ticks():
    offload = Offload()
    job = offload.submit(divmod, 7, 2)
    assert not job.done, "submitting computes nothing on the tick"
    offload.idle()
    assert job.done and offload.ready(job) and job.result() == (3, 1)


def test_on_a_virtual_clock_a_job_not_yet_computed_is_computed_when_due():
    offload = Offload()
    first, second = offload.submit(pow, 2, 10), offload.submit(pow, 3, 2)
    assert offload.ready(second) and second.result() == 9
    assert first.done and first.result() == 1024, "computed in order"
    assert offload.late == 0, "a virtual clock never waits"


def test_a_jobs_exception_is_raised_when_it_is_taken():
    offload = Offload()
    job = offload.submit(refuse, "three points on a line")
    offload.idle()
    assert offload.ready(job)
    with pytest.raises(FitRefused, match="three points on a line"):
        job.result()


def test_in_a_helper_process_the_result_and_the_refusal_come_back_intact():
    offload = Offload()
    with offload.serving(helper=True):
        assert offload.helper
        job = offload.submit(divmod, 7, 2)
        refused = offload.submit(refuse, "collinear")
        here = offload.submit(lambda: "not sent")  # a lambda cannot be pickled: computed here
        offload.idle()
        assert job.sent and refused.sent and not here.sent and here.done
        assert taken(offload, job) == (3, 1)
        with pytest.raises(FitRefused) as caught:
            taken(offload, refused)
        refusal = caught.value
        assert (refusal.reason, refusal.detail) == (Refusal.Y0_ILL_DETERMINED, "collinear")
        assert offload.ready(here) and here.result() == "not sent"
    assert not offload.helper, "the helper stops with the loop"


def test_a_call_that_fails_to_pickle_part_way_leaves_the_next_one_intact():
    """The run's one pickler: a call refused after an array went out of band (its buffer
    kept, its memo filled) must not leak into the next call sent."""
    import numpy as np

    offload = Offload()
    with offload.serving(helper=True):
        refused = offload.submit(np.stack, [np.arange(4.0), lambda: None])  # not importable
        offload.idle()
        assert refused.done and not refused.sent
        samples = np.arange(6.0).reshape(2, 3)
        job = offload.submit(np.sum, samples)
        assert taken(offload, job) == 15.0 and job.sent
        again = offload.submit(np.concatenate, [samples, samples])  # twice: one memo entry
        np.testing.assert_array_equal(taken(offload, again), np.vstack([samples, samples]))
        assert again.sent


@pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="no SCHED_BATCH on this platform")
def test_the_helper_is_a_batch_task_that_a_send_does_not_let_preempt_the_loop():
    offload = Offload()
    with offload.serving(helper=True):
        assert taken(offload, offload.submit(divmod, 7, 2)) == (3, 1)  # it has started
        assert os.sched_getscheduler(offload._process.pid) == os.SCHED_BATCH
    assert os.sched_getscheduler(0) != os.SCHED_BATCH, "the loop's own policy is untouched"


def test_a_helper_that_died_is_replaced_by_the_loops_thread():
    offload = Offload()
    with offload.serving(helper=True):
        offload._process.kill()
        offload._process.join()
        job = offload.submit(divmod, 9, 4)
        offload.idle()
        assert taken(offload, job) == (2, 1)
        assert not offload.helper


@pytest.mark.parametrize(("mine", "cores", "helper"), [({3}, 4, {0, 1, 2}), ({0, 1}, 2, None),
                                                     ({0}, 1, None)],
                         ids=["pinned", "unpinned", "one-core"])
def test_the_helper_runs_off_the_pinned_loops_core(monkeypatch, mine, cores, helper):
    import os

    from dualtip.supervisor.tick.realtime import other_cores

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(mine))
    monkeypatch.setattr(os, "cpu_count", lambda: cores)
    assert other_cores() == helper


class Recorded:
    """The loop's end of the helper's socket, recording what each send is handed."""

    def __init__(self, conn):
        self.conn, self.sent = conn, []

    def send_bytes(self, data):
        self.sent.append(data)
        self.conn.send_bytes(data)

    def __getattr__(self, name):
        return getattr(self.conn, name)


def sent_per_idle(offload: Offload, job, spare: float = float("inf")) -> list[list]:
    """Idle until ``job`` is sent; what each idle that sent something handed the socket."""
    recorded = offload._conn = Recorded(offload._conn)
    idles = []
    for _ in range(10**7):  # the helper reads once it has imported the fits
        if job.sent:
            break
        before = len(recorded.sent)
        offload.idle(spare)
        if not job.sent:
            assert not offload.ready(job), "due while still being sent: late"
        if len(recorded.sent) > before:
            idles.append(recorded.sent[before:])
    return idles


def test_a_large_job_goes_to_the_helper_a_chunk_an_idle_and_comes_back_intact():
    import numpy as np
    from dualtip.supervisor.tick.offload import CHUNK

    samples = np.arange(3 * CHUNK // 8, dtype=float)  # 3 chunks and a bit of pickling
    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(np.sum, samples)
        idles = sent_per_idle(offload, job)
        assert len(idles) == 4 and all(sum(map(len, idle)) <= CHUNK for idle in idles)
        assert offload.late >= 3, "due on each idle it was still being sent"
        assert taken(offload, job) == samples.sum()


def test_a_send_copies_no_more_than_the_sample():
    """The array goes as views of its own memory, and the rest is the call's few bytes."""
    import numpy as np

    samples = np.random.default_rng(1).normal(size=(9000, 3))
    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(np.sum, samples)
        pieces = [piece for idle in sent_per_idle(offload, job) for piece in idle]
        assert all(isinstance(piece, memoryview) for piece in pieces)
        of_samples = [piece for piece in pieces
                      if np.shares_memory(np.frombuffer(piece, dtype=np.uint8), samples)]
        assert sum(map(len, of_samples)) == samples.nbytes
        assert sum(map(len, pieces)) - samples.nbytes < 512
        assert taken(offload, job) == samples.sum()


def test_an_idle_without_time_left_puts_the_send_off_a_few_times_at_most():
    from dualtip.supervisor.tick.offload import MAX_DEFER, SEND_MARGIN

    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(divmod, 7, 2)
        recorded = offload._conn = Recorded(offload._conn)
        for _ in range(MAX_DEFER):
            offload.idle(0.5 * SEND_MARGIN)  # after a phase entry's tick: no time left
        assert offload._partial is None and not recorded.sent, "not even pickled"
        offload.idle(0.5 * SEND_MARGIN)
        assert offload._partial is not None, "put off enough: one step (the pickling)"
        for _ in range(10**7):
            if job.sent:
                break
            offload.idle(0.5 * SEND_MARGIN)
        assert job.sent and taken(offload, job) == (3, 1)


def test_a_jobs_pickling_waits_for_an_idle_with_room_for_it():
    """Time left, but less than ``PICKLE_TIME`` (after a phase entry's long tick): the
    pickling, one step that cannot be cut, is put off rather than begun into the deadline;
    an idle with room for it begins it."""
    from dualtip.supervisor.tick.offload import MAX_DEFER, PICKLE_TIME, SEND_MARGIN

    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(divmod, 7, 2)
        recorded = offload._conn = Recorded(offload._conn)
        short = SEND_MARGIN + 0.5 * PICKLE_TIME  # some time for sends, not for a pickling
        offload.idle(short)
        assert offload._partial is None and not recorded.sent and offload._deferred == 1
        offload.idle()  # a period with room: pickled and sent
        assert job.sent and offload._deferred == 0 and taken(offload, job) == (3, 1)
        late = offload.submit(divmod, 9, 4)
        for _ in range(MAX_DEFER):
            offload.idle(short)
        assert not late.sent and offload._partial is None
        offload.idle(short)  # put off enough: pickled whatever is left
        assert late.sent or offload._partial is not None
        assert taken(offload, late) == (2, 1)


def test_a_job_not_yet_sent_is_late_not_computed_on_the_tick():
    """With a helper, a job its idles put off is awaited like one being sent: computing it
    on the tick that asks would hold that tick for the whole fit."""
    from dualtip.supervisor.tick.offload import SEND_MARGIN

    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(divmod, 7, 2)
        offload.idle(0.5 * SEND_MARGIN)  # no time left: put off
        assert not offload.ready(job) and not job.done and offload.late == 1
        assert taken(offload, job) == (3, 1) and job.sent


def test_a_send_waits_for_room_in_the_helpers_socket():
    class Full:
        def poll(self, timeout):
            return []

    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(divmod, 7, 2)
        poller, offload._poller = offload._poller, Full()
        recorded = offload._conn = Recorded(offload._conn)
        from dualtip.supervisor.tick.offload import MAX_DEFER

        for _ in range(MAX_DEFER + 2):
            offload.idle()
        assert not recorded.sent and not job.sent, "nothing sent, the loop not held"
        assert offload._deferred == 0, "a busy helper is not a lack of time: nothing forced"
        offload._poller = poller
        assert taken(offload, job) == (3, 1)


def test_a_job_half_sent_to_a_helper_that_died_is_computed_here():
    import numpy as np
    from dualtip.supervisor.tick.offload import CHUNK

    offload = Offload()
    with offload.serving(helper=True):
        job = offload.submit(np.sum, np.ones(CHUNK // 4))
        offload.idle()
        assert not job.sent
        offload._process.kill()
        offload._process.join()
        offload._lost()
        assert offload.ready(job) and job.result() == CHUNK // 4
