"""The standard figures of a recorded run, drawn with matplotlib's Agg backend.

Each figure is a function ``Recording -> matplotlib.figure.Figure`` in :data:`FIGURES`;
:func:`render` loads a recording file and writes one figure as PNG. Figures are built on
``matplotlib.figure.Figure`` directly, so no pyplot state is created or leaked.

Phases are shaded as spans from the ``state`` column: a state name such as
``task1.alignI.explore`` is shaded by its segment below the task (``alignI``); the
pick-and-place time series are shaded by their sub-state (``A`` … ``F``).

Tip coordinates (the sample seen from the tip, as the guide fit uses them): Tip I is moved
relative to the sample by the nanostage, so its x, y are the negated nanostage readback;
Tip II is moved by the piezotube, so its x, y are the piezotube set-point.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from dualtip.supervisor.records.hdf5 import Recording, load

if TYPE_CHECKING:  # matplotlib is imported when a figure is drawn: start-up stays fast
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "render"]

UM = 1e6
NM = 1e9
_PHASE_COLOURS = (
    "#4c72b0",
    "#dd8452",
    "#55a868",
    "#c44e52",
    "#8172b3",
    "#937860",
    "#da8bc3",
    "#8c8c8c",
    "#ccb974",
    "#64b5cd",
)
_TIP_COLOURS = {"I": "#1f77b4", "II": "#d62728"}
_MAX_SCATTER = 20_000


def _segment(state: str) -> str:
    """The phase of ``state`` one level below the task: ``task1.alignI.explore`` → ``alignI``."""
    parts = state.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _substate(state: str) -> str:
    """The step of ``state`` below the phase: ``task1.pickplace.AB`` → ``AB``."""
    parts = state.split(".")
    return parts[2] if len(parts) > 2 else ""


def _segments(states: np.ndarray) -> np.ndarray:
    return np.array([_segment(s) for s in states], dtype=str)


def _runs(labels: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop)`` of the runs of equal consecutive labels."""
    if len(labels) == 0:
        return []
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges, [len(labels)]))
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def _shade(axes: Sequence[Axes], t: np.ndarray, labels: np.ndarray, title: str = "phase") -> None:
    """Shade each run of ``labels`` over time ``t`` on every axes, one colour a label."""
    from matplotlib.patches import Patch

    names = sorted(set(labels.tolist()))
    colours = {name: _PHASE_COLOURS[i % len(_PHASE_COLOURS)] for i, name in enumerate(names)}
    for start, stop in _runs(labels):
        end = t[stop] if stop < len(t) else t[stop - 1]
        for ax in axes:
            ax.axvspan(t[start], end, color=colours[labels[start]], alpha=0.12, lw=0)
    handles = [Patch(color=colours[n], alpha=0.3, label=n or "(none)") for n in names]
    axes[0].legend(
        handles=handles,
        title=title,
        loc="upper left",
        fontsize="small",
        bbox_to_anchor=(1.01, 1.0),
    )


def _tip_of(segment: str) -> str | None:
    if "align" not in segment:
        return None
    return "II" if "II" in segment else "I"


def _tip_coordinate(rec: Recording, tip: str, axis: str) -> np.ndarray:
    """The tip's ``axis`` coordinate in m (see module docstring)."""
    if tip == "I":
        return -rec.ticks[f"nanostage_read_{axis}_m"]
    return rec.ticks[f"piezotube_set_{axis}_m"].copy()


def _alignment(rec: Recording) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Time, segment labels and one mask per tip of the alignment ticks, or ValueError."""
    segments = _segments(rec.ticks["state"])
    tips = np.array([_tip_of(s) or "" for s in segments], dtype=str)
    if not tips.any():
        raise ValueError("the recording has no alignment state (no state name contains 'align')")
    masks = {tip: tips == tip for tip in ("I", "II") if (tips == tip).any()}
    return rec.ticks["t_s"], segments, masks


def _window(mask: np.ndarray) -> slice:
    idx = np.flatnonzero(mask)
    return slice(idx[0], idx[-1] + 1)


def _masked(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return np.where(mask, values, np.nan)


def _new_figure(
    rows: int, cols: int = 1, *, sharex: bool = True, size: tuple[float, float] = (10.0, 7.0)
) -> tuple[Figure, np.ndarray]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, axes


def x_feedback(rec: Recording) -> Figure:
    """Tip x (µm), that tip's amplitude (nm) and the haptic x force (N) during alignment."""
    t, segments, masks = _alignment(rec)
    window = _window(np.logical_or.reduce(list(masks.values())))
    fig, axes = _new_figure(3)
    ax_x, ax_a, ax_f = axes[:, 0]
    for tip, mask in masks.items():
        colour = _TIP_COLOURS[tip]
        m = mask[window]
        tw = t[window]
        ax_x.plot(
            tw,
            _masked(_tip_coordinate(rec, tip, "x")[window], m) * UM,
            color=colour,
            label=f"Tip {tip}",
        )
        ax_a.plot(
            tw,
            _masked(rec.ticks[f"amplitude_{tip}_m"][window], m) * NM,
            color=colour,
            label=f"photodiode {tip}",
        )
        ax_f.plot(tw, _masked(rec.ticks["haptic_x_N"][window], m), color=colour, label=f"Tip {tip}")
    ax_x.set(title="Alignment: x feedback", ylabel="tip x (µm)")
    ax_a.set(ylabel="amplitude A (nm)")
    ax_f.set(ylabel="haptic force $F_{hx}$ (N)", xlabel="time (s)")
    for ax in (ax_a, ax_f):
        ax.legend(loc="lower left", fontsize="small")
    _shade(axes[:, 0], t[window], segments[window])
    return fig


