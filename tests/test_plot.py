"""The standard figures, drawn from a synthetic recording written with the Recorder."""

from __future__ import annotations

import numpy as np
import pytest
from dualtip.supervisor.records.figures import FIGURES, render
from dualtip.supervisor.records.hdf5 import TICK_COLUMNS, Recorder

A0 = 0.4e-6  # free amplitude, m
A_RESIDUAL = 20e-9  # amplitude at touch, m
ALPHA_A = 3e6  # N/m
ALPHA_F = 2.5e6
DT = 1e-3  # s
COLUMN = {name: j for j, name in enumerate(TICK_COLUMNS)}
PICK_STEPS = ("A", "AB", "BC", "CD", "D", "DE", "E", "EF", "F")

SUMMARY = {
    "outcome": "completed",
    "tasks": [
        {"sphere": 1, "outcome": "placed", "target_m": [0.0, 0.0, 2.5e-6],
         "final_m": [0.1e-6, -0.05e-6, 2.5e-6], "radius_m": 2.5e-6},
        {"sphere": 2, "outcome": "placed", "target_m": [5.0e-6, 0.0],
         "final_m": [5.1e-6, 0.1e-6, 2.5e-6], "radius_m": 2.5e-6},
        {"sphere": 3, "outcome": "pushed", "target_m": [2.5e-6, 4.33e-6, 2.5e-6],
         "final_m": [2.4e-6, 4.2e-6, 2.5e-6], "radius_m": 2.5e-6},
        {"sphere": 4, "outcome": "lost", "target_m": [2.5e-6, 1.44e-6, 6.6e-6],
         "final_m": None, "radius_m": 2.5e-6},
    ],
}  # fmt: skip


class Run:
    """Writes a plausible run tick by tick: one state at a time, each value in SI."""

    def __init__(self, rec: Recorder) -> None:
        self.rec = rec
        self.t = 0.0
        self.values = np.zeros(len(TICK_COLUMNS))

    def ticks(self, state: str, couplings: str, duration_s: float, update) -> None:
        codes = self.rec.code(state), self.rec.code(couplings)
        steps = round(duration_s / DT)
        for k in range(steps):
            self.values[COLUMN["t_s"]] = self.t
            update(self.values, k / steps)
            self.rec.append_tick(self.values, *codes)
            self.t += DT

    def set(self, **columns: float) -> None:
        for name, value in columns.items():
            self.values[COLUMN[name]] = value


def approach(tip: str, actuator: str, sign: float, run: Run) -> None:
    """Tip ``tip`` explores the sphere surface at x = -2.5 µm (Tip I) / +2.5 µm (Tip II)."""
    amp, x_col, y_col = f"amplitude_{tip}_m", f"{actuator}_x_m", f"{actuator}_y_m"

    def explore(v: np.ndarray, s: float) -> None:
        y = 0.8e-6 * np.sin(6 * np.pi * s)
        tip_x = -3.0e-6 + 0.45e-6 * np.sin(np.pi * s) ** 2 + 0.1e-6 * y**2 / 1e-12
        v[COLUMN[x_col]] = sign * tip_x
        v[COLUMN[y_col]] = sign * y
        gap = -2.5e-6 - tip_x
        v[COLUMN[amp]] = min(A0, max(A_RESIDUAL, gap))
        v[COLUMN["haptic_x_N"]] = -ALPHA_A * (v[COLUMN[amp]] - A0)
        v[COLUMN["haptic_y_N"]] = 0.0

    def guided(v: np.ndarray, s: float) -> None:
        y = 0.3e-6 * (1 - s)
        v[COLUMN[y_col]] = sign * y
        v[COLUMN["haptic_y_N"]] = -10e6 * (y - 0.05e-6)

    state = f"task1.align{tip}"
    run.ticks(f"{state}.explore", f"x_amplitude_{tip}", 1.0, explore)
    angles = np.linspace(-0.6, 0.6, 12)
    points = np.column_stack(
        [-2.5e-6 * np.cos(angles) + 0.0, 2.5e-6 * np.sin(angles) * 0.3, np.full(12, 0.1e-6)]
    )
    fit = {"centre_m": [0.0, 0.05e-6, -1.0e-6], "radius_m": 2.6e-6, "y0_m": 0.05e-6,
           "estimator": "lstsq"}  # fmt: skip
    run.rec.guide(tip, run.t, points, np.full(12, 0.2e-6), fit)
    run.ticks(f"{state}.guide", f"x_amplitude_{tip}+y_guide", 0.5, guided)


