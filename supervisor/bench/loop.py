"""``dualtip bench loop``: what one tick of the supervisor costs, and how well it keeps time.

Two measurements, both on the real supervisor and loop (``dualtip run``'s wiring) at
``--rate``:

1. **Compute time** on a virtual clock (no pacing), ``time.perf_counter_ns()`` around each
   ``Loop.tick()`` (``tick_*``) and the thread's CPU time in it (``tick_cpu_*``: on a
   loaded machine the wall figures include preemption, the CPU ones do not), with the
   garbage collector kept out of the ticks as ``Loop.run`` keeps it. A tick
   includes the rig adapter's ``read``/``move``, the handle's ``position``/``apply_force``,
   the console's ``poll`` (on the simulated rig: the simulated operator's), the
   interlocks, sensing, the phase (couplings, detectors, automation), safety, and — on the
   ticks where an event fires — the machine's transition and the new leaf's plan.

   - ``--rig null`` (``dualtip.plugins.null``: fixed readings, a slowly circling handle): the
     machine is put straight into each of ``NULL_PHASES`` and ticked ``NULL_TICKS`` times
     there (no event fires: the readings hold the phase).
   - ``--rig sim``: the real protocol (``protocols/pick_place.yaml``) from start to
     ``done``, every tick timed. The simulator's own step (the simulated operator, the
     handle's and the world's physics: what ``VirtualClock.wait_until`` runs between
     ticks) is timed apart and reported as ``sim_step_*``; it is not in ``tick_*``.

   ``max_rate_hz``: the highest rate whose period is at least twice the p99 tick.
2. **Period error** on the wall clock (``dualtip.supervisor.tick.loop.WallClock``: sleep to just
before
   the deadline, then spin) for ``--seconds``: ``Loop.run`` itself (gc frozen, overruns
   counted as it counts them, but its fault on consecutive overruns disabled so that the
   run lasts ``--seconds``) on the same rig, its clock wrapped so each wait records how
   late the next tick starts against its ideal start. On the null rig the machine is held
   in the first of ``NULL_PHASES``; on the simulated rig the protocol runs from its start,
   the simulator stepping inside the wait (so its time is part of the period).

``--view`` runs the live view on the bench's runs while it measures them, as ``dualtip run
--view`` does: the view's process serving on ``127.0.0.1:--port`` (its URL on stderr; no
page need be open) and drawing what the run's sampler thread sends it 40 times a second
(``dualtip.supervisor.view.process``). The simulated run is not paced (the view only
watches), so the figures compare with the same bench without ``--view``.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import json
import math
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from dualtip.supervisor.bench import benchmark
from dualtip.supervisor.cli.main import positive
from dualtip.supervisor.run import Run, RunOptions, prepare
from dualtip.supervisor.tick.collector import IdleCollector
from dualtip.supervisor.tick.loop import WallClock
from dualtip.supervisor.tick.pacing import describe_report, thread_is_fifo
from dualtip.supervisor.tick.threads import single_threaded

__all__ = ["LATE", "NULL_PHASES", "NULL_TICKS", "PacedClock", "compute_time", "loop_bench",
           "wall_clock"]

ROOT = Path(__file__).resolve().parents[2]
PROTOCOL = ROOT / "protocols" / "pick_place.yaml"
NULL_TICKS = 5000
"""Ticks timed in each phase on the null rig."""
LATE = 50e-6
"""s: a tick started later than this against its ideal start is blamed on a cause
(``PacedClock.attribute``; issue 17's period target)."""
PREEMPTED = 50e-6
"""s of a period's wall time beyond its CPU time taken for preemption."""
GRIP_FORCE = -100e-9
"""N on each tip while the null rig holds a grasped sphere (beyond ``lost_force``)."""
PULL_OFF_BELOW = 0.2e-6
"""m: how far below the held sphere the null rig's ``z_PO`` lies (Eq. 10's spring acts)."""
NULL_PHASES = ("task1.alignI.explore", "task1.alignII.guided", "task1.pickplace.D")
"""The null rig's phases: Eq. 3 with the guide detector (the heaviest alignment leaf);
Eq. 3 and Eq. 4 on the open-loop piezotube with full-contact detection; Eq. 10 (the spring
branch) with the transport's detectors."""


class PacedClock:
    """A ``Clock`` on the wall clock around a rig's virtual clock.

    ``wait_until(t)`` first lets the virtual clock reach ``t`` (the simulator steps there),
    then waits on a ``WallClock`` for the same instant, and records how late it returned
    (s) in ``late``; ``now()`` is wall time in the virtual clock's time line. The two time
    lines are tied on the first ``wait_until`` (the loop's first tick), so whatever the loop
    does before it (the collector's pass, set-up on a loaded machine) is not counted as
    lateness nor eats the run's ``seconds``. ``pace`` is the wall clock's
    (``dualtip.supervisor.tick.pacing``).

    For each period it also records what the loop did before waiting (``Period``): the wall
    and CPU time of the tick and the collector's pass (``busy``, ``busy_cpu``), the
    simulator's step (``step``), whether a collection ran and whether the supervisor changed
    phase in that tick — what ``attribute`` blames each overrun and each late tick on.
    """

    realtime = True

    def __init__(self, inner, capacity: int, supervisor=None, collections=None):
        self._inner = inner
        self._wall = WallClock()
        self._origin: float | None = None
        self._supervisor = supervisor
        self._collections = collections
        self._phase = None
        self._gc_seen = 0
        self._left = 0.0
        self._left_cpu = 0.0
        self._switches = 0
        self.late = np.zeros(capacity)
        self.busy = np.zeros(capacity)
        self.busy_cpu = np.zeros(capacity)
        self.step = np.zeros(capacity)
        self.ended = np.zeros(capacity)
        self.writes: list[tuple[float, float]] = []
        """Wall times (this clock's) the recorder's writer spent writing (``watch_writer``)."""
        self.collected = np.zeros(capacity, dtype=bool)
        self.entered = np.zeros(capacity, dtype=bool)
        self.switched = np.zeros(capacity, dtype=bool)
        self.phases: list[str] = []
        self.count = 0

    def pace(self, period: float) -> None:
        self._wall.pace(period)

    def report(self) -> dict:
        return self._wall.report()

    def now(self) -> float:
        if self._origin is None:
            return self._inner.now()
        return self._wall.now() - self._origin

    def wait_until(self, t: float) -> None:
        wall, i = self._wall, self.count
        began, began_cpu = wall.now(), time.thread_time()
        self._inner.wait_until(t)
        stepped = wall.now()
        if self._origin is None:
            self._origin = stepped - t
        target = t + self._origin
        wall.wait_until(target)
        left = wall.now()
        if i < len(self.late):
            self.late[i] = left - target
            self.ended[i] = left
            self.busy[i] = began - self._left
            self.busy_cpu[i] = began_cpu - self._left_cpu
            self.step[i] = stepped - began
            self._note(i)
            self.count = i + 1
        self._left, self._left_cpu = wall.now(), time.thread_time()

    def _preempted(self) -> bool:
        """Whether the thread was switched out involuntarily since the last call."""
        switches = resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw
        switched, self._switches = switches != self._switches, switches
        return switched

    def _note(self, i: int) -> None:
        sup, collections = self._supervisor, self._collections
        self.switched[i] = self._preempted()
        if collections is not None:
            seen = collections.collections
            self.collected[i] = seen != self._gc_seen
            self._gc_seen = seen
        if sup is not None:
            phase = sup.phase
            self.entered[i] = phase is not self._phase
            self._phase = phase
            self.phases.append(phase.name)

    def watch_writer(self, recorder) -> None:
        """Note when the loop's thread works for ``recorder`` beyond the copy into its ring
        (``writes``): each time it takes the writer process's answers, each send (pickling
        and sending table rows, asking for a write: between ticks, ``Recorder.idle``), and
        each wait for the ring's room. The process's own writes hold no lock of the loop's;
        what they take of the machine's cores shows as preemption."""
        now = self._wall.now

        def timing(work):
            def timed(*args, **kwargs):
                began = now()
                try:
                    return work(*args, **kwargs)
                finally:
                    self.writes.append((began, now()))
            return timed

        for name in ("_answers", "_serve", "_wait_for_room"):
            setattr(recorder, name, timing(getattr(recorder, name)))

    def _writing(self, n: int) -> np.ndarray:
        """Whether the writer wrote during each of the first ``n`` periods."""
        ended = self.ended[:n]
        began = np.concatenate([[-math.inf], ended[:-1]])
        writing = np.zeros(n, dtype=bool)
        for start, stop in self.writes:
            writing |= (began < stop) & (ended > start)
        return writing

    def attribute(self, period: float, late: float = LATE) -> dict:
        """Blame each overrun and each tick started more than ``late`` s late (the period
        error's tail) on one cause.

        Period ``i`` is tick ``i`` and the collector's pass (``busy``), then the simulator's
        step (``step``), then the wait, which returns ``late[i]`` after tick ``i + 1``'s
        ideal start. An overrun is counted as ``Loop.run`` counts it: tick ``i`` ending after
        the next deadline (``late[i - 1] + busy[i]`` over the period); it is blamed on
        periods ``i - 1`` and ``i``, a late start ``late[i]`` on period ``i``. The cause,
        first that applies: a garbage collection, the recorder's writer writing
        (``watch_writer``), a phase entered in the tick (an event's
        transition and the new leaf's plan), preemption (the thread switched out
        involuntarily in the period, or its tick's wall time ``PREEMPTED`` s above its CPU
        time), the simulator's step over half the period, the tick's own compute over
        half the period (e.g. a guide fit), the loop still behind (the tick before started
        more than ``late`` late: it catches up); else the wake-up (the sleep or the spin
        returned late, the thread not switched out: on a VM, the hypervisor). Returns the
        counts of each cause and the phases they happened in (the first period excluded:
        it starts the time line)."""
        n = self.count
        late_s, busy, cpu, step = (a[:n] for a in (self.late, self.busy, self.busy_cpu,
                                                    self.step))
        collected, entered = self.collected[:n], self.entered[:n]
        writing = self._writing(n)
        preempted = (busy - cpu > PREEMPTED) | self.switched[:n]
        long_step, long_tick = step > 0.5 * period, busy > 0.5 * period
        phases = np.array(self.phases[:n]) if self.phases else np.full(n, "")

        behind = np.concatenate([[False], late_s[:-1] > late])

        def causes(*flags: np.ndarray) -> np.ndarray:
            return np.select(list(flags), ["collection", "recorder", "phase_entry",
                                           "preempted", "sim_step", "tick", "behind"],
                          "wake_up")

        own = causes(collected, writing, entered, preempted, long_step, long_tick, behind)
        pair = causes(collected[1:] | collected[:-1], writing[1:] | writing[:-1],
                      entered[1:] | entered[:-1],
                      preempted[1:] | preempted[:-1], long_step[:-1], long_tick[1:],
                      behind[:-1])
        overrun = late_s[:-1] + busy[1:] > period

        def tally(blamed: np.ndarray, where: np.ndarray, mask: np.ndarray) -> dict:
            counts: dict[str, dict] = {}
            for cause, phase in zip(blamed[mask], where[mask], strict=True):
                row = counts.setdefault(str(cause), {"count": 0, "phases": {}})
                row["count"] += 1
                row["phases"][str(phase)] = row["phases"].get(str(phase), 0) + 1
            return counts

        return {"overrun_causes": tally(pair, phases[1:], overrun),
                "late_causes": tally(own[1:], phases[1:], late_s[1:] > late),
                "late_threshold_us": round(late * 1e6, 3)}


def _protocol(directory: Path, rate: float) -> Path:
    """``protocols/pick_place.yaml`` at ``rate`` (Hz), its files resolved absolutely."""
    document = yaml.safe_load(PROTOCOL.read_text())
    for key in ("rig", "sim"):
        document[key] = str((PROTOCOL.parent / document[key]).resolve())
    document["rig_overrides"] = {**(document.get("rig_overrides") or {}), "rate": rate}
    path = directory / "bench_loop.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def _prepare(protocol: Path, rig: str, max_time: float) -> Run:
    return prepare(RunOptions(protocol=protocol, rig=rig, max_time=max_time))


class _Viewing:
    """The live view on the bench's runs (``--view``): one view's process for the whole
    bench, a sampler's thread on each run ``watch`` is given (``None``: no view)."""

    def __init__(self, port: int | None):
        self.port = port
        self.process = None
        self.frames = 0

    def __enter__(self):
        if self.port is not None:
            from dualtip.supervisor.view.process import ViewProcess
            from dualtip.supervisor.view.session import LOCALHOST

            self.process = ViewProcess(host=LOCALHOST, port=self.port)
            port = self.process.open()
            print(f"dualtip: view: http://{LOCALHOST}:{port}/", file=sys.stderr, flush=True)
        return self

    @contextlib.contextmanager
    def watch(self, run: Run):
        """The sampler's thread on ``run``, sending to the view's process, while the block
        runs."""
        if self.process is None:
            yield
            return
        from dualtip.supervisor.view.server import Painter
        from dualtip.supervisor.view.session import RATE
        from dualtip.supervisor.view.snapshot import Sampler

        painter = Painter(Sampler(run), self.process.show, RATE)
        painter.start()
        try:
            yield
        finally:
            painter.stop()
            self.frames += painter.frames

    def __exit__(self, *exc) -> None:
        if self.process is not None:
            self.process.close()


def _hold_in(run: Run, state: str) -> None:
    """Latch what ``state`` needs on the null rig (free amplitudes as its fixed sample reads,
    grasp lines, grip, pick-up, ``z_PO``) and put the machine there, before ``Loop.start``
    builds its plan."""
    sup = run.supervisor
    task = sup.run.task
    cantilevers = sup.run.config.cantilevers
    sample = run.setup.rig.sample
    task.free_amplitude.update(I=cantilevers.I.beta * sample.amplitude_I,
                               II=cantilevers.II.beta * sample.amplitude_II)
    task.grasp_line.update(I=0.0, II=0.0)
    if ".pickplace." in state:
        sample.deflection_I = GRIP_FORCE / (cantilevers.I.k_n * cantilevers.I.S_n)
        sample.deflection_II = GRIP_FORCE / (cantilevers.II.k_n * cantilevers.II.S_n)
        task.grip = (GRIP_FORCE, GRIP_FORCE)
        task.grip_offset = 2.0 * GRIP_FORCE
        task.pickup = tuple(sample.nanostage)
        task.pull_off_height = -PULL_OFF_BELOW
    sup.machine.set_state(state, model=sup)


def _stats(values_us: np.ndarray) -> dict:
    p50, p99 = np.percentile(values_us, (50, 99))
    return {"ticks": len(values_us), "p50_us": round(float(p50), 2),
            "p99_us": round(float(p99), 2), "max_us": round(float(values_us.max()), 2)}


class _GcCount:
    """Counts the garbage collections (any generation) while it is entered."""

    def __init__(self):
        self.collections = 0
        self.in_ticks = 0

    def _callback(self, phase: str, info: dict) -> None:
        if phase == "start":
            self.collections += 1

    def __enter__(self):
        gc.callbacks.append(self._callback)
        return self

    def __exit__(self, *exc) -> None:
        gc.callbacks.remove(self._callback)


def _timed_ticks(run: Run, limit: int, times: list, cpu: list, names: list,
                 sim_steps: list, collections: _GcCount) -> None:
    """Tick ``run`` on its virtual clock until it finishes or ``limit`` ticks, the collector
    kept out of the ticks as ``Loop.run`` keeps it (``IdleCollector``: it collects between
    ticks, outside the timed window), and the guide fits computed between ticks as
    ``Loop.run`` computes them on a virtual clock (``dualtip.supervisor.tick.offload``), the
    BLAS single-threaded and the fits' imports done first (``tick.threads``).
    ``times``: each tick's wall time, ``cpu``: the thread's CPU time in it (ns; what a
    loaded machine's preemption does not inflate).
    ``collections.in_ticks`` counts the collections that ran in a tick or a simulator
    step."""
    loop, clock, sup = run.loop, run.setup.clock, run.supervisor
    offload = sup.run.offload
    clock_ns, cpu_ns = time.perf_counter_ns, time.thread_time_ns
    with single_threaded(), IdleCollector() as collector:
        loop.start()
        deadline = clock.now()
        for _ in range(limit):
            if sup.finished:
                break
            names.append(sup.phase.name)
            before = collections.collections
            c0 = cpu_ns()
            t0 = clock_ns()
            loop.tick()
            t1 = clock_ns()
            c1 = cpu_ns()
            deadline += loop.dt
            clock.wait_until(deadline)
            t2 = clock_ns()
            if collections.collections != before:
                collections.in_ticks += 1
            times.append(t1 - t0)
            cpu.append(c1 - c0)
            sim_steps.append(t2 - t1)
            offload.idle()
            collector.idle(math.inf)


def compute_time(protocol: Path, rig: str, viewing: _Viewing | None = None) -> dict:
    """Per-tick compute time (µs) over all ticks and per phase, and the simulator's step;
    with ``viewing``, the view watching each run."""
    viewing = viewing or _Viewing(None)
    times: list[int] = []
    cpu: list[int] = []
    names: list[str] = []
    sim_steps: list[int] = []
    with _GcCount() as collections:
        if rig == "null":
            for state in NULL_PHASES:
                run = _prepare(protocol, rig, max_time=math.inf)
                _hold_in(run, state)
                with viewing.watch(run):
                    _timed_ticks(run, NULL_TICKS, times, cpu, names, sim_steps, collections)
            final = run.supervisor.state
        else:
            run = _prepare(protocol, rig, max_time=900.0)
            with viewing.watch(run):
                _timed_ticks(run, 10**8, times, cpu, names, sim_steps, collections)
            final = run.supervisor.state
    ticks_us = np.array(times) / 1e3
    overall = _stats(ticks_us)
    cpu_us = _stats(np.array(cpu) / 1e3)
    by_name = np.array(names)
    phases = {name: _stats(ticks_us[by_name == name]) for name in dict.fromkeys(names)}
    result = {
        "ticks": overall["ticks"],
        "tick_p50_us": overall["p50_us"],
        "tick_p99_us": overall["p99_us"],
        "tick_max_us": overall["max_us"],
        "tick_cpu_p50_us": cpu_us["p50_us"],
        "tick_cpu_p99_us": cpu_us["p99_us"],
        "max_rate_hz": math.floor(1e6 / (2.0 * overall["p99_us"])),
        "phases": phases,
        "compute_final_state": final,
        "compute_gc_collections": collections.in_ticks,
    }
    if rig == "sim":
        step = _stats(np.array(sim_steps) / 1e3)
        result |= {"sim_step_p50_us": step["p50_us"], "sim_step_p99_us": step["p99_us"],
                   "sim_step_max_us": step["max_us"]}
    return result


def wall_clock(protocol: Path, rig: str, rate: float, seconds: float,
               viewing: _Viewing | None = None, record: Path | None = None) -> dict:
    """``Loop.run`` paced by the wall clock for ``seconds``: period error (µs), overruns;
    with ``viewing``, the view watching the run. With ``record`` the run is recorded there
    as ``dualtip run --record`` records it (the writer process flushing once a wall second);
    ``recorder_waits`` counts the ticks that waited on the writer (its ring full)."""
    viewing = viewing or _Viewing(None)
    run = _prepare(protocol, rig, max_time=900.0)
    if rig == "null":
        _hold_in(run, NULL_PHASES[0])
    recorder = None
    if record is not None:
        from dualtip.supervisor.records.run_recorder import RunRecorder

        recorder = RunRecorder(run, record, argv=["dualtip", "bench", "loop"], background=True)
    capacity = int(seconds * rate) + 16
    collections = _GcCount()
    clock = PacedClock(run.setup.clock, capacity, run.supervisor, collections)
    run.setup.clock = clock
    if recorder is not None:
        clock.watch_writer(recorder.recorder)
    run.loop.max_time = seconds
    run.loop.max_overruns = sys.maxsize  # measure the whole run: count overruns, never fault
    try:
        with collections, viewing.watch(run):
            stats = run.loop.run()
    finally:
        if recorder is not None:
            recorder.close({"bench": "loop"})
    recorded = {}
    if recorder is not None:
        recorded = {"recorded_ticks": recorder.recorder.flushed_ticks,
                    "recorder_waits": recorder.recorder.waits,
                    "recording_failure": recorder.failure}
    late_us = clock.late[:clock.count] * 1e6
    period = _stats(late_us) if clock.count else {"p50_us": None, "p99_us": None,
                                                  "max_us": None}
    return {
        "wall_ticks": stats.ticks,
        "period_p50_us": period["p50_us"],
        "period_p99_us": period["p99_us"],
        "period_max_us": period["max_us"],
        "overruns": stats.overruns,
        "wall_final_state": run.supervisor.state,
        "wall_gc_collections": collections.collections,
        "clock": clock.report(),
    } | clock.attribute(1.0 / rate) | recorded


def _rest_after_fifo() -> None:
    """Under ``SCHED_FIFO``, sleep one real-time period (``sched_rt_period_us``, 1 s) before
    the wall-clock part: the compute part ran flat out (a virtual clock never sleeps) and
    used the period's real-time budget, so the kernel's throttling would stall the first
    wall-clock second by ≈ 50 ms."""
    if not thread_is_fifo():
        return
    try:
        period = int(Path("/proc/sys/kernel/sched_rt_period_us").read_text()) * 1e-6
    except (OSError, ValueError):
        period = 1.0
    time.sleep(period)


def loop_bench(*, rig: str, rate: float, seconds: float, view_port: int | None = None,
               record: bool = False) -> dict:
    """Both measurements for ``rig`` (``null`` or ``sim``) at ``rate`` (Hz); with
    ``view_port``, the live view watching them (served on that port); with ``record`` the
    wall-clock run is recorded (to a temporary file)."""
    with (tempfile.TemporaryDirectory(prefix="dualtip-bench-loop-") as tmp,
          _Viewing(view_port) as viewing):
        protocol = _protocol(Path(tmp), rate)
        result = {"rig": rig, "rate_hz": rate, "seconds": seconds,
                  "view": view_port is not None, "record": record}
        result |= compute_time(protocol, rig, viewing)
        _rest_after_fifo()
        result |= wall_clock(protocol, rig, rate, seconds, viewing,
                             Path(tmp) / "bench_loop.h5" if record else None)
        if view_port is not None:
            result["view_frames"] = viewing.frames
    return result


def _configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rate", type=positive(float), default=1000.0,
                        help="tick rate, Hz (default 1000)")
    parser.add_argument("--seconds", type=positive(float), default=5.0,
                        help="wall-clock run length, s (default 5)")
    parser.add_argument("--rig", choices=("null", "sim"), default="null",
                        help="rig adapter timed: null (the supervisor alone) or sim (with the "
                             "simulated world's step); default null")
    parser.add_argument("--json", action="store_true",
                        help="print the results as one JSON object on the last line")
    parser.add_argument("--realtime", action="store_true",
                        help="pin the bench to a core and ask for SCHED_FIFO, as `run "
                             "--realtime` does (the result says what it got)")
    parser.add_argument("--view", action="store_true",
                        help="run the live view on the bench's runs, as `run --view` does "
                             "(needs the extra 'view')")
    parser.add_argument("--port", type=positive(int), default=8080,
                        help="with --view, the view's port (default 8080)")
    parser.add_argument("--record", action="store_true",
                        help="record the wall-clock run as `run --record` does (to a temporary "
                             "file): its overruns then include any the recorder caused")