def y_guide(rec: Recording) -> Figure:
    """Tip y (µm) with the fitted grasp line y0 from its fit on, and the haptic y force (N)."""
    t, segments, masks = _alignment(rec)
    window = _window(np.logical_or.reduce(list(masks.values())))
    fig, axes = _new_figure(2)
    ax_y, ax_f = axes[:, 0]
    for tip, mask in masks.items():
        colour = _TIP_COLOURS[tip]
        m = mask[window]
        ax_y.plot(
            t[window],
            _masked(_tip_coordinate(rec, tip, "y")[window], m) * UM,
            color=colour,
            label=f"Tip {tip}",
        )
        ax_f.plot(
            t[window], _masked(rec.ticks["haptic_y_N"][window], m), color=colour, label=f"Tip {tip}"
        )
    for guide in rec.guides:
        colour = _TIP_COLOURS.get(guide["tip"], "k")
        if guide["fit"] is None:
            ax_y.axvline(
                guide["t_s"], color=colour, ls=":", label=f"Tip {guide['tip']} fit refused"
            )
            continue
        end = _guide_end(t, masks.get(guide["tip"]), guide["t_s"])
        ax_y.hlines(
            guide["fit"]["y0_m"] * UM,
            guide["t_s"],
            end,
            colors=colour,
            linestyles="--",
            label=f"Tip {guide['tip']} fitted $y_0$",
        )
    ax_y.set(title="Alignment: virtual guide on y", ylabel="tip y (µm)")
    ax_f.set(ylabel="haptic force $F_{hy}$ (N)", xlabel="time (s)")
    ax_y.legend(loc="lower left", fontsize="small")
    ax_f.legend(loc="lower left", fontsize="small")
    _shade(axes[:, 0], t[window], segments[window])
    return fig


def _guide_end(t: np.ndarray, mask: np.ndarray | None, t_fit: float) -> float:
    """The end of the alignment run of that tip that holds ``t_fit`` (else the last tick)."""
    if mask is None:
        return float(t[-1])
    for start, stop in _runs(mask):
        if mask[start] and t[start] <= t_fit <= t[stop - 1]:
            return float(t[stop - 1])
    return float(t[-1])


def sphere_fit(rec: Recording) -> Figure:
    """Explored contact points (x–y and x–z, µm) and the fitted sphere's sections, per guide."""
    from matplotlib.patches import Circle

    guides = [g for g in rec.guides if len(g["points"])]
    if not guides:
        raise ValueError("the recording has no guide with contact points")
    fig, axes = _new_figure(len(guides), 2, sharex=False, size=(10.0, 4.5 * len(guides)))
    for (ax_xy, ax_xz), guide in zip(axes, guides, strict=True):
        points = guide["points"] * UM
        colour = _TIP_COLOURS.get(guide["tip"], "k")
        ax_xy.scatter(points[:, 0], points[:, 1], color=colour, s=18, label="contact points")
        ax_xz.scatter(points[:, 0], points[:, 2], color=colour, s=18, label="contact points")
        fit = guide["fit"]
        verdict = "fit refused"
        if fit is not None:
            cx, cy, cz = np.asarray(fit["centre_m"], dtype=float) * UM
            radius = float(fit["radius_m"]) * UM
            z_points = float(np.mean(points[:, 2]))
            section = np.sqrt(max(radius**2 - (z_points - cz) ** 2, 0.0))
            ax_xy.add_patch(
                Circle(
                    (cx, cy),
                    section,
                    fill=False,
                    color="k",
                    ls="--",
                    label=f"section at z = {z_points:.2f} µm",
                )
            )
            ax_xy.axhline(fit["y0_m"] * UM, color="k", ls=":", lw=1, label="grasp line $y_0$")
            ax_xz.add_patch(
                Circle(
                    (cx, cz), radius, fill=False, color="k", ls="--", label="section at $y = y_0$"
                )
            )
            for ax, centre in ((ax_xy, (cx, cy)), (ax_xz, (cx, cz))):
                ax.plot(*centre, "k+", ms=10, label="fitted centre")
            verdict = f"R = {radius:.2f} µm, $y_0$ = {fit['y0_m'] * UM:.3f} µm"
            if "estimator" in fit:
                verdict += f" ({fit['estimator']})"
        title = f"Tip {guide['tip']}, t = {guide['t_s']:.2f} s, {len(points)} points\n{verdict}"
        ax_xy.set(title=title, xlabel="x (µm)", ylabel="y (µm)", aspect="equal")
        ax_xz.set(title="side view", xlabel="x (µm)", ylabel="z (µm)", aspect="equal")
        for ax in (ax_xy, ax_xz):
            ax.autoscale_view()
            ax.legend(loc="best", fontsize="small")
    fig.suptitle("Exploration and sphere fit")
    return fig