def pick_and_place(run: Run) -> None:
    """Table III: lift-off, pull-off, transport at z_D, placing, back on the substrate."""
    f0 = -0.2e-6
    heights = {"A": (0, 0), "AB": (0, 0.3), "BC": (0.3, 0.35), "CD": (0.35, 1.5),
               "D": (1.5, 1.5), "DE": (1.5, 0.35), "E": (0.35, 0.3), "EF": (0.3, 0.0),
               "F": (0.0, 0.0)}  # fmt: skip
    for step in PICK_STEPS:
        low, high = heights[step]

        def update(v: np.ndarray, s: float, low=low, high=high, step=step) -> None:
            z = (low + (high - low) * s) * 1e-6
            v[COLUMN["nanostage_read_z_m"]] = -z
            v[COLUMN["nanostage_set_z_m"]] = -z
            adhesion = -1.0e-6 * z / 0.3e-6 if step in ("AB", "EF") else -0.1e-6
            each = (f0 + (adhesion if step not in ("A", "F") else 0.0)) / 2
            v[COLUMN["force_I_N"]] = each
            v[COLUMN["force_II_N"]] = each
            spring = -1e6 * max(0.0, z - 0.35e-6)
            v[COLUMN["haptic_z_N"]] = -ALPHA_F * (2 * each - f0) + spring

        run.ticks(f"task1.pickplace.{step}", "z_assist", 0.25, update)
        run.rec.event(run.t, "next", f"task1.pickplace.{step}", "")


def write_run(path, *, with_pick_place: bool = True, summary=SUMMARY) -> None:
    rec = Recorder(path, metadata={"seed": 1}, clock=lambda: 0.0)
    run = Run(rec)
    run.set(nanostage_read_z_m=1.0e-6)
    run.ticks("task1.coarse", "", 0.2, lambda v, s: None)
    approach("I", "nanostage_read", -1.0, run)
    approach("II", "piezotube_set", 1.0, run)
    run.ticks("task1.grasp", "", 0.2, lambda v, s: None)
    if with_pick_place:
        pick_and_place(run)
    rec.close(summary)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("plot") / "run.h5"
    write_run(path)
    return path


@pytest.mark.parametrize("name", sorted(FIGURES), ids=sorted(FIGURES))
def test_each_figure_renders_a_png(recording, tmp_path, name):
    (out,) = render(recording, name, tmp_path / f"{name}.png")
    assert out == tmp_path / f"{name}.png"
    data = out.read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 10_000


def test_unknown_figure_lists_the_available_ones(recording, tmp_path):
    with pytest.raises(ValueError, match="unknown figure 'heatmap'") as excinfo:
        render(recording, "heatmap", tmp_path / "x.png")
    assert all(name in str(excinfo.value) for name in FIGURES)
    assert not (tmp_path / "x.png").exists()


def test_pick_place_without_a_pick_place_state_says_so(tmp_path):
    path = tmp_path / "align-only.h5"
    write_run(path, with_pick_place=False)
    with pytest.raises(ValueError, match="no pick-and-place state"):
        render(path, "pick-place", tmp_path / "x.png")


@pytest.mark.parametrize(
    ("summary", "message"),
    [({}, "no summary"), ({"tasks": []}, "no summary")],
    ids=["no-tasks-key", "empty-tasks"],
)
def test_pyramid_without_tasks_says_so(tmp_path, summary, message):
    path = tmp_path / "no-tasks.h5"
    write_run(path, with_pick_place=False, summary=summary)
    with pytest.raises(ValueError, match=message):
        render(path, "pyramid", tmp_path / "x.png")


def test_alignment_figures_need_an_alignment_state(tmp_path):
    path = tmp_path / "idle.h5"
    rec = Recorder(path, metadata={}, clock=lambda: 0.0)
    for i in range(10):
        rec.append_tick([i * DT] + [0.0] * (len(TICK_COLUMNS) - 1), rec.code("idle"), 0)
    rec.close({})
    for name in ("x-feedback", "y-guide"):
        with pytest.raises(ValueError, match="no alignment state"):
            render(path, name, tmp_path / "x.png")
    with pytest.raises(ValueError, match="no alignment state"):
        render(path, "sphere-fit", tmp_path / "x.png")


def test_pick_place_figure_annotates_the_pull_off_and_the_residual_s_share(recording):
    """Issue 14, Must show: the landmarks of the published trace, read off the run (the
    touch-down on a real recording: tests/test_figures.py)."""
    from dualtip.supervisor.records.figures import pick_place
    from dualtip.supervisor.records.hdf5 import load

    fig = pick_place(load(recording), ("task1",)).figure
    texts = [text.get_text() for ax in fig.axes for text in ax.texts]
    pull = next(text for text in texts if text.startswith("pull-off\n"))
    residual = next(text for text in texts if text.startswith("residual "))
    pulled = float(pull.split("\n")[1].split()[0])  # µN below F0, the deepest pull
    held = float(residual.split()[1])
    assert pulled < held < 0
    assert residual.endswith(f", {held / pulled:.2f} of the pull-off)")
