"""The alignment figures: Eq. 3's x feedback, the y guide (Eq. 4) and the sphere fit (Eq. 5–7).

Each is drawn for the tasks asked (default: the first task with an alignment) and returns a
`Drawing` with the table it plots. ``A0`` is each tip's free amplitude as the supervisor
measured it (the mean amplitude over the first `Lower.sample_time` of the tip's descent to
the substrate, `dualtip.plugins.automations.height`); ``A_CP``, ``α_a`` and ``h0`` are the
rig configuration the run was started with (its metadata).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from dualtip.plugins.automations.height import Lower
from dualtip.supervisor.records.figure_parts import (
    APPROACH,
    NM,
    TIP_COLOURS,
    UM,
    Drawing,
    event_times,
    new_figure,
    phase_of,
    rig_value,
    substate,
    task_of,
    task_window,
    tip_coordinate,
)
from dualtip.supervisor.records.hdf5 import Recording

__all__ = ["free_amplitude", "sphere_fit", "x_feedback", "y_guide"]

_STEP_COLOURS = {"explore": "#4c72b0", "guided": "#dd8452", "contact": "#55a868"}
_MAX_POINTS = 6000


def free_amplitude(rec: Recording, task: str, tip: str) -> float:
    """``A0`` of ``tip`` in ``task`` (m), as measured before its descent; nan if not recorded."""
    states = rec.ticks["state"]
    lowering = np.flatnonzero(np.char.startswith(states, f"{task}.coarse")
                              & np.char.endswith(states, f".lower{tip}"))
    if not len(lowering):
        return float("nan")
    t = rec.ticks["t_s"]
    first = lowering[t[lowering] <= t[lowering[0]] + Lower.sample_time]
    return float(np.mean(rec.ticks[f"amplitude_{tip}_m"][first]))


def _tip_masks(rec: Recording, tasks: Sequence[str]) -> dict[str, np.ndarray]:
    """One mask per tip of the alignment ticks of ``tasks``; ValueError if there are none."""
    phases = phase_of(rec)
    masks = {tip: task_window(rec, tasks, "align") & (phases == f"align{tip}")
             for tip in ("I", "II")}
    masks = {tip: m for tip, m in masks.items() if m.any()}
    if not masks:
        raise ValueError(f"the recording has no alignment state in {', '.join(tasks)} "
                         "(no state name contains 'align')")
    return masks


def _thin(index: np.ndarray) -> np.ndarray:
    return index[:: max(1, len(index) // _MAX_POINTS)]


def _mark_events(ax, rec: Recording, tip: str, window: tuple[float, float]) -> None:
    """Vertical lines at the tip's guide switch-on (``guided``) and ``contact`` events."""
    for event, style in (("guided", "--"), ("contact", "-")):
        for t, _ in event_times(rec, event, f"align{tip}."):
            if window[0] <= t <= window[1]:
                ax.axvline(t, color="k", ls=style, lw=0.8)
                ax.annotate(event if event == "contact" else "guide on", (t, 1.0),
                            xycoords=("data", "axes fraction"), rotation=90, va="top",
                            ha="right", fontsize="small")