def _print_table(result: dict) -> None:
    print(f"{'phase':<24} {'ticks':>7} {'p50':>7} {'p99':>7} {'max':>8}  (µs)")
    for name, row in result["phases"].items():
        print(f"{name:<24} {row['ticks']:>7} {row['p50_us']:>7.1f} {row['p99_us']:>7.1f} "
              f"{row['max_us']:>8.1f}")
    print(f"tick p50 {result['tick_p50_us']:.1f} µs, p99 {result['tick_p99_us']:.1f} µs, "
          f"max {result['tick_max_us']:.1f} µs over {result['ticks']} ticks (CPU p99 "
          f"{result['tick_cpu_p99_us']:.1f} µs); "
          f"max rate {result['max_rate_hz']} Hz")
    if "sim_step_p99_us" in result:
        print(f"simulator step (not in the tick) p50 {result['sim_step_p50_us']:.1f} µs, "
              f"p99 {result['sim_step_p99_us']:.1f} µs")
    print(f"wall clock at {result['rate_hz']:g} Hz for {result['seconds']:g} s: "
          f"{result['wall_ticks']} ticks, period error p99 {result['period_p99_us']} µs, "
          f"max {result['period_max_us']} µs, {result['overruns']} overruns")
    clock = result["clock"]
    print(f"clock: {describe_report(clock)}")
    for kind in ("overrun_causes", "late_causes"):
        causes = ", ".join(f"{cause} {row['count']}" for cause, row in result[kind].items())
        print(f"{kind.replace('_', ' ')}: {causes or 'none'}")
    if result["record"]:
        print(f"recorded {result['recorded_ticks']} ticks; the loop waited on the recorder's "
              f"writer {result['recorder_waits']} times")


@benchmark("loop", "per-tick compute time and wall-clock period error of the loop", _configure)
def loop_command(args: argparse.Namespace) -> int:
    from dualtip.supervisor.inputs.yaml_lines import InputError

    if not 0.0 < args.rate <= 100_000.0:
        raise InputError("--rate", 0, "rate", f"expected a rate in (0, 100000] Hz, got {args.rate}")
    if not 0.0 < args.seconds <= 3600.0:
        raise InputError("--seconds", 0, "seconds",
                         f"expected a duration in (0, 3600] s, got {args.seconds}")
    if args.view:
        from dualtip.supervisor.view.session import require_viser

        require_viser()
    options = {"rig": args.rig, "rate": args.rate, "seconds": args.seconds,
               "view_port": args.port if args.view else None, "record": args.record}
    if args.realtime:
        from dualtip.supervisor.cli.main import realtime_grant

        mode = realtime_grant()
        try:
            result = loop_bench(**options)
        finally:
            mode.__exit__(None, None, None)
        result["realtime"] = mode.grant.as_dict()
    else:
        result = loop_bench(**options)
    if not args.json:
        _print_table(result)
    else:
        print(json.dumps(result))
    return 0
