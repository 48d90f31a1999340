"""What the standard figures share: the drawing and its data table, tasks, tips, events.

A figure function returns a `Drawing`: the matplotlib figure and the columns it plots
(SI units, each name ending with its unit), which :mod:`dualtip.supervisor.records.figures`
writes as CSV beside the PNG. matplotlib is imported only when a figure is built.

Tip coordinates (the sample seen from the tip, as the guide fit uses them): Tip I is moved
relative to the sample by the nanostage, so its x, y are the negated nanostage readback;
Tip II is moved by the piezotube, so its x, y are the piezotube set-point.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from dualtip.supervisor.records.hdf5 import Recording

if TYPE_CHECKING:  # matplotlib is imported when a figure is drawn: start-up stays fast
    from matplotlib.figure import Figure

__all__ = [
    "APPROACH",
    "NM",
    "TIP_COLOURS",
    "UM",
    "Drawing",
    "event_times",
    "new_figure",
    "rig_value",
    "runs",
    "substate",
    "task_of",
    "task_window",
    "tasks_with",
    "tip_coordinate",
]

UM = 1e6
NM = 1e9
TIP_COLOURS = {"I": "#1f77b4", "II": "#d62728"}
APPROACH = {"I": 1.0, "II": -1.0}
"""Each tip's approach direction along x (Tip I from −x, Tip II from +x): Eq. 3's repulsion
on the handle points against it."""


@dataclass
class Drawing:
    """A drawn figure and the table of what it plots: equal-length columns by name."""

    figure: Figure
    data: dict[str, Sequence] = field(default_factory=dict)

    def write_csv(self, path: Path) -> Path:
        """Write :attr:`data` as CSV (a header row, then one row per entry)."""
        names = list(self.data)
        columns = [np.asarray(self.data[name]) for name in names]
        lengths = {len(c) for c in columns}
        if len(lengths) > 1:
            sizes = {name: len(c) for name, c in zip(names, columns, strict=True)}
            raise ValueError(f"columns of unequal length: {sizes}")
        with open(path, "w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(names)
            for row in zip(*columns, strict=True):
                writer.writerow([_cell(v) for v in row])
        return path


def _cell(value) -> str:
    if isinstance(value, float | np.floating):
        return "" if np.isnan(value) else f"{value:.9g}"
    return str(value)


def new_figure(rows: int, cols: int = 1, *, sharex: bool = False,
               size: tuple[float, float] = (10.0, 7.0)) -> tuple[Figure, np.ndarray]:
    """A constrained-layout figure (no pyplot state) and its ``rows × cols`` axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(rows, cols, sharex=sharex, squeeze=False)


def runs(labels: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop)`` of the runs of equal consecutive labels."""
    if len(labels) == 0:
        return []
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges, [len(labels)]))
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def _part(state: str, k: int) -> str:
    parts = state.split(".")
    return parts[k] if len(parts) > k else ""


def substate(states: np.ndarray) -> np.ndarray:
    """The step below the phase: ``task1.pickplace.AB`` → ``AB``."""
    return np.array([_part(s, 2) for s in states], dtype=str)


def _column(states: np.ndarray, k: int) -> np.ndarray:
    names = np.unique(states)
    parts = np.array([_part(s, k) for s in names], dtype=str)
    return parts[np.searchsorted(names, states)] if len(states) else parts


def tasks_with(rec: Recording, phase: str) -> list[str]:
    """The tasks (``task1``, …, in order) with a phase whose name contains ``phase``."""
    names = [s for s in np.unique(rec.ticks["state"]) if phase in _part(s, 1)]
    return sorted({_part(s, 0) for s in names}, key=lambda t: (len(t), t))


def task_window(rec: Recording, tasks: Sequence[str], phase: str) -> np.ndarray:
    """Mask of the ticks of ``tasks`` in a phase whose name contains ``phase``."""
    states = rec.ticks["state"]
    return np.isin(_column(states, 0), list(tasks)) & (np.char.find(_column(states, 1), phase) >= 0)


def phase_of(rec: Recording) -> np.ndarray:
    """The phase of every tick: ``task1.alignI.explore`` → ``alignI``."""
    return _column(rec.ticks["state"], 1)


def task_of(rec: Recording, t_s: float) -> str:
    """The task whose state holds time ``t_s`` (the last tick at or before it)."""
    i = max(int(np.searchsorted(rec.ticks["t_s"], t_s, side="right")) - 1, 0)
    return _part(str(rec.ticks["state"][i]), 0)


def tip_coordinate(rec: Recording, tip: str, axis: str) -> np.ndarray:
    """The tip's ``axis`` coordinate in m (see module docstring)."""
    if tip == "I":
        return -rec.ticks[f"nanostage_read_{axis}_m"]
    return rec.ticks[f"piezotube_set_{axis}_m"].copy()


def event_times(rec: Recording, event: str, dest_contains: str = "") -> list[tuple[float, str]]:
    """``(t_s, dest)`` of each transition by ``event`` into a state containing ``dest_contains``."""
    return [(float(e["t_s"]), e["dest"]) for e in rec.events
            if e["event"] == event and e["dest"] and dest_contains in e["dest"]]


def rig_value(rec: Recording, section: str, key: str) -> float | None:
    """A number of the rig configuration the run was started with (SI), or None."""
    value = (rec.metadata.get("rig_config") or {}).get(section, {}).get(key)
    return float(value) if isinstance(value, int | float) else None
