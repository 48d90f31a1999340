"""``dualtip bench guide``: Monte Carlo localisation of the grasp line on the simulated rig.

Each trial runs the real supervisor (``dualtip run``'s wiring) on a seeded simulated rig
with one sphere of random radius (2–3 µm) at a random position, the default noise, drift and
piezotube hysteresis, and the simulated operator; the run stops once every requested tip
has its guide. The bench, unlike the loop, reads the simulator's truth to score (the run's
evaluator, ``Run.evaluator``):

- ``error``: the fitted ``y0`` mapped to the sample frame at the moment of localisation,
  minus the sphere centre's y. The map is the offset between the tip apex's true y and the
  coordinate its points are recorded in (Tip I: minus the nanostage readback; Tip II: the
  piezotube command, which has no readback, so the hysteresis and creep accumulated while
  exploring are part of the error).
- ``crlb``: the Cramér–Rao bound on ``y0`` (`dualtip.supervisor.estimation.sphere_fit.crlb_y0`)
  from the trial's own kept points, placed at the tip's true positions, for the true
  centre, radius and tip height and the amplitude noise alone (``tapping.noise``), each
  point's information scaled by the amplitude curve's slope there (the tip's curve as the
  supervisor identified it on its approach: the simulator's own is not read); aggregated as
  the rms of the per-trial bounds; ``crlb_ratio`` = ``rms_nm / crlb_nm``.
- ``crlb_model``: the bound for the model ``drifting`` fits
  (`dualtip.supervisor.estimation.drift_fit.crlb_y0_drifting`): the same points, times and
  truth, with the radius (the scene's σ), the tip height (rig ``guide.height_sigma``), the
  sample's random walk (rig ``scene_estimate.drift``), the identified curve's own error
  (`AmplitudeCurve.gap_factor`) and, for Tip II, the tube's creep (rig
  ``piezotube_model.creep``) as nuisances with those priors (`sphere_fit.drifting_priors`,
  the estimator's own): never below ``crlb``;
  ``crlb_model_ratio`` = ``rms_nm / crlb_model_nm``.
- ``time_to_localise_s``: simulated time from entering the tip's ``explore`` to the
  accepted fit (median over the trials that localised); ``failures``: trials with no guide
  within ``max_time`` or ending otherwise.

Every estimator explores with the same seeds (common random numbers): trajectories are
identical until an estimator refuses where another accepts.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from dualtip.supervisor.bench import benchmark
from dualtip.supervisor.bench.outcome import describe, ending
from dualtip.supervisor.bench.sweep import Lost, add_options, run_trials
from dualtip.supervisor.cli.main import length, positive, quiet_option
from dualtip.supervisor.cli.progress import Progress, progress_for
from dualtip.supervisor.estimation.drift_fit import DriftModel, crlb_y0_drifting
from dualtip.supervisor.estimation.sphere_fit import (
    ESTIMATORS,
    crlb_y0,
    drifting_priors,
)
from dualtip.supervisor.run import RunOptions, prepare

__all__ = ["Trial", "guide_bench", "run_trial", "summarise_trials"]

ROOT = Path(__file__).resolve().parents[2]
GRID_N = (12, 20, 25, 30, 40)
GRID_D = (0.05e-6, 0.1e-6, 0.2e-6, 0.3e-6, 0.4e-6)
TIPS = ("I", "II")


@dataclass(slots=True)
class Trial:
    """One tip's outcome in one trial (lengths in m, times in s; nan when not localised)."""

    tip: str
    estimator: str
    error: float = math.nan
    crlb: float = math.nan
    crlb_model: float = math.nan
    time_to_localise: float = math.nan
    refusals: int = 0
    seed: int | None = None
    ending: dict | None = None
    """Where the trial's run ended when this tip was not localised (`outcome.ending`: task,
    phase, time, reason); None when it was."""