def x_feedback(rec: Recording, tasks: Sequence[str]) -> Drawing:
    """Eq. 3 as felt: F_hx (N) against amplitude A (nm) per tip with A0, A_CP and the law's
    intermittent-contact line; below, A and F_hx in time with the guide and contact events."""
    masks = _tip_masks(rec, tasks)
    a_cp = rig_value(rec, "couplings", "A_CP")
    alpha_a = rig_value(rec, "couplings", "alpha_a")
    t, steps = rec.ticks["t_s"], substate(rec.ticks["state"])
    fig, axes = new_figure(3, len(masks), size=(6.0 * len(masks), 10.0))
    table: dict[str, list] = {k: [] for k in ("t_s", "task", "tip", "step", "amplitude_m",
                                              "haptic_x_N", "repulsion_N", "A0_m", "A_CP_m")}
    for col, (tip, mask) in enumerate(masks.items()):
        ax_law, ax_a, ax_f = axes[:, col]
        index = np.flatnonzero(mask)
        amplitude, force = rec.ticks[f"amplitude_{tip}_m"], rec.ticks["haptic_x_N"]
        task_names = np.array([task_of(rec, t[i]) for i in index[[0, -1]]])
        free = free_amplitude(rec, str(task_names[0]), tip)
        for step, colour in _STEP_COLOURS.items():
            sel = _thin(index[steps[index] == step])
            ax_law.scatter(amplitude[sel] * NM, force[sel], s=3, color=colour, label=step)
        if free == free and alpha_a is not None:
            a = np.linspace(a_cp or 0.0, free, 50)
            ax_law.plot(a * NM, -APPROACH[tip] * alpha_a * (free - a), "k--", lw=1,
                        label=r"$\alpha_a(A_0 - A)$")
        for value, name, style in ((free, "$A_0$", ":"), (a_cp, "$A_{CP}$", "-.")):
            if value is not None and value == value:
                for ax in (ax_law, ax_a):
                    line = ax.axvline if ax is ax_law else ax.axhline
                    line(value * NM, color="0.3", ls=style, lw=1)
                ax_law.annotate(f"{name} = {value * NM:.0f} nm", (value * NM, 0.02),
                                xycoords=("data", "axes fraction"), rotation=90,
                                fontsize="small", ha="right")
        for t_contact, _ in event_times(rec, "contact", f"align{tip}."):
            i = int(np.searchsorted(t, t_contact))
            if i < len(t) and mask[min(i, len(t) - 1)]:
                ax_law.plot(amplitude[i] * NM, force[i], "k*", ms=12, label="contact event")
        window = (float(t[index[0]]), float(t[index[-1]]))
        span = slice(index[0], index[-1] + 1)
        shown = np.where(mask[span], 1.0, np.nan)
        ax_a.plot(t[span], amplitude[span] * NM * shown, color=TIP_COLOURS[tip], lw=0.8)
        ax_f.plot(t[span], force[span] * shown, color=TIP_COLOURS[tip], lw=0.8)
        for ax in (ax_a, ax_f):
            _mark_events(ax, rec, tip, window)
        ax_law.set(title=f"Tip {tip}: Eq. 3, force against amplitude",
                   xlabel="amplitude A (nm)", ylabel="haptic force $F_{hx}$ (N)")
        ax_law.invert_xaxis()
        legend = ax_law.legend(loc="best", fontsize="small")
        for handle in legend.legend_handles:
            if hasattr(handle, "set_sizes"):
                handle.set_sizes([20.0])
        ax_a.set(title=f"Tip {tip} in time", ylabel="amplitude A (nm)")
        ax_f.set(xlabel="time (s)", ylabel="haptic force $F_{hx}$ (N)")
        ax_f.sharex(ax_a)
        table["t_s"] += t[index].tolist()
        table["task"] += [task_of(rec, t[index[0]])] * len(index)
        table["tip"] += [tip] * len(index)
        table["step"] += steps[index].tolist()
        table["amplitude_m"] += amplitude[index].tolist()
        table["haptic_x_N"] += force[index].tolist()
        table["repulsion_N"] += (-APPROACH[tip] * force[index]).tolist()
        table["A0_m"] += [free] * len(index)
        table["A_CP_m"] += [a_cp if a_cp is not None else float("nan")] * len(index)
    fig.suptitle("Alignment: x feedback (Eq. 3); the x axis runs from free oscillation "
                 "to pressing")
    return Drawing(fig, table)