def pick_place(rec: Recording) -> Figure:
    """Summed force (µN) and haptic z force (N) against sphere height (µm), and in time."""
    states = rec.ticks["state"]
    segments = _segments(states)
    in_pick = np.char.find(segments, "pick") >= 0
    if not in_pick.any():
        raise ValueError("the recording has no pick-and-place state (no phase contains 'pick')")
    t = rec.ticks["t_s"]
    force_sum = (rec.ticks["force_I_N"] + rec.ticks["force_II_N"]) * UM
    haptic_z = rec.ticks["haptic_z_N"]
    height = np.full(len(t), np.nan)
    z_read = rec.ticks["nanostage_read_z_m"]
    runs = [(a, b) for a, b in _runs(segments) if in_pick[a]]
    for start, stop in runs:
        height[start:stop] = -(z_read[start:stop] - z_read[start]) * UM
    substates = np.array([_substate(s) for s in states], dtype=str)
    steps = sorted(set(substates[in_pick].tolist()))
    colours = {s: _PHASE_COLOURS[i % len(_PHASE_COLOURS)] for i, s in enumerate(steps)}
    markers = "o^sDvP*X"

    fig, axes = _new_figure(2, 2, sharex=False, size=(12.0, 7.5))
    (ax_fh, ax_ft), (ax_hh, ax_ht) = axes
    for k, (start, stop) in enumerate(runs):
        idx = np.arange(start, stop)[:: max(1, (stop - start) // _MAX_SCATTER)]
        for step in steps:
            sel = idx[substates[idx] == step]
            if not len(sel):
                continue
            style = dict(color=colours[step], marker=markers[k % len(markers)], s=6)
            label = f"{step or '(none)'}" if k == 0 else None
            ax_fh.scatter(height[sel], force_sum[sel], label=label, **style)
            ax_hh.scatter(height[sel], haptic_z[sel], **style)
    window = _window(in_pick)
    tw = t[window]
    ax_ft.plot(tw, _masked(force_sum[window], in_pick[window]), color="k", lw=1)
    ax_ht.plot(tw, _masked(haptic_z[window], in_pick[window]), color="k", lw=1)
    ax_fh.set(title="Pick-and-place against height", ylabel="$F_I + F_{II}$ (µN)")
    ax_hh.set(xlabel="sphere height above pick-up (µm)", ylabel="haptic force $F_{hz}$ (N)")
    ax_ft.set(title="Pick-and-place in time", ylabel="$F_I + F_{II}$ (µN)")
    ax_ht.set(xlabel="time (s)", ylabel="haptic force $F_{hz}$ (N)")
    ax_ht.sharex(ax_ft)
    ax_fh.legend(title="sub-state", fontsize="small", markerscale=2)
    pick_window = np.where(in_pick[window], substates[window], "")
    _shade([ax_ft, ax_ht], tw, pick_window, title="sub-state")
    for start, stop in runs[:1]:
        _annotate_pick_place(ax_ft, t[start:stop], force_sum[start:stop], substates[start:stop])
    return fig


def pick_place_marks(t: np.ndarray, force: np.ndarray,
                     substates: np.ndarray) -> dict[str, tuple[float, float, float]]:
    """The published trace's landmarks in one pick-and-place (SPEC §4), from the summed force
    ``force`` (any unit) by sub-state: name → (time s, force, force − F0).

    ``F0`` is the mean of sub-state A; the pull-off is the least force of A–B, the residual
    the median force of C–D and D (carried), the touch-down the least force of E and E–F
    (the snap-in), the stop the force at entering F. A landmark whose sub-states the run
    did not reach is left out.
    """
    def where(*steps: str) -> np.ndarray:
        return np.flatnonzero(np.isin(substates, steps))

    first = where("A")
    if not len(first):
        return {}
    f0 = float(np.mean(force[first]))
    marks = {}
    for name, steps, pick in (("pull-off", ("AB",), np.argmin),
                              ("touch-down", ("E", "EF"), np.argmin),
                              ("stop", ("F",), lambda values: 0)):
        idx = where(*steps)
        if len(idx):
            i = idx[pick(force[idx])]
            marks[name] = (float(t[i]), float(force[i]), float(force[i]) - f0)
    carried = where("CD", "D")
    if len(carried):
        value = float(np.median(force[carried]))
        marks["residual"] = (float(t[carried[len(carried) // 2]]), value, value - f0)
    return marks


def _annotate_pick_place(ax: Axes, t: np.ndarray, force: np.ndarray,
                         substates: np.ndarray) -> None:
    """Label the pull-off, the residual (as a share of the pull-off), the touch-down and the
    stop on the force-in-time axes, each relative to ``F0``."""
    marks = pick_place_marks(t, force, substates)
    pull = marks.get("pull-off", (0.0, 0.0, 0.0))[2]
    for name, (when, value, relative) in marks.items():
        text = f"{name} {relative:+.2f} µN"
        if name == "residual" and pull < 0.0:
            text += f" ({relative / pull:.2f} of the pull-off)"
        ax.annotate(text, (when, value), xytext=(8, -14 if relative < 0 else 8),
                    textcoords="offset points", fontsize="small",
                    arrowprops={"arrowstyle": "-", "lw": 0.5})


def pyramid(rec: Recording) -> Figure:
    """Top and side views (µm) of each sphere's final position against its target."""
    from matplotlib.patches import Circle

    tasks = (rec.summary or {}).get("tasks") or []
    if not tasks:
        raise ValueError("the recording has no summary['tasks'] to draw the pyramid from")
    fig, axes = _new_figure(1, 2, sharex=True, size=(12.0, 5.5))
    ax_top, ax_side = axes[0]
    for i, task in enumerate(tasks):
        colour = _PHASE_COLOURS[i % len(_PHASE_COLOURS)]
        radius = float(task["radius_m"]) * UM
        name = f"sphere {task['sphere']}: {task.get('outcome', '?')}"
        target = np.asarray(task["target_m"], dtype=float) * UM
        final = task.get("final_m")
        ax_top.add_patch(Circle(target[:2], radius, fill=False, color=colour, ls="--"))
        if len(target) > 2:
            ax_side.add_patch(
                Circle((target[0], target[2]), radius, fill=False, color=colour, ls="--")
            )
        else:
            ax_side.axvline(target[0], color=colour, ls="--", lw=1)
        if final is not None:
            x, y, z = np.asarray(final, dtype=float) * UM
            ax_top.add_patch(Circle((x, y), radius, color=colour, alpha=0.35, label=name))
            ax_side.add_patch(Circle((x, z), radius, color=colour, alpha=0.35))
            for ax, (u, v) in ((ax_top, (x, y)), (ax_side, (x, z))):
                ax.annotate(str(task["sphere"]), (u, v), ha="center", va="center")
        else:
            ax_top.plot(*target[:2], "x", color=colour, label=f"{name} (no final position)")
    ax_side.axhline(0.0, color="k", lw=1, label="substrate")
    ax_top.set(
        title="Top view (filled: final, dashed: target)",
        xlabel="x (µm)",
        ylabel="y (µm)",
        aspect="equal",
    )
    ax_side.set(title="Side view", xlabel="x (µm)", ylabel="z (µm)", aspect="equal")
    for ax in (ax_top, ax_side):
        ax.autoscale_view()
    ax_top.legend(fontsize="small", loc="best")
    fig.suptitle("Pyramid: final positions against targets")
    return fig


FIGURES: dict[str, Callable[[Recording], Figure]] = {
    "x-feedback": x_feedback,
    "y-guide": y_guide,
    "sphere-fit": sphere_fit,
    "pick-place": pick_place,
    "pyramid": pyramid,
}


def render(recording_path: str | Path, figure_name: str, out_png: str | Path) -> Path:
    """Draw ``figure_name`` of the recording at ``recording_path`` into ``out_png``."""
    if figure_name not in FIGURES:
        raise ValueError(f"unknown figure {figure_name!r}; available: {', '.join(FIGURES)}")
    figure = FIGURES[figure_name](load(recording_path))
    out = Path(out_png)
    figure.savefig(out, dpi=110)
    return out
