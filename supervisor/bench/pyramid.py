"""``dualtip bench pyramid``: randomized two-layer pyramids (method §5) on the simulated rig.

Each trial generates one pyramid protocol from its seed (`pyramid_protocol`), validates it
as ``dualtip validate`` does (``load_checked``) and runs it headless as ``dualtip run`` does,
the trial seed also seeding the simulator (noise, the ±50 % spread of W, the microscope's
noise, drift). The layout follows ``protocols/pyramid.yaml`` (its header derives it):

- radii uniform in 2–3 µm, one per sphere;
- the first layer a triangle of spheres on the substrate (``_triangle``: sphere 3 pushed to
  ``CLEARANCE`` from the others, sphere 2 set down ``CLEARANCE`` beyond ``r1 + r2`` from
  sphere 1 horizontally): sphere 3 level with sphere 2 at its −x side, sphere 1 above them;
  sphere 4 in the pocket where a sphere of radius ``r4`` touches all three
  (``layout.pocket``); the pocket at (0, 0). Only sphere 1's target is a point: sphere 2
  is placed touching sphere 1 at the angle of that triangle, sphere 3 pushed along +x
  until it touches sphere 1 or 2, sphere 4 placed in the pocket of the three, each
  resolved by the run from its scene estimate;
- sphere 1 starts at the shipped displacement from its target, sphere 2 ``APPROACH`` from
  its target on the far side from sphere 1, each jittered by ±``JITTER`` in x and y;
  sphere 3 starts ``PUSH`` at −x of its notch (pushed along +x); sphere 4 starts
  ``APPROACH`` ± ``JITTER`` from the pocket on the line through the saddle between spheres
  1 and 2 (the lowest pass into the pocket between them, `saddle`);
- sphere 4's ``transport_height``: ``TRAVEL_MARGIN`` inside the lift the z travel allows
  (half of it plus ``alignment.stack_level``, the level a stacking task starts from); the
  supervisor sets its ``k_z`` at the pull-off from the residual force it measures there
  (``dualtip.plugins.detectors.pickplace.pulloff``), nothing is computed from the
  simulator's adhesion.

A trial that cannot be planned is a failure with its reason, not run: sphere 4's bottom
must clear the highest point of its path over the first layer by ``MARGIN`` while hanging
``HANG`` below its pick-up height at that transport height; every task's
displacement and their running sum within the nanostage's x–y travel.

A trial succeeds when the run is ``ok``: it ends in ``done`` with every sphere ``placed`` or
``pushed`` within its tolerance (the rig's ``scene_estimate.tolerance``) of its target, as
the simulator's truth judges it (a relative target resolved from where the other spheres
truly are). Reported: ``success_rate``,
``failures`` (seed, reason), per-sphere median simulated time of its task (first event of
the task to the first event after it), median simulated and wall time per trial, ``rtf``
(total simulated / total wall time; ``rtf_median`` per trial), ``rtf_cpu`` (total simulated
/ total process CPU time of the runs' loops: what the simulator and the supervisor cost,
whatever else the machine runs), placement errors (x–y, nm: median over all spheres of all
run trials, p95, per sphere).
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from dualtip.plugins.sim.config import SimConfig
from dualtip.supervisor.bench import benchmark
from dualtip.supervisor.bench.outcome import ending
from dualtip.supervisor.bench.sweep import Lost, add_options, run_trials
from dualtip.supervisor.cli.main import positive, quiet_option
from dualtip.supervisor.cli.progress import Progress, progress_for
from dualtip.supervisor.estimation.layout import pocket
from dualtip.supervisor.inputs.rig_config import RigConfig, load_model
from dualtip.supervisor.inputs.units import parse_quantity
from dualtip.supervisor.inputs.yaml_lines import InputError
from dualtip.supervisor.run import RunOptions, prepare, summarise

__all__ = ["PlanRefused", "pyramid_bench", "pyramid_protocol", "run_trial", "saddle"]

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "config" / "rig.yaml"
SIM = ROOT / "config" / "sim.yaml"
IDS = ("s1", "s2", "s3", "s4")
CLEARANCE = 20e-9
"""m: gap between the surfaces of neighbouring first-layer spheres (the ``gap`` of their
touching targets, as in protocols/pyramid.yaml)."""
PUSH = 1.5e-6
"""m: how far sphere 3 is pushed along +x into its notch."""
APPROACH = 12e-6
"""m: distance of spheres 2 and 4 from their targets at the start."""
S1_SHIFT = (-8e-6, 9.102e-6)
"""m: sphere 1's start minus its target in the shipped protocol."""
JITTER = 1e-6
"""m: ± uniform jitter of the starts."""
TRAVEL_MARGIN = 0.1e-6
"""m: how far inside the lift the z travel allows sphere 4's transport height is asked."""
HANG = 0.25e-6
"""m: how far a carried sphere hangs below its pick-up height after the pull-off and slide."""
MARGIN = 50e-9
"""m: least clearance of sphere 4's bottom over the first layer the plan accepts."""
MAX_TIME = 600.0
"""s: simulated-time limit of a trial."""