@dataclass(slots=True)
class _Watch:
    """Tick observer: scores each tip's fit on the tick it is accepted."""

    tips: tuple[str, ...]
    run: object = None
    scored: dict = field(default_factory=dict)

    def __call__(self, reading, sig, handle, cmd) -> None:
        task = self.run.supervisor.run.task
        for tip in self.tips:
            if tip in task.fits and tip not in self.scored:
                self.scored[tip] = self._score(tip, task, reading, sig)

    def _score(self, tip, task, reading, sig) -> tuple[float, float, float, float]:
        truth = self.run.evaluator
        centre, radius = truth.sphere(task.task.sphere)
        tx, ty, tz = truth.tip(tip)
        if tip == "I":
            fx, fy = -reading.nanostage[0], -reading.nanostage[1]
        else:
            fx, fy = sig.tip_x, sig.tip_y
        fit = task.fits[tip]
        error = fit.y0 + (ty - fy) - centre[1]
        points, amplitudes = task.contact_points[tip]
        sample_xy = points[:, :2] + (tx - fx, ty - fy)
        curve = task.amplitude_curves.get(tip)
        slope = 1.0 if curve is None else np.array([curve.slope(a) for a in amplitudes])
        bound = crlb_y0(sample_xy, centre[:2], radius, tz, truth.amplitude_noise, slope)
        model_bound = self._model_bound(tip, task, sample_xy, centre, radius, tz, slope)
        return error, bound, model_bound, sig.t

    def _model_bound(self, tip, task, sample_xy, centre, radius, tz, slope) -> float:
        """`crlb_y0_drifting` for the trial's points with ``drifting``'s priors (m)."""
        supervisor = self.run.supervisor.run
        times = task.collectors[tip].times
        height_sigma, creep = drifting_priors(supervisor.config, tip, piezotube=tip == "II")
        model = DriftModel(
            rate=supervisor.config.scene_estimate.drift,
            radius_sigma=supervisor.scene.radius_sigma(task.task.sphere),
            height_sigma=height_sigma,
            sigma=self.run.evaluator.amplitude_noise,
            creep=creep)
        curve = task.amplitude_curves.get(tip)
        factor = None if curve is None else curve.gap_factor(task.contact_points[tip][1])
        return crlb_y0_drifting(sample_xy, times, centre[:2], radius, tz, slope,
                                t_ref=float(times.max()), height_time=float(times.min()),
                                model=model, curve_factor=factor)


def _protocol(path: Path, seed: int, rng: np.random.Generator, n: int, d: float,
              estimator: str, sim_overrides: dict, compensate: bool,
              rig_overrides: dict) -> None:
    """A one-sphere protocol: radius uniform in 2–3 µm, centre uniform in ±2 µm; the rig's
    ``rig_overrides`` under the bench's own ``n``, ``d``, estimator and compensation."""
    radius = float(rng.uniform(2e-6, 3e-6))
    x, y = (float(v) for v in rng.uniform(-2e-6, 2e-6, 2))
    overrides = _merged(rig_overrides, {
        "guide": {"points": n, "spacing": d, "estimator": estimator},
        "piezotube_model": {"compensate": compensate}})
    document = {
        "name": f"guide bench trial {seed}",
        "rig": str(ROOT / "config" / "rig.yaml"),
        "sim": str(ROOT / "config" / "sim.yaml"),
        "seed": seed,
        "rig_overrides": overrides,
        "sim_overrides": sim_overrides,
        "scene": {"spheres": [{"id": "s1", "position": [x, y], "radius": radius}]},
        "tasks": [{"kind": "pick_place", "sphere": "s1", "target": [x + 12e-6, y]}],
    }
    path.write_text(yaml.safe_dump(document))


def _merged(base: dict, top: dict) -> dict:
    """``base`` with ``top``'s values over it, nested blocks merged key by key."""
    merged = dict(base)
    for key, value in top.items():
        below = merged.get(key)
        merged[key] = (_merged(below, value) if isinstance(below, dict)
                       and isinstance(value, dict) else value)
    return merged


