"""The status block ``dualtip step`` shows at a stop, as lines of text of a given width.

Values are shown in the units a person reads on this rig (µm and nm for positions and
amplitudes, nN and µN for cantilever forces, mm for the handle, N for haptic forces); the
driven point's frame is named, since it changes with the actuator (switch S1) from phase to
phase. Clamps and faults are coloured when the output is a terminal.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

__all__ = ["FRAMES", "TABLE_III", "Screen", "length", "newtons", "status_rows"]

TABLE_III = {
    "A": "A: lift-off begins; F0 acquired, feedback null (z < z_PO)",
    "AB": "A–B: sphere pulled against adhesion; feedback repulsive, increasing (z < z_PO)",
    "BC": "B–C: pull-off; z_PO latched, the law switches (z = z_PO)",
    "CD": "C–D: sphere detached; the spring starts to balance the repulsion (z > z_PO)",
    "D": "D: transport at about z_D; feedback zero (z = z_D)",
    "DE": "D–E: placing begins; repulsive, the operator must push (z_D > z > z_PO)",
    "E": "E: back at z_PO; the law switches back (z = z_PO)",
    "EF": "E–F: moving to the substrate; feedback decreasing (z < z_PO)",
    "F": "F: on the substrate, F = F0; vertical motion stopped, feedback null",
}
"""The steps of the method's Table III (assisted pick-and-place), by sub-state."""

FRAMES = {
    "nanostage": "sample frame (minus the nanostage set-point)",
    "piezotube": "piezotube frame (Tip II command, no readback)",
    "motorized": "motorized-stage frame (Tip I carriage)",
}
"""The frame the driven point is given in, by the actuator that moves it."""

LABEL = len("couplings")
"""Width of a row's label: the block's rows line up the same at every stop."""
RED, YELLOW, BOLD, RESET = "\x1b[31m", "\x1b[33m", "\x1b[1m", "\x1b[0m"


def length(value: float, digits: int = 3) -> str:
    """A length (m) in nm below 1 µm, else in µm; ``-`` when it does not exist (nan)."""
    if not math.isfinite(value):
        return "-"
    if abs(value) < 1e-6:
        return f"{value * 1e9:.1f} nm"
    return f"{value * 1e6:.{digits}f} µm"


def newtons(value: float) -> str:
    """A cantilever force (N) in nN below 1 µN, else in µN; ``-`` when nan."""
    if not math.isfinite(value):
        return "-"
    if abs(value) < 1e-6:
        return f"{value * 1e9:.1f} nN"
    return f"{value * 1e6:.3f} µN"


def _vector(values, scale: float, unit: str, digits: int = 3) -> str:
    return "(" + ", ".join(f"{v * scale:.{digits}f}" for v in values) + f") {unit}"


@dataclass(slots=True)
class Screen:
    """Formats the stop's block for an output ``width`` columns wide, coloured or not."""

    width: int = 100
    colour: bool = False

    def block(self, header: str, rows: list[tuple[str, str, str]]) -> list[str]:
        """``header`` then one ``label: text`` row each, wrapped to the width; a row's third
        field is its emphasis (``""``, ``"warn"`` or ``"fault"``)."""
        lines = [self._paint(header, "bold")]
        label_width = max((len(label) for label, _, _ in rows), default=0)
        label_width = max(label_width, LABEL) if label_width else 0
        indent = " " * (3 + label_width + 2)
        for label, text, emphasis in rows:
            wrapped = textwrap.wrap(text, width=max(20, self.width - len(indent)),
                                    break_on_hyphens=False) or [""]
            first = f"   {label:<{label_width}}  {wrapped[0]}"
            lines.append(self._paint(first, emphasis))
            lines.extend(self._paint(indent + more, emphasis) for more in wrapped[1:])
        return lines

    def _paint(self, text: str, emphasis: str) -> str:
        code = {"fault": RED, "warn": YELLOW, "bold": BOLD}.get(emphasis)
        return f"{code}{text}{RESET}" if self.colour and code else text


def status_rows(supervisor, command, clamps: dict, frame: str | None) -> list[tuple[str, str, str]]:
    """The rows of a stop: prompt, Table III step, switches, handle and haptic force, driven
    point, signals, guide fit, clamps and faults (what applies in the current state)."""
    sup, sig = supervisor, supervisor.signals
    rows: list[tuple[str, str, str]] = []
    if sup.prompt:
        rows.append(("prompt", sup.prompt, ""))
    leaf = sup.state.rpartition(".")[2]
    if ".pickplace." in sup.state and leaf in TABLE_III:
        rows.append(("Table III", TABLE_III[leaf], ""))
    phase = sup.phase
    if phase is not None and sup.state.startswith("task"):
        spec = phase.spec
        rows.append(("switches", f"actuator: {spec.actuator or 'none'} (S1) · photodiode: "
                     f"{spec.photodiode or 'none'} (S2)", ""))
        laws = " · ".join(f"{'xyz'[axis]}: {coupling!r}" for axis, coupling in phase.couplings)
        rows.append(("couplings", laws or "none", ""))
        rows.append(("runs", f"detectors: {', '.join(spec.detectors) or 'none'} · automation: "
                     f"{spec.automation or 'none'}", ""))
    rows.append(("handle", f"p_h {_vector(sup.handle, 1e3, 'mm', 2)} · haptic force F_h "
                 f"{_vector(command.force, 1.0, 'N')}", ""))
    point = _vector((sig.tip_x, sig.tip_y, sig.tip_z), 1e6, "µm")
    where = f"in the {FRAMES[frame]}" if frame in FRAMES else "(no actuator driven: as last shown)"
    if frame == "nanostage" and sup.run.task.pickup is not None:
        where = "of the grasped sphere from its pick-up point (z: height above it)"
    rows.append(("driven", f"{point} {where}", ""))
    rows.append(("signals", f"A_I {length(sig.amplitude_I)} · A_II {length(sig.amplitude_II)} · "
                 f"F_I {newtons(sig.force_I)} · F_II {newtons(sig.force_II)}", ""))
    latched = _latched(sig)
    if latched:
        rows.append(("latched", latched, ""))
    guide = _guide(sup)
    if guide:
        rows.append(("guide", guide, ""))
    if clamps:
        rows.append(("clamps", "; ".join(str(report) for report in clamps.values()), "warn"))
    if sup.faults:
        rows.append(("faults", "; ".join(f"t = {t:.3f} s: {why}" for t, why in sup.faults),
                     "fault"))
    return rows


def _latched(sig) -> str:
    parts = [(name, value) for name, value in (("A0", sig.free_amplitude),
                                               ("y0", sig.grasp_line),
                                               ("z_PO", sig.pull_off_height))
             if math.isfinite(value)]
    text = " · ".join(f"{name} {length(value)}" for name, value in parts)
    if math.isfinite(sig.grip_offset):
        text += (" · " if text else "") + f"F0 {newtons(sig.grip_offset)}"
    return text


def _guide(sup) -> str:
    """Each tip's guide fit (y0, radius, points) or how many points it has so far."""
    task = sup.run.task
    parts = []
    for tip in ("I", "II"):
        fit = task.fits.get(tip)
        if fit is not None:
            parts.append(f"Tip {tip}: y0 {length(fit.y0)}, radius {length(fit.radius, 2)}, "
                         f"{fit.n_points} points ({fit.estimator})")
            continue
        collector = task.collectors.get(tip)
        if collector is not None:
            kept = len(collector.points)
            parts.append(f"Tip {tip}: {kept}/{collector.n} contact points, no fit yet")
    return " · ".join(parts)