class PlanRefused(ValueError):
    """A randomized pyramid that cannot be built within the rig's travel (the reason)."""


def _triangle(r: tuple[float, ...]) -> np.ndarray:
    """First-layer centres (x, y, z=r), rows s1, s2, s3: s3 level with s2 at its −x side,
    s1 above. Sphere 3, pushed along the substrate, ends with its surface ``CLEARANCE``
    from the others' (spheres of different radii on the substrate are then
    ``√((r_i + r_j + gap)² − (r_i − r_j)²)`` apart horizontally); sphere 2, lowered
    vertically beside sphere 1, is ``r_1 + r_2 + CLEARANCE`` from it horizontally, so that
    it meets no overhang of a larger neighbour on the way down. Origin at s3."""

    def pushed(i: int, j: int) -> float:
        return math.sqrt((r[i] + r[j] + CLEARANCE) ** 2 - (r[i] - r[j]) ** 2)

    d12, d13, d23 = r[0] + r[1] + CLEARANCE, pushed(0, 2), pushed(1, 2)
    x1 = (d13**2 - d12**2 + d23**2) / (2.0 * d23)
    y1 = math.sqrt(d13**2 - x1**2)
    return np.array([[x1, y1, r[0]], [d23, 0.0, r[1]], [0.0, 0.0, r[2]]])


def _lowered_gap(r1: float, r2: float) -> float:
    """The gap (m) between the surfaces of spheres ``r1 + r2 + CLEARANCE`` apart
    horizontally on the substrate."""
    return math.sqrt((r1 + r2 + CLEARANCE) ** 2 + (r1 - r2) ** 2) - r1 - r2


def _resting(xy: np.ndarray, r4: float, centres: np.ndarray, radii) -> float:
    """Centre height (m) a sphere of radius ``r4`` at x–y ``xy`` needs to clear ``centres``."""
    z = r4
    for centre, radius in zip(centres, radii, strict=True):
        reach = radius + r4
        horizontal = math.hypot(xy[0] - centre[0], xy[1] - centre[1])
        if horizontal < reach:
            z = max(z, centre[2] + math.sqrt(reach * reach - horizontal * horizontal))
    return z


def saddle(centres: np.ndarray, radii, r4: float, samples: int = 401) -> np.ndarray:
    """x–y (m) of the lowest pass of a sphere of radius ``r4`` over the segment between
    spheres 1 and 2 (``centres[:2]``)."""
    points = np.linspace(centres[0, :2], centres[1, :2], samples)
    heights = [_resting(p, r4, centres[:2], radii[:2]) for p in points]
    return points[int(np.argmin(heights))]


def _path_clearance(start, target, r4: float, centres, radii, samples: int = 801) -> float:
    """Highest bottom height (m) sphere 4 needs along its straight path to the pocket."""
    points = np.linspace(start, target, samples)[:-1]
    return max(_resting(p, r4, centres, radii) for p in points) - r4


def _travel_errors(starts: dict, targets: dict, half: float) -> list[str]:
    stage = np.zeros(2)
    errors = []
    for sphere in IDS:
        shift = np.asarray(targets[sphere]) - np.asarray(starts[sphere])
        stage -= shift
        for value, what in ((shift, "displacement"), (stage, "running nanostage position")):
            if np.any(np.abs(value) > half):
                errors.append(f"{sphere}: {what} {value * 1e6} µm beyond ±{half * 1e6:.3g} µm")
    return errors