def run_trial(seed: int, tips: tuple[str, ...], n: int, d: float, estimator: str,
              workdir: Path | None = None, max_time: float = 120.0,
              sim_overrides: dict | None = None, compensate: bool = True,
              progress: Progress | None = None,
              rig_overrides: dict | None = None) -> list[Trial]:
    """Run one seeded trial; one `Trial` per requested tip. ``sim_overrides`` is a
    protocol's ``sim_overrides`` block (e.g. ``{"sample_drift": 0}``), ``rig_overrides`` its
    ``rig_overrides`` (e.g. ``{"guide": {"height_sigma": {"II": 40e-9}}}``); ``compensate``
    switches the supervisor's piezotube hysteresis compensation (rig ``piezotube_model``). The
    trial's protocol is written to ``workdir`` (None: a temporary directory of its own);
    ``progress`` shows the trial's run while it ticks (in this process only)."""
    if workdir is None:
        with tempfile.TemporaryDirectory(prefix="dualtip-bench-guide-") as tmp:
            return run_trial(seed, tips, n, d, estimator, Path(tmp), max_time, sim_overrides,
                             compensate, progress, rig_overrides)
    rng = np.random.default_rng([seed, 7])
    path = workdir / f"trial{seed}.yaml"
    _protocol(path, seed, rng, n, d, estimator, sim_overrides or {}, compensate,
              rig_overrides or {})
    watch = _Watch(tips)
    run = prepare(RunOptions(protocol=path, max_time=max_time), observers=(watch,))
    watch.run = run
    with (progress or Progress(False)).watch(run, f"{estimator} seed {seed}"):
        loop, clock = run.loop, run.setup.clock
        loop.start()
        deadline = clock.now()
        while (len(watch.scored) < len(tips) and not run.supervisor.finished
               and deadline < max_time):
            loop.tick()
            deadline += loop.dt
            clock.wait_until(deadline)
    trials = []
    sup = run.supervisor
    task = sup.run.task
    for tip in tips:
        trial = Trial(tip, estimator, refusals=task.notes.get(f"refusals_{tip}", 0), seed=seed)
        if tip in watch.scored:
            trial.error, trial.crlb, trial.crlb_model, t_fit = watch.scored[tip]
            entered = next(t for t, _, _, dest in run.events
                           if dest == f"task1.align{tip}.explore")
            trial.time_to_localise = t_fit - entered
        else:
            collector = task.collectors.get(tip)
            kept = 0 if collector is None else len(collector.points)
            refusal = task.notes.get(f"last_refusal_{tip}")
            trial.ending = ending(
                run.events, sup.state, sup.fault_reason,
                f"no guide for Tip {tip} within {max_time:g} s ({kept} of {n} points kept"
                + (f"; last fit refused: {refusal}" if refusal else "") + ")")
        trials.append(trial)
    return trials


def summarise_trials(trials: list[Trial]) -> dict:
    """The figures of one (tip, estimator) over its trials (nm, s)."""
    ok = [t for t in trials if math.isfinite(t.error)]
    errors = np.array([t.error for t in ok]) * 1e9
    bounds = np.array([t.crlb for t in ok]) * 1e9
    model_bounds = np.array([t.crlb_model for t in ok]) * 1e9
    entry = {"tip": trials[0].tip, "name": trials[0].estimator, "trials": len(trials),
             "failures": len(trials) - len(ok),
             "failed_trials": [{"seed": t.seed} | t.ending
                               for t in trials if not math.isfinite(t.error)]}
    if not ok:
        return entry | dict.fromkeys(("rms_nm", "median_abs_nm", "p95_nm", "bias_nm", "crlb_nm",
                                      "crlb_ratio", "crlb_model_nm", "crlb_model_ratio",
                                      "time_to_localise_s"))
    rms = float(np.sqrt(np.mean(errors**2)))
    crlb = float(np.sqrt(np.mean(bounds**2)))
    crlb_model = float(np.sqrt(np.mean(model_bounds**2)))
    return entry | {
        "rms_nm": rms,
        "median_abs_nm": float(np.median(np.abs(errors))),
        "p95_nm": float(np.percentile(np.abs(errors), 95)),
        "bias_nm": float(np.mean(errors)),
        "crlb_nm": crlb,
        "crlb_ratio": rms / crlb if crlb > 0 else None,
        "crlb_model_nm": crlb_model,
        "crlb_model_ratio": rms / crlb_model if crlb_model > 0 else None,
        "time_to_localise_s": float(np.median([t.time_to_localise for t in ok])),
        "refusals_mean": float(np.mean([t.refusals for t in trials])),
    }


