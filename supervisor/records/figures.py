"""The standard figures of a recorded run, drawn with matplotlib's Agg backend.

Each figure in :data:`FIGURES` is a function ``(Recording, tasks) -> Drawing``: the figure,
built on ``matplotlib.figure.Figure`` directly (no pyplot state is created or leaked), and
the table of what it plots. :func:`render` loads a recording, draws one figure as PNG and,
asked, writes its table as CSV beside it (same name, ``.csv``).

Tasks: the alignment figures draw the first task with an alignment and ``pick-place`` the
first with a pick-and-place, unless asked for others (``task2``, ``2`` or a sphere id such as
``s2``, several separated by commas, or ``all``); ``pyramid`` draws every task. The figures
live in `align_figures` and `place_figures`, their shared parts in `figure_parts`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from dualtip.supervisor.records.align_figures import sphere_fit, x_feedback, y_guide
from dualtip.supervisor.records.figure_parts import Drawing, tasks_with
from dualtip.supervisor.records.hdf5 import Recording, load
from dualtip.supervisor.records.place_figures import pick_place, pyramid

__all__ = ["FIGURES", "draw", "render", "select_tasks"]

FIGURES: dict[str, Callable[[Recording, Sequence[str]], Drawing]] = {
    "x-feedback": x_feedback,
    "y-guide": y_guide,
    "sphere-fit": sphere_fit,
    "pick-place": pick_place,
    "pyramid": pyramid,
}
_PHASE = {"x-feedback": "align", "y-guide": "align", "sphere-fit": "align",
          "pick-place": "pick", "pyramid": ""}


def select_tasks(rec: Recording, figure_name: str, asked: str | None = None) -> list[str]:
    """The tasks ``figure_name`` draws: ``asked`` resolved (see module docstring), else the
    first task with the figure's phase; ValueError for a task the recording does not hold."""
    present = tasks_with(rec, _PHASE[figure_name])
    if asked is None:
        return present[:1] if figure_name != "pyramid" else present
    if asked.strip() == "all":
        return present
    protocol = rec.metadata.get("protocol")
    protocol_tasks = protocol.get("tasks", []) if isinstance(protocol, dict) else []
    spheres = {str(task.get("sphere")): f"task{i}" for i, task in enumerate(protocol_tasks, 1)}
    chosen = []
    for item in (part.strip() for part in asked.split(",")):
        name = f"task{item}" if item.isdigit() else spheres.get(item, item)
        if name not in present:
            raise ValueError(f"no task {item!r} for {figure_name} in the recording; it has "
                             f"{', '.join(present) or 'none'}")
        chosen.append(name)
    return chosen


def draw(rec: Recording, figure_name: str, asked: str | None = None) -> Drawing:
    """Draw ``figure_name`` of ``rec`` for the tasks ``asked`` (see `select_tasks`)."""
    if figure_name not in FIGURES:
        raise ValueError(f"unknown figure {figure_name!r}; available: {', '.join(FIGURES)}")
    tasks = select_tasks(rec, figure_name, asked)
    if not tasks and figure_name != "pyramid":
        what = "alignment state (no state name contains 'align')" if _PHASE[figure_name] \
            == "align" else "pick-and-place state (no phase contains 'pick')"
        raise ValueError(f"the recording has no {what}")
    return FIGURES[figure_name](rec, tasks)


def render(recording_path: str | Path, figure_name: str, out_png: str | Path, *,
           tasks: str | None = None, data: bool = False) -> list[Path]:
    """Draw ``figure_name`` of the recording at ``recording_path`` into ``out_png`` and,
    with ``data``, its table into the ``.csv`` beside it; returns the files written."""
    if figure_name not in FIGURES:
        raise ValueError(f"unknown figure {figure_name!r}; available: {', '.join(FIGURES)}")
    drawing = draw(load(recording_path), figure_name, tasks)
    out = Path(out_png)
    drawing.figure.savefig(out, dpi=110)
    written = [out]
    if data:
        written.append(drawing.write_csv(out.with_suffix(".csv")))
    return written