def pyramid_protocol(seed: int, feedback: str = "assist", rig: RigConfig | None = None,
                     sim_overrides: dict | None = None) -> dict:
    """The randomized pyramid of trial ``seed`` as a protocol document (deterministic per
    seed); raises `PlanRefused` when it cannot be built. ``rig``: the configuration it is
    planned for (default: config/rig.yaml); ``sim_overrides``: the protocol's
    ``sim_overrides`` (e.g. ``{"map_error": {"position": 0.6e-6}}``)."""
    rig = rig or load_model(RigConfig, RIG)
    rng = np.random.default_rng([seed, 5])
    radii = tuple(float(r) for r in rng.uniform(2e-6, 3e-6, 4))
    layer = _triangle(radii[:3])
    top = np.array(pocket(list(zip(layer, radii[:3], strict=True)), radii[3]))
    layer[:, :2] -= top[:2]
    top[:2] = 0.0
    targets = {sphere: layer[k, :2] for k, sphere in enumerate(IDS[:3])} | {"s4": top[:2]}
    away = targets["s2"] - targets["s1"]
    over = saddle(layer, radii, radii[3])
    starts = {
        "s1": targets["s1"] + S1_SHIFT + rng.uniform(-JITTER, JITTER, 2),
        "s2": targets["s2"] + APPROACH * away / np.linalg.norm(away)
              + rng.uniform(-JITTER, JITTER, 2),
        "s3": targets["s3"] - (PUSH, 0.0),
        "s4": (APPROACH + rng.uniform(-JITTER, JITTER)) * over / np.linalg.norm(over),
    }
    errors = _travel_errors(starts, targets, rig.stages.nanostage.travel[0] / 2.0)
    needed = _path_clearance(starts["s4"], targets["s4"], radii[3], layer, radii[:3])
    lift = rig.stages.nanostage.travel[2] / 2.0 + rig.alignment.stack_level - TRAVEL_MARGIN
    if lift - HANG - needed < MARGIN:
        errors.append(f"s4 (r = {radii[3] * 1e6:.3f} µm) must pass {needed * 1e6:.3f} µm above "
                      f"the substrate over the first layer (r = "
                      f"{', '.join(f'{r * 1e6:.3f}' for r in radii[:3])} µm); lifted "
                      f"{lift * 1e6:.3g} µm (within the nanostage's z travel) it hangs "
                      f"{HANG * 1e6:.3g} µm lower: {(lift - HANG - needed) * 1e9:.0f} nm to "
                      f"spare, {MARGIN * 1e9:.0f} nm needed")
    if errors:
        raise PlanRefused("; ".join(errors))
    angle = math.degrees(math.atan2(away[1], away[0])) % 360.0
    tasks: list[dict] = [
        {"kind": "pick_place", "sphere": "s1", "target": [float(v) for v in targets["s1"]],
         "feedback": feedback},
        {"kind": "pick_place", "sphere": "s2", "feedback": feedback,
         "target": {"touching": "s1", "angle": f"{angle:.9g} deg",
                    "gap": _lowered_gap(radii[0], radii[1])}},
        {"kind": "push", "sphere": "s3", "target": {"touching": ["s1", "s2"],
                                                     "gap": CLEARANCE}},
        {"kind": "pick_place", "sphere": "s4", "target": {"pocket": ["s1", "s2", "s3"]},
         "feedback": feedback, "place_on": "spheres", "transport_height": lift},
    ]
    return {
        "name": f"pyramid bench trial {seed}",
        "rig": str(RIG),
        "sim": str(SIM),
        "seed": seed,
        "scene": {"spheres": [{"id": sphere, "position": [float(v) for v in starts[sphere]],
                               "radius": radius} for sphere, radius in zip(IDS, radii,
                                                                           strict=True)]},
        "tasks": tasks,
    } | ({"sim_overrides": sim_overrides} if sim_overrides else {})


