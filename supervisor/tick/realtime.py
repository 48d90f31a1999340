"""``--realtime``: the loop's process pinned to one core and, where permitted, scheduled
``SCHED_FIFO``, for a rig on hardware.

``with Realtime() as grant:`` pins the process (the loop's thread is the main one) to one
core of those it may run on — the last, so that core 0 keeps the system's interrupts and
housekeeping — and asks for ``SCHED_FIFO`` at ``priority``, reset on fork (the processes
the run starts are ordinary ones, and the fits' helper runs off the loop's core:
``dualtip.supervisor.tick.offload``). Each step that the operating
system refuses (no ``CAP_SYS_NICE``, an ``RLIMIT_RTPRIO`` of 0, a platform without these
calls) leaves a warning in ``grant.warnings`` and the loop runs on as it was; nothing is
refused silently. ``grant`` says what was obtained (``describe``); on leaving, the
scheduling policy and the affinity are restored.

A ``SCHED_FIFO`` loop takes its core from every ordinary process on it while it runs; the
wall clock therefore paces it to sleep in every period (``dualtip.supervisor.tick.pacing``:
``Loop.run`` tells the clock its period on the loop's thread, which then reads the policy
granted here), never spinning through one: a real-time thread that never sleeps is stopped by
the kernel's real-time throttling for the rest of each second once it has used
``sched_rt_runtime_us`` of it (950 ms by default).
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field

from dualtip.supervisor.tick.pacing import RESET_ON_FORK

__all__ = ["PRIORITY", "Realtime", "RealtimeGrant", "never_preempting", "other_cores"]

PRIORITY = 50
"""``SCHED_FIFO`` priority asked for (1–99; above the kernel's threaded interrupts at 50
would starve them, so not above)."""


@dataclass(slots=True)
class RealtimeGrant:
    """What ``Realtime`` obtained: the core pinned to (None: not pinned), the scheduling
    policy (``SCHED_FIFO`` or what the process kept) and its priority, and why a request
    was refused."""

    core: int | None = None
    policy: str = "SCHED_OTHER"
    priority: int = 0
    warnings: list[str] = field(default_factory=list)

    def describe(self) -> str:
        pinned = f"pinned to core {self.core}" if self.core is not None else "not pinned"
        policy = (f"{self.policy} priority {self.priority}" if self.policy == "SCHED_FIFO"
                  else self.policy)
        return f"realtime: {pinned}, {policy}"

    def as_dict(self) -> dict:
        return {"core": self.core, "policy": self.policy, "priority": self.priority,
                "warnings": list(self.warnings)}


_POLICIES = {getattr(os, name): name for name in ("SCHED_OTHER", "SCHED_BATCH", "SCHED_IDLE",
                                                   "SCHED_FIFO", "SCHED_RR") if hasattr(os, name)}


class Realtime:
    """Pin the process to a core and ask for ``SCHED_FIFO`` (see the module's docstring)."""

    def __init__(self, priority: int = PRIORITY):
        self._priority = priority
        self._affinity: set[int] | None = None
        self._scheduler: tuple[int, int] | None = None
        self.grant = RealtimeGrant()

    def __enter__(self) -> RealtimeGrant:
        grant = self.grant
        try:
            self._affinity = os.sched_getaffinity(0)
            core = max(self._affinity)
            os.sched_setaffinity(0, {core})
            grant.core = core
        except (AttributeError, OSError) as exc:
            self._affinity = None
            grant.warnings.append(f"could not pin the loop to a core ({_why(exc)})")
        try:
            policy = os.sched_getscheduler(0) & ~RESET_ON_FORK
            self._scheduler = (policy, os.sched_getparam(0).sched_priority)
            grant.policy = _POLICIES.get(policy, str(policy))
            os.sched_setscheduler(0, os.SCHED_FIFO | RESET_ON_FORK,
                                  os.sched_param(self._priority))
            grant.policy, grant.priority = "SCHED_FIFO", self._priority
        except (AttributeError, OSError) as exc:
            grant.warnings.append(f"SCHED_FIFO not permitted ({_why(exc)}): the loop runs "
                                  f"{grant.policy}, preemptible by any process; grant "
                                  "CAP_SYS_NICE or an RLIMIT_RTPRIO (ulimit -r) to have it")
        return grant

    def __exit__(self, *exc) -> None:
        if self._scheduler is not None and self.grant.policy == "SCHED_FIFO":
            policy, priority = self._scheduler
            try:
                os.sched_setscheduler(0, policy, os.sched_param(priority))
            except OSError as error:
                self.grant.warnings.append(f"could not restore the scheduler ({_why(error)})")
        if self._affinity is not None:
            try:
                os.sched_setaffinity(0, self._affinity)
            except OSError as error:
                self.grant.warnings.append(f"could not restore the affinity ({_why(error)})")


def other_cores() -> set[int] | None:
    """The cores a process or thread started by the loop's thread should run on: all but
    the loop's, when the loop is pinned to a subset of them (``Realtime``: its threads and
    children inherit the pinning); None to leave the affinity as it is."""
    try:
        mine, every = os.sched_getaffinity(0), set(range(os.cpu_count() or 1))
    except (AttributeError, OSError):
        return None
    others = every - mine
    return others if others and mine != every else None


def never_preempting() -> None:
    """Make this process ``SCHED_BATCH``: woken, it does not preempt the loop's thread (the
    recorder's writer and the fits' helper call it first thing).

    Measured in ``bench loop --record`` on 2 loaded cores while the writer still waited on
    the pipe: 2.9–16 ms of wall time around sends that took 0.1–0.3 ms of CPU, the woken
    writer's HDF5 writes running on the loop's core ahead of it; as a batch task the sends'
    wall time was their CPU time. Its priority stays (at nice 19 the writer fell behind a
    loop ticking flat out on a virtual clock: 34 waits on a full ring). Needs no privilege;
    where refused, the policy stays."""
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def _why(exc: BaseException) -> str:
    if isinstance(exc, AttributeError):
        return "not available on this platform"
    return exc.strerror or type(exc).__name__