def guide_bench(*, tips: tuple[str, ...], n: int, d: float, trials: int,
                estimators: tuple[str, ...], seed: int,
                sim_overrides: dict | None = None, compensate: bool = True,
                rig_overrides: dict | None = None, workers: int | None = 1,
                scheduler: str | None = None,
                progress: Progress | None = None, advance=None) -> list[dict]:
    """Every (tip, estimator) summary for ``trials`` seeded trials at ``n`` points, ``d`` m,
    on the simulator's and the rig's defaults changed by ``sim_overrides`` and
    ``rig_overrides`` (see `run_trial`); the trials
    run on ``workers`` processes or the Dask ``scheduler`` (`sweep.run_trials`). A trial
    lost on the way counts as a failure of each of its tips and in ``lost``. ``progress``
    shows each trial's run when they run in this process; ``advance(detail)`` is called as
    each trial's result arrives."""
    inline = scheduler is None and workers == 1
    jobs = [(seed * 100_000 + k, tips, n, d, name, None, 120.0, sim_overrides, compensate,
             progress if inline else None, rig_overrides)
            for name in estimators for k in range(trials)]

    def done(index: int, _) -> None:
        if advance is not None:
            advance(f"n = {n}, d = {d * 1e6:g} µm, {estimators[index // trials]}")

    outcomes = run_trials(run_trial, jobs, workers=workers, scheduler=scheduler, done=done)
    results = []
    for e, name in enumerate(estimators):
        by_tip: dict[str, list[Trial]] = {tip: [] for tip in tips}
        lost = 0
        for k, outcome in enumerate(outcomes[e * trials:(e + 1) * trials]):
            if isinstance(outcome, Lost):
                lost += 1
                end = {"task": "", "phase": "", "t_s": 0.0, "reason": f"lost: {outcome.reason}"}
                outcome = [Trial(tip, name, seed=seed * 100_000 + k, ending=end) for tip in tips]
            for trial in outcome:
                by_tip[trial.tip].append(trial)
        results.extend(summarise_trials(by_tip[tip]) | {"lost": lost} for tip in tips)
    return results


def _configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tip", choices=("I", "II", "both"), default="both",
                        help="which tip's alignment to localise (default both)")
    parser.add_argument("--n", type=positive(int), default=12,
                        help="contact points before the fit (at least 4)")
    parser.add_argument("--d", type=length, default="0.3 um", help="minimum spacing (with units)")
    parser.add_argument("--trials", type=positive(int), default=None,
                        help="trials per estimator (default 8; 5 per cell with --grid)")
    parser.add_argument("--estimator", default="all",
                        help=f"estimator NAME ({', '.join(sorted(ESTIMATORS))}), several "
                             "as NAME,NAME, or all (default)")
    parser.add_argument("--seed", type=int, default=0,
                        help="first seed; trial k runs seed·100000 + k (default 0)")
    parser.add_argument("--no-compensation", action="store_true",
                        help="leave the piezotube's hysteresis uncompensated")
    parser.add_argument("--sim", action="append", default=[], metavar="KEY=VALUE",
                        help="override a simulator value, e.g. sample_drift=0 or "
                        "piezotube.hysteresis=0 (repeatable)")
    parser.add_argument("--rig", action="append", default=[], metavar="KEY=VALUE",
                        help="override a rig.yaml value, e.g. guide.height_sigma.II='40 nm' "
                        "(repeatable; --n, --d, --estimator and --no-compensation win)")
    parser.add_argument("--grid", action="store_true",
                        help="also run the n × d grid the method explored, n ∈ "
                             f"{{{', '.join(map(str, GRID_N))}}} × d ∈ "
                             f"{{{', '.join(f'{d * 1e6:g}' for d in GRID_D)}}} µm (long)")
    parser.add_argument("--json", action="store_true",
                        help="print the results as one JSON object on the last line")
    quiet_option(parser)
    add_options(parser)


def _overrides(items: list[str], flag: str = "--sim") -> dict:
    """``["a.b=1 nm", ...]`` as a nested overrides block (values parsed as YAML); a bad item
    is an error of ``flag``."""
    from dualtip.supervisor.inputs.yaml_lines import InputError

    overrides: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise InputError(flag, 0, item, "expected KEY=VALUE")
        *parents, leaf = key.split(".")
        node = overrides
        for parent in parents:
            node = node.setdefault(parent, {})
        node[leaf] = yaml.safe_load(value)
    return overrides