def _task_times(events: list[tuple[float, str, str, str]], end: float) -> dict[str, float]:
    """Sphere id → simulated time (s) from its task's first event to the next task's (or
    the run's end)."""
    starts: dict[int, float] = {}
    for t, _, _, dest in events:
        head = dest.partition(".")[0]
        if head.startswith("task"):
            starts.setdefault(int(head[4:]), t)
    times = {}
    for index, sphere in enumerate(IDS, start=1):
        if index in starts:
            times[sphere] = starts.get(index + 1, end) - starts[index]
    return times


def run_trial(seed: int, feedback: str, workdir: Path | None = None,
              max_time: float = MAX_TIME, sim_overrides: dict | None = None,
              progress: Progress | None = None) -> dict:
    """Plan, validate and run trial ``seed``: its outcome (``ok``, ``reason``, times, the
    summary's per-sphere errors). The protocol stays in ``workdir`` as ``pyramid<seed>.yaml``
    (None: a temporary directory of its own); ``progress`` shows the run while it ticks (in
    this process only)."""
    if workdir is None:
        with tempfile.TemporaryDirectory(prefix="dualtip-bench-pyramid-") as tmp:
            return run_trial(seed, feedback, Path(tmp), max_time, sim_overrides, progress)
    try:
        document = pyramid_protocol(seed, feedback, sim_overrides=sim_overrides)
    except PlanRefused as refused:
        return {"seed": seed, "ok": False, "planned": False, "reason": f"unplannable: {refused}"}
    path = workdir / f"pyramid{seed}.yaml"
    path.write_text(yaml.safe_dump(document))
    try:
        run = prepare(RunOptions(protocol=path, max_time=max_time))
    except InputError as error:
        return {"seed": seed, "ok": False, "planned": False, "reason": f"invalid: {error}"}
    with (progress or Progress(False)).watch(run, f"seed {seed}"):
        cpu = time.process_time()
        run.loop.run()
        cpu = time.process_time() - cpu
    summary = summarise(run)
    errors = {t["sphere"]: t["error_nm"] for t in summary["tasks"]
              if t.get("error_nm") is not None}
    reason = []
    end = None
    if summary["final_state"] != "done":
        sup = run.supervisor
        end = ending(run.events, sup.state, sup.fault_reason, summary.get("reason"))
        reason.append(f"{'.'.join(p for p in (end['task'], end['phase']) if p)} at "
                      f"{end['t_s']:.1f} s, final state {summary['final_state']}: "
                      f"{end['reason']}")
    reason.extend(f"{t['sphere']} {t['outcome']}" + (
        f" {t['error_nm']:.0f} nm off" if t.get("error_nm") is not None else "") + _fell(t)
        for t in summary["tasks"] if t["outcome"] not in ("placed", "pushed"))
    return {"seed": seed, "ok": summary["ok"] and not reason, "planned": True,
            "reason": "; ".join(reason) or None, "ending": end,
            "sim_time_s": summary["sim_time_s"], "wall_time_s": summary["wall_time_s"],
            "cpu_time_s": cpu, "task_times_s": _task_times(run.events, summary["sim_time_s"]),
            "errors_nm": errors}


FELL = 0.5e-6
"""m: a sphere ending this far below its target's height fell (rolled off what held it)."""


def _fell(task: dict) -> str:
    """`` (fell …)`` when a task's sphere ended well below its target's height (the truth's
    ``final_m`` against ``target_m``), else ``""``."""
    final, target, radius = task.get("final_m"), task.get("target_m"), task.get("radius_m")
    if not final or not target or target[2] - final[2] < FELL:
        return ""
    where = "onto the substrate" if radius and final[2] < radius + 50e-9 else "lower"
    return (f" (fell {where}: ended at z {final[2] * 1e6:.2f} µm, its target at "
            f"{target[2] * 1e6:.2f} µm)")


def _median(values) -> float | None:
    return float(np.median(values)) if len(values) else None