def y_guide(rec: Recording, tasks: Sequence[str]) -> Drawing:
    """Tip y (µm) with the guide's switch-on and the fitted grasp line y0, and F_hy (N)."""
    masks = _tip_masks(rec, tasks)
    t = rec.ticks["t_s"]
    fig, axes = new_figure(2, len(masks), size=(6.0 * len(masks), 7.0))
    table: dict[str, list] = {k: [] for k in ("t_s", "task", "tip", "step", "tip_y_m",
                                              "haptic_y_N", "y0_m")}
    steps = substate(rec.ticks["state"])
    for col, (tip, mask) in enumerate(masks.items()):
        ax_y, ax_f = axes[:, col]
        index = np.flatnonzero(mask)
        span = slice(index[0], index[-1] + 1)
        shown = np.where(mask[span], 1.0, np.nan)
        y = tip_coordinate(rec, tip, "y")
        ax_y.plot(t[span], y[span] * UM * shown, color=TIP_COLOURS[tip], lw=0.8,
                  label=f"Tip {tip} y")
        ax_f.plot(t[span], rec.ticks["haptic_y_N"][span] * shown, color=TIP_COLOURS[tip],
                  lw=0.8, label="$F_{hy}$")
        line = np.full(len(index), np.nan)
        for guide in rec.guides:
            if guide["tip"] != tip or not t[index[0]] <= guide["t_s"] <= t[index[-1]]:
                continue
            if guide["fit"] is None:
                ax_y.axvline(guide["t_s"], color="0.4", ls=":", label="fit refused")
                continue
            y0 = float(guide["fit"]["y0_m"])
            ax_y.axvline(guide["t_s"], color="0.4", ls=":", lw=0.8)
            ax_y.axhline(y0 * UM, color="k", ls="--", lw=1,
                         label=f"grasp line $y_0$ = {y0 * UM:.3f} µm (fit at {guide['t_s']:.2f} s)")
            line[t[index] >= guide["t_s"]] = y0
        for ax in (ax_y, ax_f):
            _mark_events(ax, rec, tip, (float(t[index[0]]), float(t[index[-1]])))
        ax_y.set(title=f"Tip {tip}: virtual guide on y (Eq. 4)", ylabel="tip y (µm)")
        ax_f.set(xlabel="time (s)", ylabel="haptic force $F_{hy}$ (N)")
        ax_f.sharex(ax_y)
        ax_y.legend(loc="best", fontsize="small")
        table["t_s"] += t[index].tolist()
        table["task"] += [task_of(rec, t[index[0]])] * len(index)
        table["tip"] += [tip] * len(index)
        table["step"] += steps[index].tolist()
        table["tip_y_m"] += y[index].tolist()
        table["haptic_y_N"] += rec.ticks["haptic_y_N"][index].tolist()
        table["y0_m"] += line.tolist()
    fig.suptitle("Alignment: the guide switches on once y0 is fitted (dashed: guide on, "
                 "solid: contact)")
    return Drawing(fig, table)