def _check_overrides(seed: int, n: int, d: float, estimator: str, sim: dict,
                     compensate: bool, rig: dict) -> None:
    """Validate the first trial's protocol, so that a bad ``--sim`` or ``--rig`` key is one
    error (``InputErrors``) before any trial runs, not a lost trial each."""
    from dualtip.supervisor.run import load_checked

    with tempfile.TemporaryDirectory(prefix="dualtip-bench-guide-") as tmp:
        path = Path(tmp) / f"trial{seed * 100_000}.yaml"
        _protocol(path, seed * 100_000, np.random.default_rng([seed * 100_000, 7]), n, d,
                  estimator, sim, compensate, rig)
        load_checked(RunOptions(protocol=path))


def _print_table(rows: list[dict], grid: bool = False) -> None:
    """One row per (tip, estimator), and per (n, d) with ``grid`` (nm, s)."""
    cell = f"{'n':>3} {'d µm':>5} " if grid else ""
    print(f"{cell}{'tip':>3} {'estimator':>13} {'rms':>7} {'med|e|':>7} {'p95':>7} {'bias':>7} "
          f"{'crlb':>6} {'ratio':>6} {'crlb_m':>6} {'ratio':>6} {'t_loc':>6} fail  (nm, s)")
    for r in rows:
        def f(key, fmt="7.1f", r=r):
            return format(r[key], fmt) if r.get(key) is not None else "   -  "
        where = f"{r['n']:>3} {r['d_m'] * 1e6:>5.2f} " if grid else ""
        print(f"{where}{r['tip']:>3} {r['name']:>13} {f('rms_nm')} {f('median_abs_nm')} "
              f"{f('p95_nm')} {f('bias_nm')} {f('crlb_nm', '6.2f')} {f('crlb_ratio', '6.2f')} "
              f"{f('crlb_model_nm', '6.2f')} {f('crlb_model_ratio', '6.2f')} "
              f"{f('time_to_localise_s', '6.2f')} {r['failures']}/{r['trials']}")
    for r in rows:
        for failed in r.get("failed_trials", ()):
            print(f"  Tip {r['tip']} {r['name']}: {describe(failed['seed'], failed)}")


@benchmark("guide", "Monte Carlo localisation of the grasp line (method §3)", _configure)
def guide_command(args: argparse.Namespace) -> int:
    from dualtip.supervisor.inputs.yaml_lines import InputError

    d = args.d
    if args.n < 4:
        raise InputError("--n", None, "", f"needs at least 4 contact points, got {args.n}")
    tips = TIPS if args.tip == "both" else (args.tip,)
    names = (tuple(sorted(ESTIMATORS)) if args.estimator == "all"
             else tuple(args.estimator.split(",")))
    for name in names:
        if name not in ESTIMATORS:
            raise InputError("--estimator", 0, "estimator",
                             f"unknown estimator {name!r}; available: {', '.join(ESTIMATORS)}")
    started = time.perf_counter()
    trials = args.trials or 8
    sim = _overrides(args.sim)
    rig = _overrides(args.rig, "--rig")
    _check_overrides(args.seed, args.n, d, names[0], sim, not args.no_compensation, rig)
    common = {"estimators": names, "seed": args.seed, "sim_overrides": sim, "rig_overrides": rig,
              "compensate": not args.no_compensation, "workers": args.workers,
              "scheduler": args.scheduler}
    cell_trials = args.trials or 5
    total = len(names) * (trials + (len(GRID_N) * len(GRID_D) * cell_trials if args.grid else 0))
    with (progress := progress_for(args)), progress.trials(total) as advance:
        common |= {"progress": progress, "advance": advance}
        rows = guide_bench(tips=tips, n=args.n, d=d, trials=trials, **common)
        grid = []
        for n in GRID_N if args.grid else ():
            for spacing in GRID_D:
                for row in guide_bench(tips=tips, n=n, d=spacing, trials=cell_trials, **common):
                    grid.append({"n": n, "d_m": spacing} | row)
    output = {"estimators": rows, "n": args.n, "d_m": d, "trials": trials, "seed": args.seed,
              "compensation": common["compensate"], "sim_overrides": sim, "rig_overrides": rig}
    if args.grid:
        output["grid"] = grid
    output["wall_time_s"] = time.perf_counter() - started
    if not args.json:
        _print_table(rows)
        if args.grid:
            print(f"grid: {cell_trials} trials per cell")
            _print_table(grid, grid=True)
    print(json.dumps(output) if args.json else f"wall time {output['wall_time_s']:.1f} s")
    return 0