def summarise_trials(trials: list[dict], feedback: str) -> dict:
    """The bench's figures over ``trials`` (see the module's docstring)."""
    run = [t for t in trials if t["planned"]]
    errors = np.array([e for t in run for e in t["errors_nm"].values()])
    sim_total = sum(t["sim_time_s"] for t in run)
    wall_total = sum(t["wall_time_s"] for t in run)
    cpu = [t["cpu_time_s"] for t in run if t.get("cpu_time_s") is not None]
    cpu_total = sum(cpu) if len(cpu) == len(run) else 0.0
    return {
        "feedback": feedback,
        "trials": len(trials),
        "success_rate": sum(t["ok"] for t in trials) / len(trials) if trials else None,
        "failures": [{"seed": t["seed"], "reason": t["reason"]}
                     | ({"ending": t["ending"]} if t.get("ending") else {})
                     for t in trials if not t["ok"]],
        "per_sphere_sim_time_median_s": {
            sphere: _median([t["task_times_s"][sphere] for t in run
                             if sphere in t["task_times_s"]]) for sphere in IDS},
        "sim_time_median_s": _median([t["sim_time_s"] for t in run]),
        "wall_time_median_s": _median([t["wall_time_s"] for t in run]),
        "rtf": sim_total / wall_total if wall_total > 0 else None,
        "rtf_median": _median([t["sim_time_s"] / t["wall_time_s"] for t in run
                               if t["wall_time_s"] > 0]),
        "rtf_cpu": sim_total / cpu_total if cpu_total > 0 else None,
        "placement_error_median_nm": _median(errors),
        "placement_error_p95_nm": float(np.percentile(errors, 95)) if len(errors) else None,
        "placement_error_median_nm_per_sphere": {
            sphere: _median([t["errors_nm"][sphere] for t in run if sphere in t["errors_nm"]])
            for sphere in IDS},
    }


def truth_errors(map_error: float | None = None, map_radius_error: float | None = None,
                 calibration_spread: float | None = None) -> tuple[dict, dict]:
    """The simulator's truth against what the supervisor is told, for a bench: the
    ``sim_overrides`` that set it (empty for config/sim.yaml's own) and the figures in use
    (``map_error_m``: ``position`` σ and ``radius`` bound, m; ``calibration_spread``).
    ``map_radius_error`` defaults to ⅔ of ``map_error`` when only that is given (the method's
    0.2 µm for 0.3 µm), so that ``map_error=0`` is the perfect map."""
    sim = load_model(SimConfig, SIM)
    overrides: dict = {}
    if map_error is not None and map_radius_error is None:
        map_radius_error = map_error * 2.0 / 3.0
    if map_error is not None:
        overrides.setdefault("map_error", {})["position"] = map_error
    if map_radius_error is not None:
        overrides.setdefault("map_error", {})["radius"] = map_radius_error
    if calibration_spread is not None:
        overrides["calibration_spread"] = calibration_spread
    used = {
        "map_error_m": {
            "position": sim.map_error.position if map_error is None else map_error,
            "radius": sim.map_error.radius if map_radius_error is None else map_radius_error},
        "calibration_spread": (sim.calibration_spread if calibration_spread is None
                               else calibration_spread),
    }
    return overrides, used


def pyramid_bench(*, trials: int, seed: int, feedback: str, keep: Path | None = None,
                  map_error: float | None = None, map_radius_error: float | None = None,
                  calibration_spread: float | None = None, workers: int | None = 1,
                  scheduler: str | None = None, progress: Progress | None = None) -> dict:
    """``trials`` randomized pyramids from ``seed`` (trial seeds ``seed·100000 + k``); the
    generated protocols are written to ``keep`` when given (else each trial's temporary
    directory). ``map_error`` etc.: the simulator's truth against the map and the
    calibration (`truth_errors`; None: config/sim.yaml's), stated in the result. The trials
    run on ``workers`` processes or the Dask ``scheduler`` (`sweep.run_trials`); a trial lost
    on the way is a failure saying so. ``progress`` counts the trials (and shows each run
    when they run in this process)."""
    overrides, used = truth_errors(map_error, map_radius_error, calibration_spread)
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
    progress = progress or Progress(False)
    inline = scheduler is None and workers == 1
    seeds = [seed * 100_000 + k for k in range(trials)]
    jobs = [(s, feedback, keep, MAX_TIME, overrides, progress if inline else None)
            for s in seeds]
    succeeded = [0, 0]
    with progress.trials(trials, "pyramids") as advance:
        def done(_, outcome) -> None:
            succeeded[0] += bool(isinstance(outcome, dict) and outcome["ok"])
            succeeded[1] += 1
            advance(f"{succeeded[0]}/{succeeded[1]} succeeded")

        outcomes = run_trials(run_trial, jobs, workers=workers, scheduler=scheduler, done=done)
    results = [
        {"seed": s, "ok": False, "planned": False, "reason": f"lost: {outcome.reason}"}
        if isinstance(outcome, Lost) else outcome
        for s, outcome in zip(seeds, outcomes, strict=True)]
    return summarise_trials(results, feedback) | {"seed": seed} | used