def sphere_fit(rec: Recording, tasks: Sequence[str]) -> Drawing:
    """Per alignment of ``tasks``: the contact points (x–y, x–z, µm) on the fitted sphere.

    The tip does not touch the sphere where it keeps a point: it taps with amplitude A, so
    the points lie on the *contact surface*, a sphere of radius R + gap about the fitted
    centre (dashed; gap = the points' mean amplitude, Eq. 6's reading of A as the gap),
    outside the sphere's own outline (solid). Heights are in the sample frame: the
    substrate at 0, the tip plane at the configured ``h0``, a point at ``h0 + A/2``.
    """
    from matplotlib.patches import Circle

    h0 = rig_value(rec, "alignment", "h0") or 0.0
    guides = [g for g in rec.guides if len(g["points"]) and task_of(rec, g["t_s"]) in tasks]
    if not guides:
        raise ValueError(f"the recording has no guide with contact points in {', '.join(tasks)}")
    fig, axes = new_figure(len(guides), 2, size=(11.0, 4.8 * len(guides)))
    table: dict[str, list] = {k: [] for k in (
        "task", "sphere", "tip", "x_m", "y_m", "height_m", "amplitude_m", "gap_m",
        "centre_x_m", "centre_y_m", "centre_height_m", "radius_m", "y0_m")}
    spheres = _sphere_ids(rec)
    for (ax_xy, ax_xz), guide in zip(axes, guides, strict=True):
        task, tip = task_of(rec, guide["t_s"]), guide["tip"]
        sphere = spheres.get(task, "?")
        points, amplitudes = guide["points"], guide["amplitudes"]
        colour = TIP_COLOURS.get(tip, "k")
        heights = points[:, 2] + h0
        fit = guide["fit"]
        centre, radius, y0 = (np.full(3, np.nan), np.nan, np.nan)
        gaps = np.full(len(points), np.nan)
        verdict = "fit refused"
        ax_xz.axhspan(-0.4, 0.0, color="0.75", lw=0)
        ax_xz.axhline(0.0, color="0.3", lw=1, label="substrate")
        ax_xz.axhline(h0 * UM, color="0.3", ls=":", lw=1, label="tip plane $h_0$ (configured)")
        if fit is not None:
            centre = np.asarray(fit["centre_m"], dtype=float) + np.array([0.0, 0.0, h0])
            radius, y0 = float(fit["radius_m"]), float(fit["y0_m"])
            gap = float(np.mean(amplitudes))
            gaps = np.linalg.norm(np.column_stack([points[:, :2], np.full(len(points), h0)])
                                  - centre, axis=1) - radius
            _draw_sections(ax_xy, ax_xz, centre, radius, gap, h0, Circle)
            ax_xy.axhline(y0 * UM, color="k", ls=":", lw=1, label="grasp line $y_0$")
            verdict = (f"R = {radius * UM:.2f} µm, gap {gap * NM:.0f} nm, "
                       f"$y_0$ = {y0 * UM:.3f} µm")
        ax_xy.scatter(points[:, 0] * UM, points[:, 1] * UM, color=colour, s=18, zorder=3,
                      label="contact points")
        ax_xz.scatter(points[:, 0] * UM, heights * UM, color=colour, s=18, zorder=3,
                      label="contact points ($h_0 + A/2$, all y)")
        ax_xy.set(title=f"{task}, sphere {sphere}, Tip {tip}, {len(points)} points\n{verdict}",
                  xlabel="x, tip frame (µm)", ylabel="y, tip frame (µm)", aspect="equal")
        ax_xz.set(title="side view at $y = y_0$", xlabel="x, tip frame (µm)",
                  ylabel="height above the substrate (µm)", aspect="equal")
        ax_xz.set_ylim(bottom=-0.4)
        for ax in (ax_xy, ax_xz):
            ax.autoscale_view()
        if ax_xy is axes[0, 0]:
            handles = dict(zip(*reversed(ax_xy.get_legend_handles_labels()), strict=True))
            handles.update(zip(*reversed(ax_xz.get_legend_handles_labels()), strict=True))
            fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                       fontsize="small", ncols=4)
        n = len(points)
        table["task"] += [task] * n
        table["sphere"] += [sphere] * n
        table["tip"] += [tip] * n
        table["x_m"] += points[:, 0].tolist()
        table["y_m"] += points[:, 1].tolist()
        table["height_m"] += heights.tolist()
        table["amplitude_m"] += amplitudes.tolist()
        table["gap_m"] += gaps.tolist()
        for name, value in (("centre_x_m", centre[0]), ("centre_y_m", centre[1]),
                            ("centre_height_m", centre[2]), ("radius_m", radius), ("y0_m", y0)):
            table[name] += [float(value)] * n
    fig.suptitle("Exploration and sphere fit: the points lie on the contact surface\n"
                 "(radius R + gap, the tapping gap), not on the sphere")
    return Drawing(fig, table)


def _draw_sections(ax_xy, ax_xz, centre, radius, gap, h0, Circle) -> None:
    """The sphere and its contact surface: sections at the tip plane (top) and at y = y0."""
    def section(r: float) -> float:
        return float(np.sqrt(max(r**2 - (centre[2] - h0) ** 2, 0.0)))

    cx, cy, cz = centre * UM
    for r, style, label in ((radius, "-", "sphere R"),
                            (radius + gap, "--", "contact surface R + gap")):
        ax_xy.add_patch(Circle((cx, cy), section(r) * UM, fill=False, color="k", ls=style,
                               label=f"{label} at the tip plane"))
        ax_xz.add_patch(Circle((cx, cz), r * UM, fill=False, color="k", ls=style, label=label))
    for ax, (u, v) in ((ax_xy, (cx, cy)), (ax_xz, (cx, cz))):
        ax.plot(u, v, "k+", ms=10, label="fitted centre")


def _sphere_ids(rec: Recording) -> dict[str, str]:
    """The sphere id of each task (``task1`` → ``s1``), from the protocol in the metadata."""
    protocol = rec.metadata.get("protocol") or {}
    tasks = protocol.get("tasks") or [] if isinstance(protocol, dict) else []
    return {f"task{i}": str(task.get("sphere", "?")) for i, task in enumerate(tasks, start=1)}