def _configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trials", type=positive(int), default=20, help="pyramids (default 20)")
    parser.add_argument("--seed", type=int, default=0,
                        help="first seed; trial k runs seed·100000 + k (default 0)")
    parser.add_argument("--feedback", choices=("feel", "assist"), default="assist",
                        help="pick-and-place feedback scheme (default assist)")
    parser.add_argument("--keep", type=Path, metavar="DIR",
                        help="write the generated protocols to DIR (pyramid<seed>.yaml)")
    parser.add_argument("--map-error", type=length, metavar="LEN",
                        help="σ per axis of each sphere's true centre about the map (e.g. "
                             "0.6um; 0um: the perfect map); default config/sim.yaml's")
    parser.add_argument("--map-radius-error", type=length, metavar="LEN",
                        help="bound of each true radius about the map's (default ⅔ of "
                             "--map-error when that is given, else config/sim.yaml's)")
    parser.add_argument("--calibration-spread", type=fraction, metavar="X",
                        help="relative σ of the simulator's constants about rig.yaml's "
                             "calibration (e.g. 0.03; 0: perfect); default config/sim.yaml's")
    parser.add_argument("--json", action="store_true",
                        help="print the results as one JSON object on the last line")
    quiet_option(parser)
    add_options(parser)


def length(text: str) -> float:
    """An argparse type: a length with its unit (``0.6um``, ``0um``), ≥ 0, in m."""
    try:
        value = parse_quantity(text, "m", unit_required=True)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text!r}")
    return value


def fraction(text: str) -> float:
    """An argparse type: a relative spread in [0, 0.5]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 <= value <= 0.5:
        raise argparse.ArgumentTypeError(f"must lie within 0–0.5, got {text!r}")
    return value


def _print_table(result: dict) -> None:
    print(f"map error σ {result['map_error_m']['position'] * 1e6:.2g} µm (radius "
          f"±{result['map_error_m']['radius'] * 1e6:.2g} µm), calibration spread "
          f"{result['calibration_spread']:.2g}")
    print(f"{result['feedback']}: success {result['success_rate']:.2f} over "
          f"{result['trials']} trials, rtf {result['rtf'] or 0:.1f} (by CPU "
          f"{result['rtf_cpu'] or 0:.1f}), simulated "
          f"{result['sim_time_median_s'] or 0:.1f} s, wall {result['wall_time_median_s'] or 0:.2f}"
          f" s per trial (median)")
    print(f"{'sphere':>6} {'t_sim s':>8} {'error nm':>9}")
    for sphere in IDS:
        t = result["per_sphere_sim_time_median_s"][sphere]
        e = result["placement_error_median_nm_per_sphere"][sphere]
        print(f"{sphere:>6} {t if t is not None else math.nan:>8.1f} "
              f"{e if e is not None else math.nan:>9.1f}")
    print(f"placement error median {result['placement_error_median_nm'] or math.nan:.1f} nm, "
          f"p95 {result['placement_error_p95_nm'] or math.nan:.1f} nm")
    for failure in result["failures"]:
        print(f"  seed {failure['seed']}: {failure['reason']}")


@benchmark("pyramid", "randomized two-layer pyramids: success rate, time, error (method §5)",
           _configure)
def pyramid_command(args: argparse.Namespace) -> int:
    if args.trials < 1:
        raise InputError("--trials", 0, "trials", f"expected at least 1, got {args.trials}")
    with (progress := progress_for(args)):
        result = pyramid_bench(trials=args.trials, seed=args.seed, feedback=args.feedback,
                               keep=args.keep, map_error=args.map_error,
                               map_radius_error=args.map_radius_error,
                               calibration_spread=args.calibration_spread,
                               workers=args.workers, scheduler=args.scheduler,
                               progress=progress)
    if not args.json:
        _print_table(result)
    else:
        print(json.dumps(result))
    return 0
