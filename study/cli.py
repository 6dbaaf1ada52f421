"""The ``kneewalker`` command line, with the study API the composition root of the project.

Every sub-command turns a :class:`kneewalker.walker.errors.WalkerError` (bad URDF, bad
file, bad argument, failed solve) into one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from kneewalker.planning.collocation import METHODS
from kneewalker.planning.gait import FITS
from kneewalker.planning.gait_nlp import COSTS, MAX_STARTS, GaitOptions
from kneewalker.planning.optimize import CANONICAL_SEGMENTS, CANONICAL_TOLERANCE
from kneewalker.planning.reach import NEAR_REACH, pinned
from kneewalker.study.controllers import (
    CONTROLLERS,
    controller_entry,
    controller_names,
    passive_ankle_constraints,
)
from kneewalker.study.limits import MAX_MASS_SCALE, MAX_PORT
from kneewalker.walker import validate
from kneewalker.walker.defaults import DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME
from kneewalker.walker.domains import SEPARATION_SPEED
from kneewalker.walker.errors import InvalidArgumentError, WalkerError
from kneewalker.walker.settings import BACKENDS, CLOCKS, WalkSettings

EXIT_USAGE = 2
#: ``add(name, func, help)``: a sub-command's parser, made by :func:`build_parser`.
AddCommand = Callable[[str, Callable[[argparse.Namespace], int], str], argparse.ArgumentParser]
#: ``kneewalker gait``'s multi-start: starts of the default plan.
CLI_STARTS = 4
#: IPOPT iterations at most of ``gait --double-support F --free-duration`` (the free solve takes 2,000 or so).
FREE_DURATION_ITERATIONS = 4000
#: A check failed: ``kneewalker audit`` read the file and ran every check; ``kneewalker gait`` wrote the gait and
#: printed the checks it fails (torques far above the body's range, the fit's impact mismatch, ...) as warnings.
EXIT_CHECKS_FAILED = 1


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("kneewalker")
    except PackageNotFoundError:
        return "(not installed)"


def _biped(args: argparse.Namespace):
    from kneewalker.walker.biped import Biped

    return Biped.from_urdf(args.urdf) if args.urdf else Biped.default()


def _output_file(path: Path | None, suffix: str | None = None) -> None:
    """Refuse, before any work, an output file that names an existing folder (or lacks ``suffix``)."""
    if path is not None and path.is_dir():
        raise InvalidArgumentError(f"{path}: is a folder, not an output file")
    if path is not None and suffix is not None and path.suffix.lower() != suffix:
        raise InvalidArgumentError(f"{path}: the figure is written as PNG; name it ...{suffix}")


def _output_folder(path: Path) -> None:
    """Refuse, before any work, an output folder that names an existing file."""
    if path.exists() and not path.is_dir():
        raise InvalidArgumentError(f"{path}: is a file, not an output folder")


def cmd_info(args: argparse.Namespace) -> int:
    """Print the walker's body parameters."""
    biped = _biped(args)
    body = biped.body
    print(f"walker '{body.name}' from {body.path}")
    print(f"  total mass            {body.total_mass:8.3f} kg")
    print(f"  leg length (hip-sole) {body.leg_length:8.3f} m")
    print(f"  foot radius R         {body.foot_radius:8.3f} m  (arc centre {body.foot_centre_below_knee:.3f} m "
          "below the knee)")
    print(f"  hip (HAT) point mass  {body.hip_mass:8.3f} kg")
    print("  segment       mass kg  length m  COM from proximal m  I about COM kg m^2")
    for label, seg in (("thigh", body.thigh), ("shank+foot", body.shank)):
        print(f"  {label:<12} {seg.mass:8.3f} {seg.length:9.3f} {seg.com:20.3f} {seg.inertia:19.4f}")
    print(f"  links  (stance shank, stance thigh, swing thigh, swing shank): {', '.join(body.link_names)}")
    print(f"  joints (stance knee, hip, swing knee): {', '.join(body.joint_names)}")
    return 0


DEFAULT_GAIT_PATH = Path("gait.json")


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def load_or_plan_gait(gait_path: Path | None, biped, quiet: bool = False, hzd: bool = False,
                      two_domain: bool = False):
    """The gait of ``gait_path``, or the default gait planned now (what ``kneewalker gait`` makes).

    With ``hzd`` the default is the passive-ankle gait with virtual constraints (``kneewalker gait --hzd``); with
    ``two_domain`` the file may also hold a two-domain step (``kneewalker gait --double-support``).
    """
    from kneewalker.planning import DEFAULT_HZD_DEGREE, Gait, GaitOptions, optimize_gait
    from kneewalker.planning.two_domain_gait import load_gait_file
    from kneewalker.walker.simulator import require_same_body

    if gait_path is not None:
        gait = Gait.load(gait_path) if not two_domain else load_gait_file(gait_path)
        require_same_body(gait.body, biped, f"{gait_path} (planned for {Path(gait.urdf).name or 'an unnamed walker'})")
        return gait
    if not quiet:
        _progress(f"planning the default {'passive-ankle HZD ' if hzd else ''}gait (no --gait given) ...")
    options = GaitOptions.similar(biped)
    if hzd:
        return optimize_gait(biped, options, passive_ankle=True, virtual_constraint_degree=DEFAULT_HZD_DEGREE)
    return optimize_gait(biped, options)


def print_human_profile(gait, biped) -> None:
    """The gait's stride against the normative human curves of its speed class, both stride mappings."""
    from kneewalker.planning.human import gait_profile, normative_class

    profiles = {m: gait_profile(gait, biped, m) for m in ("time", "phase")}
    phase = profiles["phase"]
    norm = normative_class(phase.speed_class)
    print(f"human-likeness against Schwartz et al. 2008, class '{phase.speed_class.replace('_', ' ')}' "
          f"(dimensionless speed {phase.speed:.2f}; the class {norm.speed[0]:.2f} +- {norm.speed[1]:.2f}; foot-off at "
          f"{100 * norm.foot_off:.0f}% of the cycle)")
    print("  curve            RMS, time-normalised   RMS, phase-normalised   inside mean +- 1 sd (phase)")
    for k, name in enumerate(("thigh angle", "knee flexion", "hip moment", "knee moment")):
        unit = "deg" if k < 2 else "N m/kg"
        pair = [(p.angles + p.moments)[k] for p in profiles.values()]
        print(f"  {name:<16} {pair[0].rms:8.3g} {unit:<12} {pair[1].rms:10.3g} {unit:<12} "
              f"{100 * pair[1].within_sd:8.0f}%")
    print(f"  gait profile score (thigh, knee): {profiles['time'].gps:.1f} deg time-normalised, {phase.gps:.1f} deg "
          "phase-normalised")
    print("  the model cannot match: " + "; ".join(phase.limits))


def _human_tradeoff(args: argparse.Namespace, biped, guess) -> int:
    """``gait --human-weights``: the gaits at each weight, a table and a figure of what human-likeness costs."""
    from kneewalker.planning.tradeoff import human_tradeoff
    from kneewalker.study.robustness import parse_range
    from kneewalker.viz.plots import plot_human_tradeoff

    weights = parse_range(args.human_weights.replace(" ", ""), "--human-weights", limit=50, allow_zero=True)
    for w in weights:
        validate.weight("--human-weights", w, validate.MAX_HUMAN_WEIGHT)
    _output_file(args.output)
    _progress(f"planning {len(weights)} gaits at human-cost weights {', '.join(f'{w:g}' for w in weights)} ...")
    points = human_tradeoff(biped, weights, step_time=args.step_time, step_length=args.step_length,
                            method=args.method, segments=args.segments, initial_guess=guess, fit=args.fit,
                            refine=not args.no_refine, tolerance=args.tolerance)
    print("weight   GPS phase   GPS time   torque effort    peak knee   replay error")
    print("              deg         deg      (N m)^2       N m/kg        rad")
    for p in points:
        print(f"{p.weight:6g} {p.gps_phase:10.2f} {p.gps_time:10.2f} {p.torque_effort:12.1f} "
              f"{p.peak_knee_per_kg:11.2f} {p.gait.checks.replay_error:12.1e}")
        print(f"  wrote {p.gait.save(args.output.with_name(f'{args.output.stem}_w{p.weight:g}.json'))}")
    figure = args.output.with_name(f"{args.output.stem}_human_tradeoff.png")
    print(f"wrote {plot_human_tradeoff(points, figure)}")
    return 0


def _similar_defaults(args: argparse.Namespace, biped) -> None:
    """Fill a missing --step-length / --step-time from the default gait scaled to this body (and say so)."""
    from kneewalker.planning.gait_nlp import similar_step

    length, step_time = similar_step(biped)
    scaled = [f"{name} {value:.3g} {unit}" for name, value, unit, given in (
        ("step length", length, "m", args.step_length), ("step time", step_time, "s", args.step_time))
        if given is None]
    args.step_length = length if args.step_length is None else args.step_length
    args.step_time = step_time if args.step_time is None else args.step_time
    if scaled and (length, step_time) != (DEFAULT_STEP_LENGTH, DEFAULT_STEP_TIME):
        _progress(f"{' and '.join(scaled)} scaled from the default walker's by dynamic similarity (leg "
                  f"{biped.body.leg_length:.3f} m)")


def cmd_gait(args: argparse.Namespace) -> int:
    """Optimize a periodic gait and save it."""
    from kneewalker.planning import DEFAULT_HZD_DEGREE, Gait, optimize_gait
    from kneewalker.planning.optimize import gait_warnings

    if args.hzd_max_multiplier is not None and not args.hzd:
        raise InvalidArgumentError("--hzd-max-multiplier needs --hzd (it bounds the zero dynamics of the virtual "
                                   "constraints)")
    biped = _biped(args)
    guess = Gait.load(args.warm_start) if args.warm_start else None
    _similar_defaults(args, biped)
    _output_file(args.output)
    _output_file(args.plot, ".png")
    if (args.free_duration or args.moment_weight) and args.double_support is None:
        raise InvalidArgumentError("--free-duration and --moment-weight are options of a two-domain step: add "
                                   "--double-support F")
    if args.step_lengths is not None or args.speeds is not None:
        return _gait_family(args, biped, guess)
    if args.human_weights is not None:
        return _human_tradeoff(args, biped, guess)
    if args.double_support is not None:
        return _two_domain_gait(args, biped, guess)
    _progress(f"optimizing: step time {args.step_time:.4g} s, step length {args.step_length:.4g} m, cost {args.cost}, "
              f"{args.method} with {args.segments} segments ...")
    from kneewalker.study.parallel import worker_pool

    with worker_pool(args.workers if args.starts > 1 else 1) or contextlib.nullcontext() as pool:
        gait = optimize_gait(biped, step_time=args.step_time, step_length=args.step_length, cost=args.cost,
                             human_weight=args.human_weight,
                             method=args.method, segments=args.segments, initial_guess=guess, fit=args.fit,
                             refine=not args.no_refine, tolerance=args.tolerance,
                             passive_ankle=args.passive_ankle or args.hzd,
                             virtual_constraint_degree=DEFAULT_HZD_DEGREE if args.hzd else None,
                             max_zero_dynamics_multiplier=args.hzd_max_multiplier, friction=args.friction,
                             starts=args.starts, pool=pool)
    s = gait.solver
    c = gait.checks
    print(f"solver: {s.status}, {s.iterations} iterations, {s.seconds:.2f} s "
          f"(+ {s.build_seconds:.2f} s NLP build, {s.setup_seconds:.2f} s solver set-up), "
          f"objective {s.objective:.6g}")
    print(f"  all passes: {s.iterations_total} iterations, {s.total_seconds:.2f} s with the checks")
    compiled = f", derivatives of {s.compiled_pieces} of {s.pieces} pieces compiled" if s.pieces else ""
    print(f"  NLP: {s.variables} variables, {s.constraints} constraints{compiled}")
    if s.optima:
        far = max(o["distance"] for o in s.optima)
        count = "1 distinct optimum" if len(s.optima) == 1 else f"{len(s.optima)} distinct optima"
        print(f"  multi-start: {s.starts} starts, {count} within 1% of the best cost on the canonical mesh "
              f"({CANONICAL_SEGMENTS} segments)"
              + (f", up to {far:.1e} rad apart: " + ", ".join(f"{o['objective']:.6g} ({o['starts']} starts)"
                                                          for o in s.optima) if len(s.optima) > 1 else ""))
    reach = s.touchdown_reach
    print(f"  step length {gait.step_length:g} m: {100 * gait.step_length / reach:.1f}% of the reach at touchdown "
          f"({reach:.3f} m within the joint ranges)"
          + ("; the touchdown pose is pinned near it, so torques grow fast" if pinned(gait.step_length, reach) else ""))
    print("checks (numeric walker):")
    print(f"  max collocation defect       {c.max_defect:.2e}")
    mesh = np.asarray(s.mesh or gait.mesh)
    print(f"  segment replay error         max {c.replay_error:.1e} rad (segment {c.replay_worst_segment + 1} of "
          f"{gait.segments}), median {c.replay_error_median:.1e} rad; tolerance "
          + (f"{s.replay_tolerance:.0e}" if s.replay_tolerance else "none (not refined)"))
    print(f"  mesh                         {gait.segments} segments after {s.refinements or 0} refinement(s), "
          f"{1000 * mesh.min() * gait.step_time:.1f} to {1000 * mesh.max() * gait.step_time:.1f} ms wide")
    print(f"  periodicity error            {c.periodicity_error:.2e}")
    print(f"  polynomial fit error         {c.fit_error:.2e} rad")
    print(f"  fit impact mismatch          {c.fit_impact_mismatch:.3f} (rad, rad/s)")
    print(f"  min swing-foot clearance     {1000 * c.min_clearance:.1f} mm (middle 80% of the step)")
    print(f"  min knee flexion             {np.degrees(c.min_knee_flexion):.2f} deg")
    print(f"  min normal force             {c.min_normal_force:.1f} N; friction ratio needed "
          f"{c.max_friction_ratio:.2f}")
    warnings = gait_warnings(gait, friction=args.friction, total_mass=biped.total_mass)
    for warning in warnings:
        print(f"  warning: {warning}")
    vc = gait.virtual_constraints
    if vc is not None:
        from kneewalker.study.passive_ankle import orbit_summary

        orbit = orbit_summary(biped, gait)
        print(f"virtual constraints: Bézier degree {vc.degree} in the hip-over-foot phase, "
              f"theta {vc.theta_start:+.4f} to {vc.theta_end:+.4f} rad; the ankle is passive")
        print(f"  zero dynamics: restricted Poincaré multiplier {orbit.multiplier:.3f} "
              f"({'stable' if orbit.exists and orbit.multiplier < 1 else 'no stable orbit'}), fixed point "
              f"{orbit.fixed_point_vs_gait:.1e} from the gait's phase rate")
    print_human_profile(gait, biped)
    peak = np.abs(gait.grid_T).max(axis=0)
    print("  peak torque (ankle, stance knee, hip, swing knee): " + ", ".join(f"{x:.1f}" for x in peak) + " N m ("
          + ", ".join(f"{x / biped.total_mass:.2f}" for x in peak) + " N m/kg)")
    out = gait.save(args.output)
    print(f"wrote {out}")
    if args.plot:
        from kneewalker.viz.plots import plot_gait_tile

        print(f"wrote {plot_gait_tile(biped, gait, args.plot)}")
    if warnings:
        print(f"kneewalker: the gait is written, but {len(warnings)} of its checks failed (see the warnings above)",
              file=sys.stderr)
        return EXIT_CHECKS_FAILED
    return 0


def _two_domain_gait(args: argparse.Namespace, biped, guess) -> int:
    """``gait --double-support F``: the one-domain gait, then the step over double and single support from it."""
    from kneewalker.planning import optimize_gait
    from kneewalker.planning.human import froude_speed, gait_profile, normative_class, speed_class_of, torque_effort
    from kneewalker.planning.two_domain_nlp import TwoDomainOptions, optimize_two_domain_gait

    if args.cost == "lagrangian" or args.passive_ankle or args.hzd:
        raise InvalidArgumentError("--double-support plans with the torque or the human cost and an ankle torque at "
                                   "each foot: drop --cost lagrangian, --passive-ankle and --hzd")
    options = TwoDomainOptions(GaitOptions(step_time=args.step_time, step_length=args.step_length,
                                           method=args.method, segments=args.segments, cost=args.cost,
                                           human_weight=args.human_weight, friction=args.friction),
                               args.double_support, args.double_support_segments,
                               max_iter=FREE_DURATION_ITERATIONS if args.free_duration else TwoDomainOptions.max_iter,
                               moment_weight=args.moment_weight, free_duration=args.free_duration).validated()
    _progress(f"optimizing the one-domain gait first (step time {args.step_time:.4g} s, step length "
              f"{args.step_length:.4g} m, cost {args.cost}) ...")
    single = optimize_gait(biped, step_time=args.step_time, step_length=args.step_length, method=args.method,
                           segments=args.segments, initial_guess=guess, fit=args.fit, refine=not args.no_refine,
                           tolerance=args.tolerance, cost=args.cost, human_weight=args.human_weight,
                           friction=args.friction)
    _progress(f"optimizing the step over two domains: {100 * args.double_support:.0f}% of it in double support "
              f"({args.double_support_segments} segments), then single support ({args.segments} segments)"
              + (", then the share let go ..." if args.free_duration else " ..."))
    gait = optimize_two_domain_gait(biped, options, initial_guess=single, progress=_progress)
    s, c = gait.solver, gait.check(biped)
    norm = normative_class(speed_class_of(froude_speed(gait.step_length / gait.step_time, biped)))
    one_domain = torque_effort(single)
    print(f"solver: {s.status}, {s.iterations} iterations, {s.seconds:.2f} s (+ {s.build_seconds:.2f} s NLP build); "
          f"{s.variables} variables, {s.constraints} constraints")
    bound = ""
    if args.free_duration:  # where the planner put it, and whether a bound held it there (to a tenth of a percent
        # of the step: IPOPT stops inside its bounds)
        share = gait.double_support_fraction
        at = next((b for b in (validate.MIN_DOUBLE_SUPPORT, validate.MAX_DOUBLE_SUPPORT) if abs(share - b) < 1e-3),
                  None)
        bound = f"; planned from {100 * args.double_support:.0f}%" + (
            "" if at is None else f", stopped at its bound of {100 * at:g}%")
    print(f"double support: {100 * gait.double_support_fraction:.1f}% of the cycle "
          f"({1000 * gait.double_support.duration:.0f} ms per step{bound}); the {norm.name} class spends "
          f"{100 * norm.double_support_fraction:.1f}%")
    print(f"torque cost {gait.torque_cost():.4g} N^2 m^2, {gait.torque_cost() / one_domain:.2f}x the one-domain "
          f"gait's {one_domain:.4g} (same body, step and run)")
    peaks = gait.peak_torques()
    print("peak torque " + ", ".join(f"{k} {v:.1f}" for k, v in peaks.items()) + " N m ("
          + ", ".join(f"{v / biped.total_mass:.2f}" for v in peaks.values()) + " N m/kg)")
    print("against the class (gait profile score, deg; moments' RMS deviation, N m/kg):")
    for name, planned in (("two-domain", gait), ("one-domain", single)):
        time_profile, phase_profile = gait_profile(planned, biped, "time"), gait_profile(planned, biped, "phase")
        print(f"  {name:<11} GPS {time_profile.gps:5.2f} time-normalised, {phase_profile.gps:5.2f} phase-normalised; "
              f"knee moment {time_profile.moments[1].rms:.3f} / {phase_profile.moments[1].rms:.3f}, hip moment "
              f"{time_profile.moments[0].rms:.3f} / {phase_profile.moments[0].rms:.3f}")
    print("checks (numeric walker):")
    print(f"  segment replay error         double support {c.replay_error_double:.1e} rad, single support "
          f"{c.replay_error_single:.1e} rad (uniform meshes, not refined)")
    print(f"  periodicity error            {c.periodicity_error:.1e} (through the numeric strike into double "
          "support)")
    print(f"  trailing foot in double support: up to {1000 * c.trailing_height:.3f} mm off the ground, its contact "
          f"point up to {1000 * c.trailing_speed:.2f} mm/s; lifts off at F_n = 0")
    print(f"  min normal force             stance {c.min_stance_force:.1f} N, trailing {c.min_trailing_force:.1f} N")
    print(f"  friction ratio needed        {c.max_friction_ratio:.2f} (both feet, and the new stance foot's strike "
          "impulse)" + ("" if args.friction is None else f"; the floor's mu {args.friction:g}"))
    print(f"  the strike                   a single-support strike would lift the trailing foot at "
          f"{1000 * c.strike_separation:.1f} mm/s: it stays (below {1000 * SEPARATION_SPEED:.0f} mm/s)")
    out = gait.save(args.output)
    print(f"wrote {out}")
    if args.plot:
        from kneewalker.viz.plots import plot_two_domain_gait

        print(f"wrote {plot_two_domain_gait(biped, gait, args.plot)}")
    return 0


def _gait_family(args: argparse.Namespace, biped, guess) -> int:
    """``gait --step-lengths`` / ``--speeds``: a continuation, a table of peak torques and costs of transport."""
    from kneewalker.planning import DEFAULT_HZD_DEGREE, optimize_gaits
    from kneewalker.study.robustness import parse_range

    if args.step_lengths is not None and args.speeds is not None:
        raise InvalidArgumentError("give one of --step-lengths and --speeds, not both")
    common = {"cost": args.cost, "method": args.method, "segments": args.segments, "fit": args.fit,
              "refine": not args.no_refine, "tolerance": args.tolerance, "initial_guess": guess,
              "passive_ankle": args.passive_ankle or args.hzd,
              "virtual_constraint_degree": DEFAULT_HZD_DEGREE if args.hzd else None,
              "max_zero_dynamics_multiplier": args.hzd_max_multiplier}
    if args.speeds is None:
        values = parse_range(args.step_lengths, "--step-lengths", limit=100)
        what, members = f"step lengths {values[0]:g} to {values[-1]:g} m at step time {args.step_time:g} s", \
            {"step_lengths": values, "step_time": args.step_time}
    else:
        values = parse_range(args.speeds, "--speeds", limit=100)
        what, members = f"speeds {values[0]:g} to {values[-1]:g} m/s at step length {args.step_length:g} m", \
            {"speeds": values, "step_length": args.step_length}

    def progress(index: int, length: float, step_time: float) -> None:
        if index == 0:  # every member is checked by now: an error before this leaves one line
            _progress(f"optimizing {len(values)} gaits by continuation over {what}")
        _progress(f"  gait {index + 1} of {len(values)}: step length {length:g} m, step time {step_time:.3f} s ...")

    family = optimize_gaits(biped, on_member=progress, **members, **common)
    print("step length m  step time s  speed m/s  reach %  iterations  "
          "peak |T| N m (ankle, stance knee, hip, swing knee)  cost of transport")
    for gait in family:
        peak = np.abs(gait.grid_T).max(axis=0)
        print(f"  {gait.step_length:11.3f} {gait.step_time:12.3f} {gait.walking_speed:10.3f} "
              f"{100 * gait.step_length / gait.solver.touchdown_reach:8.1f} {gait.solver.iterations_total:11d}  "
              + ", ".join(f"{x:6.1f}" for x in peak)
              + f"{'':14s}{gait.cost_of_transport(biped.total_mass):.3f}")
    near = [g for g in family if pinned(g.step_length, g.solver.touchdown_reach)]
    if near:
        print(f"note: {', '.join(f'{g.step_length:g}' for g in near)} m within {100 * (1 - NEAR_REACH):.0f}% of the "
              f"reach at touchdown ({near[0].solver.touchdown_reach:.3f} m, set by the knee-flexion and "
              "thigh-angle ranges): the touchdown pose is pinned there, so torques and solve times grow fast")
    stem, suffix = args.output.stem, args.output.suffix or ".json"
    for gait, value in zip(family, values, strict=True):
        name = f"{stem}_{value:.3f}{suffix}" if args.speeds is None else f"{stem}_{value:.3f}mps{suffix}"
        print(f"wrote {gait.save(args.output.with_name(name))}")
    return 0


def _torque_limits(args: argparse.Namespace) -> np.ndarray | None:
    """Limits from --torque-limits a,b,c,d and/or --ankle-limit X (N m); None if neither."""

    limits = np.full(4, np.inf)
    given = False
    if getattr(args, "torque_limits", None):
        parts = args.torque_limits.split(",")
        try:
            values = [float(p) if p.strip().lower() not in ("", "inf", "none") else np.inf for p in parts]
        except ValueError as exc:
            raise InvalidArgumentError(f"--torque-limits must be 4 numbers a,b,c,d (N m), got {args.torque_limits!r}"
                                       ) from exc
        if len(values) != 4 or any(not v >= 0 for v in values):
            raise InvalidArgumentError(f"--torque-limits must be 4 numbers >= 0 a,b,c,d (N m), "
                                       f"got {args.torque_limits!r}")
        limits = np.array(values)
        given = True
    if getattr(args, "ankle_limit", None) is not None:
        if not args.ankle_limit >= 0:
            raise InvalidArgumentError(f"--ankle-limit must be >= 0 (N m), got {args.ankle_limit}")
        limits[0] = args.ankle_limit
        given = True
    return limits if given else None


def print_metrics(result) -> None:
    """The run's summary lines (steps, failure, errors, torques, chatter, speed)."""
    from kneewalker.walker.result import JOINTS

    m = result.metrics()
    print(f"steps completed: {m.steps_completed} of {m.steps_requested}")
    if result.failure is None:
        print("failure: none")
    else:
        f = result.failure
        print(f"failure: {f.reason} at t = {f.time:.3f} s in step {f.step + 1} ({f.detail})")
    print(f"  {'joint':<12} {'max |e| rad':>12} {'RMS e rad':>11} {'max |T| N m':>12} {'chatter N m/s':>14}")
    for i, name in enumerate(JOINTS):
        print(f"  {name:<12} {m.max_abs_error[i]:12.5f} {m.rms_error[i]:11.5f} "
              f"{m.max_abs_torque[i]:12.2f} {m.chatter[i]:14.1f}")
    print(f"energy per step: {m.energy_per_step:.1f} J of positive actuator work; "
          f"{m.energy_lost_per_impact:.2f} J lost per impact")
    pulled = "yes" if m.stance_foot_pulled else "no"
    cone = result.info.friction
    if cone is None:
        print(f"min normal force: {m.min_normal_force:.1f} N (stance foot pulled: {pulled}); "
              f"friction ratio needed: {m.max_friction_ratio:.2f}")
    else:
        sliding = sum(e.sliding for e in result.impacts)
        print(f"floor: mu {cone['static']:g}, mu_k {cone['kinetic']:g}; min normal force {m.min_normal_force:.1f} N")
        print(f"  slides: {m.slides} ({sliding} of {len(result.impacts)} heel strikes slid); slip "
              f"{1000 * m.slip_distance:.2f} mm in all, {m.sliding_energy:.2f} J taken by friction")
    setup = float(result.info.setup_seconds)
    built = f" (before it, {setup:.1f} s to build the compiled closed loop for this walker, once per machine)" \
        if setup > 0.5 else ""
    print(f"wall time: {m.wall_time:.3f} s; real-time factor: {m.real_time_factor:.1f}x{built}")


def cmd_simulate(args: argparse.Namespace) -> int:
    """Track a gait with a controller through several steps."""
    from kneewalker.study import StudyContext, run_scenario
    from kneewalker.study.scenarios import torque_warnings
    from kneewalker.walker.biped import Biped

    floor = _floor(args)
    biped = _biped(args)
    limits = _torque_limits(args)
    plant = Biped.from_urdf(args.plant_urdf) if args.plant_urdf else None
    _output_file(args.output)
    _output_file(args.plot, ".png")
    hzd = controller_entry(args.controller).passive_ankle
    gait = load_or_plan_gait(args.gait, biped, hzd=hzd, two_domain=True)
    if hzd:
        passive_ankle_constraints(gait)  # before any walking: a gait HZD cannot use is an argument error
    two_domain = not hasattr(gait, "grid_T")  # a step over double and single support
    context = StudyContext(biped, gait, WalkSettings(args.backend, args.clock, **floor))
    _progress(f"simulating {controller_entry(args.controller).title} for {args.steps} steps ...")
    result = run_scenario(context, args.controller, steps=args.steps, torque_limits=limits,
                          mass_scale=1.0 if args.mass_scale is None else args.mass_scale, plant=plant,
                          omega_n=args.omega_n)
    print_metrics(result)
    planned = np.array(list(gait.peak_torques().values())[:4]) if two_domain else np.abs(gait.grid_T).max(axis=0)
    for warning in torque_warnings(result, planned):
        print(f"warning: {warning}")
    if result.double_supports:
        delays = [1000 * e.liftoff_delay for e in result.double_supports]
        print(f"double support: {len(result.double_supports)} of {len(result.impacts) + 1} steps began in it; the "
              f"trailing foot lifted off {min(delays):+.1f} to {max(delays):+.1f} ms from the plan; peak push-off "
              f"{np.abs(result.push_off).max():.1f} N m")
    if hzd:
        vc = gait.virtual_constraints
        y = np.abs(vc.output(result.q, result.v)[0]).max(axis=1)
        print(f"virtual constraints: max |y| {y.max():.2e} rad over the walk, {y[len(y) // 2:].max():.2e} rad "
              f"over its second half; max |ankle torque| {np.abs(result.T[:, 0]).max():.1e} N m "
              "(the errors above are against the gait's time course, which HZD does not follow: it is "
              "paced by the phase)")
    if args.output:
        print(f"wrote {result.save(args.output)}")
    if args.plot:
        from kneewalker.viz.plots import plot_simulation

        print(f"wrote {plot_simulation(result, args.plot)}")
    return 0


def cmd_reduce(args: argparse.Namespace) -> int:
    """Reduce a humanoid's URDF to the walker; with --walk, plan its gait and walk it."""
    from kneewalker.control.robots import ROBOTS, robot_urdf
    from kneewalker.walker.humanoid import reduce_humanoid

    source = robot_urdf(args.robot) if args.robot in ROBOTS and not Path(args.robot).exists() else Path(args.robot)
    joints = None
    if args.joints is not None:
        joints = tuple(n.strip() for n in args.joints.split(","))
        if len(joints) != 3 or not all(joints):
            raise InvalidArgumentError(f"--joints must name three joints, hip,knee,ankle; got {args.joints!r}")
    _output_file(args.output, ".urdf")
    if args.walk:
        from kneewalker.study.humanoids import humanoid_table, humanoid_walk

        _progress(f"reducing {source.name}, planning its gait and walking it 4 steps with CTM, SMC and the QP ...")
        walk = humanoid_walk(source, args.output, name=args.robot if args.robot in ROBOTS else source.stem,
                             joints=joints, foot_radius=args.foot_radius)
        body = walk.body
    else:
        body = reduce_humanoid(source, joints=joints, foot_radius=args.foot_radius)
        body.write_urdf(args.output)
    t, sh = body.thigh, body.shank
    print(f"{body.name} ({source.name}), {body.total_mass:.2f} kg: leg joints {', '.join(body.joints)}")
    print(f"  thigh           {t.mass:7.3f} kg  {t.length:.4f} m  COM {t.com:.4f} m from the hip   I "
          f"{t.inertia:.4f} kg m^2")
    print(f"  shank with foot {sh.mass:7.3f} kg  {sh.length:.4f} m  COM {sh.com:.4f} m from the knee  I "
          f"{sh.inertia:.4f} kg m^2")
    print(f"  HAT             {body.hip_mass:7.3f} kg at the hip; foot radius {body.foot_radius:.4f} m "
          f"({body.foot_radius_from})")
    limits = ", ".join("none" if not np.isfinite(x) else f"{x:g}" for x in body.torque_limits)
    print(f"  torque limits (ankle, stance knee, hip, swing knee): {limits} N m")
    if args.walk:
        print(humanoid_table([walk]))
    print(f"wrote {args.output}")
    return 0


def cmd_audit(args: argparse.Namespace) -> int:
    """Audit a result or gait file: every recorded figure recomputed; exit 1 when a check fails."""
    from kneewalker.planning.gait import FORMAT as GAIT_FORMAT
    from kneewalker.planning.gait import Gait
    from kneewalker.planning.gait_audit import audit_gait
    from kneewalker.walker.biped import Biped
    from kneewalker.walker.files import read_json
    from kneewalker.walker.result import FORMAT as RESULT_FORMAT
    from kneewalker.walker.result import SimResult

    data = read_json(args.file, "result or gait")
    kind = data.get("format") if isinstance(data, dict) else None
    if kind == RESULT_FORMAT:
        if args.friction is not None:
            raise InvalidArgumentError("--friction is for a gait file; a result records its floor")
        result = SimResult.from_dict(data, source=str(args.file))
        plant = Biped.from_urdf(args.plant_urdf) if args.plant_urdf else None
        _progress(f"replaying {len(result.t)} samples ...")
        report = result.audit(plant, replay=args.replay)
    elif kind == GAIT_FORMAT:
        if args.plant_urdf is not None:
            raise InvalidArgumentError("--plant-urdf is for a result file; a gait is audited with --urdf")
        gait = Gait.from_dict(data, source=str(args.file))
        report = audit_gait(gait, _biped(args) if args.urdf else None, friction=args.friction)
    else:
        raise InvalidArgumentError(f"{args.file}: neither a kneewalker result nor a gait (format {kind!r})")
    print(report.table())
    return 0 if report.passed else EXIT_CHECKS_FAILED


def cmd_reproduce(args: argparse.Namespace) -> int:
    """Rerun the paper's whole study and write the report."""
    from kneewalker.study.claims import AGREES, DIFFERS, NOT_TESTED
    from kneewalker.study.ensemble import StudyChoices, ensemble_design
    from kneewalker.study.paper import QUICK, StudySettings, reproduce

    if args.scheduler and not args.ensemble:
        raise InvalidArgumentError("--scheduler distributes the ensemble's configurations: it needs --ensemble")
    floor = _floor(args)
    if args.friction is not None and (args.ensemble or args.future_work or args.human_timing):
        raise InvalidArgumentError("--friction sets the floor of the paper's study; --ensemble, --future-work and "
                                   "--human-timing run on their own floors: give them without --friction")
    _output_folder(args.output)
    design = ensemble_design(StudyChoices(fit=args.fit, clock=args.clock)) if args.ensemble else None
    settings = QUICK if args.quick else StudySettings(steps=args.steps, long_steps=args.long_steps)
    settings = replace(settings, html=not args.no_html, fit=args.fit, backend=args.backend, clock=args.clock,
                       ensemble=None if design is None else tuple(design), future_work=args.future_work,
                       human_timing=args.human_timing, **floor)
    results = reproduce(args.output, settings, urdf=args.urdf, workers=args.workers, scheduler=args.scheduler,
                        progress=_progress)
    counts = results.verdict_counts()
    print(f"paper claims: {counts[AGREES]} agree, {counts[DIFFERS]} differ, {counts[NOT_TESTED]} not tested "
          f"(of {len(results.claims)}; rules in the report)")
    for c in results.claims:
        r = c.robustness
        word = f", {r.word} ({r.agrees}/{r.of} agree)" if r else ""
        print(f"  [{c.verdict}{word}] {c.experiment}: {c.claim} -- ours: {c.ours}")
        if r and r.remedy:
            print(f"      over the ensemble: {r.remedy}")
    if results.ensemble is None:
        print(f"robustness over numerical choices: not run (it does not fit reproduce's time budget); "
              f"`kneewalker reproduce --ensemble` reruns every claim over {len(ensemble_design())} configurations")
    else:
        robustness = results.ensemble.robustness()
        print(f"ensemble: {len(results.ensemble.configurations)} configurations in {results.ensemble.wall_time:.1f} "
              f"s; {sum(r.word == 'robust' for r in robustness)} of {len(robustness)} claims robust")
    figures = sum(name.endswith(".png") for name in results.files)
    others = len(results.files) - figures
    print(f"wrote {args.output / 'report.md'}, {args.output / 'results.json'}, {figures} figures"
          + (f" and {others} animation{'s' if others > 1 else ''}" if others else "")
          + f" in {results.wall_time:.1f} s")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Robustness map over controllers x ankle limits x plant mass scales."""
    from kneewalker.study.parallel import Payload, ProgressBar, Workers
    from kneewalker.study.robustness import SweepGrid, parse_range, sweep

    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    unknown = [c for c in controllers if c not in controller_names()]
    if not controllers or unknown:
        raise InvalidArgumentError(f"--controllers must be a comma list of {', '.join(controller_names())}, "
                                   f"got {args.controllers!r}")
    floor = _floor(args)
    _output_folder(args.output)
    limits = parse_range(args.ankle_limits, "--ankle-limits")
    scales = parse_range(args.mass_scales, "--mass-scales")
    cells = len(controllers) * len(limits) * len(scales)
    if cells > validate.MAX_CELLS:
        raise InvalidArgumentError(f"the map would have {cells} cells, more than the {validate.MAX_CELLS} allowed")
    biped = _biped(args)
    gait = load_or_plan_gait(args.gait, biped, hzd=any(controller_entry(c).passive_ankle for c in controllers))
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else f"{args.workers or 'all'} local worker(s)"
    result = sweep(Payload.of(biped, gait, WalkSettings(args.backend, args.clock, **floor)),
                   SweepGrid(controllers, limits, scales, args.steps), out_dir=args.output,
                   workers=Workers(args.workers, args.scheduler), progress=ProgressBar("cells"), fresh=args.fresh)
    reused = len(result.rows) - result.computed
    floor_text = "" if floor["friction"] is None else f", on a floor of mu {floor['friction']:g}"
    print(f"sweep: {len(controllers)} controllers x {len(limits)} ankle limits x {len(scales)} mass scales, "
          f"{args.steps} steps each{floor_text}, on {where}")
    print(f"{len(result.rows)} cells ({result.computed} computed now, {reused} from an earlier run)")
    for c in controllers:
        grid = result.grid(c)
        walked = int((grid >= args.steps).sum())
        print(f"{c.upper()}: {walked} of {grid.size} cells walk all {args.steps} steps")
        if len(limits) > 12:
            continue  # a wide map is read from its heatmap
        print("  steps walked (rows: mass scale; columns: ankle limit N m)")
        print("        " + " ".join(f"{a:7.2f}" for a in limits))
        for m, row in zip(scales, grid, strict=True):
            print(f"  {m:5.2f} " + " ".join(f"{v:7.0f}" for v in row))
    print(f"wrote {args.output / 'sweep.csv'}, sweep.json and heatmaps in {args.output}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    """Show a simulated walk (or the planned gait) in Meshcat, live or as a standalone HTML file."""
    import signal
    import time
    import webbrowser

    from kneewalker.viz.meshcat_viewer import MeshcatViewer, ViewerError, gait_result
    from kneewalker.walker.result import SimResult

    _output_file(args.html)
    floor = _floor(args)
    if args.friction is not None and args.controller is None:
        raise InvalidArgumentError("--friction needs --controller: the planned gait's replay does not slip")
    if args.controller is not None and args.result is not None:
        raise InvalidArgumentError("--controller walks a gait: give --gait (or nothing), not --result")
    biped = _biped(args)
    if args.result is not None:
        result = SimResult.load(args.result)
        from kneewalker.walker.simulator import require_same_body

        require_same_body(result.info.plant_body, biped, f"{args.result} (its plant)")
    elif args.controller is not None:
        result = _view_walk(args, biped, floor)
    else:
        result = gait_result(biped, load_or_plan_gait(args.gait, biped, two_domain=True), steps=args.steps)
    with MeshcatViewer(biped, port=args.port) as viewer:
        if args.html is not None:
            print(f"wrote {viewer.save_html(args.html, result)}")
            return 0
        viewer.set_animation(result)
        print(f"viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
        if not args.no_browser and not webbrowser.open(viewer.url):
            raise ViewerError(f"no web browser found: open {viewer.url} yourself, or pass --no-browser")
        # SIGTERM (a supervisor) and SIGHUP (the terminal closed) end the viewer as Ctrl-C does: the with
        # block then stops the server too.
        for number in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(number, _interrupt)
        try:
            while viewer.server is None or viewer.server.poll() is None:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
    return 0


def cmd_docs(args: argparse.Namespace) -> int:
    """Build the documentation site from the installed package."""
    from kneewalker.study.docs import DocsBuildError, build

    if args.output is not None:
        _output_folder(args.output)
    try:
        out = build(args.source, args.output, args.results, progress=_progress)
    except DocsBuildError as exc:
        print(f"kneewalker: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {out / 'index.html'}")
    return 0


def _view_walk(args: argparse.Namespace, biped, floor: dict[str, float | None]) -> Any:
    """The walk ``view --controller`` shows: the gait tracked for ``--steps`` on the floor asked for."""
    from kneewalker.study import StudyContext, run_scenario

    hzd = controller_entry(args.controller).passive_ankle
    gait = load_or_plan_gait(args.gait, biped, hzd=hzd)
    if hzd:
        passive_ankle_constraints(gait)
    _progress(f"simulating {controller_entry(args.controller).title} for {args.steps} steps ...")
    result = run_scenario(StudyContext(biped, gait, WalkSettings(**floor)), args.controller, steps=args.steps)
    m = result.metrics()
    print(f"walked {m.steps_completed} of {m.steps_requested} steps"
          + ("" if result.failure is None else f" ({result.failure.reason} at {result.failure.time:.3f} s)")
          + (f"; {m.slides} slides, {1000 * m.slip_distance:.2f} mm of slip" if args.friction is not None else ""))
    return result


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2, like every other error."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(kind: type, check: Callable[[str, Any], Any]) -> Callable[[str], Any]:
    """An argparse type: parse as ``kind`` and check with a :mod:`kneewalker.walker.validate` function."""
    def convert(text: str) -> Any:
        try:
            value = kind(text)
        except (ValueError, OverflowError) as exc:
            raise argparse.ArgumentTypeError(f"not a {'whole number' if kind is int else 'number'}: {text!r}") \
                from exc
        try:
            return check("value", value)
        except WalkerError as exc:
            raise argparse.ArgumentTypeError(str(exc).replace("value ", "", 1)) from exc
    return convert


def _int_in(low: int, high: int) -> Callable[[str], int]:
    return _number(int, lambda name, x: validate.int_in(name, x, low, high))


def _positive_up_to(upper: float) -> Callable[[str], float]:
    return _number(float, lambda name, x: validate.bounded(name, x, upper))


def _in_range(low: float, high: float) -> Callable[[str], float]:
    def check(name: str, x: float) -> float:
        if not low <= x <= high:  # NaN fails too
            raise InvalidArgumentError(f"{name} must be from {low:g} to {high:g}, got {x!r}")
        return float(x)
    return _number(float, check)


STEPS = _int_in(1, validate.MAX_STEPS)
WORKERS = _int_in(1, validate.MAX_WORKERS)
PORT = _int_in(1, MAX_PORT)
LIMIT = _number(float, lambda name, x: x if x == float("inf") else validate.non_negative(name, x))
MASS_SCALE = _positive_up_to(MAX_MASS_SCALE)
OMEGA_N = _positive_up_to(validate.MAX_OMEGA_N)
FRICTION = _number(float, validate.non_negative)
HUMAN_WEIGHT = _number(float, lambda name, x: validate.weight(name, x, validate.MAX_HUMAN_WEIGHT))

#: The default robustness map: 41 ankle limits x 41 mass scales of 20-step walks.
SWEEP_ANKLE_LIMITS = "1:41:1"
SWEEP_MASS_SCALES = "0.8:1.2:0.01"
SWEEP_STEPS = 20


def add_urdf(parser: argparse.ArgumentParser, what: str = "walker URDF") -> None:
    """The --urdf option of every command."""
    parser.add_argument("--urdf", type=Path, help=f"{what} (default: the shipped average adult)")


def add_backend(parser: argparse.ArgumentParser) -> None:
    """The --backend and --clock options of the commands that walk."""
    parser.add_argument("--backend", choices=BACKENDS, default="auto",
                        help="simulator path: auto (compiled C when the controller has a symbolic law, the "
                             "default), compiled, python (Pinocchio in the loop) or virtual-machine (the compiled "
                             "path without a C compiler)")
    parser.add_argument("--clock", choices=CLOCKS, default="event",
                        help="event: the controller restarts at the located touchdown (default); fixed: a digital "
                             "controller on its 1 kHz clock, the last torques held from the touchdown to the next tick")


def add_floor(parser: argparse.ArgumentParser) -> None:
    """The --friction and --kinetic-friction options of the commands that walk."""
    parser.add_argument("--friction", type=FRICTION, metavar="MU",
                        help="a floor with Coulomb friction MU: the stance foot slides when the reaction it needs "
                             "leaves the cone abs(F_t) <= MU F_n (default: it always rolls, as in the paper)")
    parser.add_argument("--kinetic-friction", type=FRICTION, metavar="MU_K",
                        help="the coefficient of a sliding foot, at most MU (default MU)")


def _floor(args: argparse.Namespace) -> dict[str, float | None]:
    """The floor options as keyword arguments, checked together (one line naming the option)."""
    if args.kinetic_friction is not None and args.friction is None:
        raise InvalidArgumentError("--kinetic-friction needs --friction (the static coefficient)")
    if args.friction is not None and args.kinetic_friction is not None and args.kinetic_friction > args.friction:
        raise InvalidArgumentError(f"--kinetic-friction must not exceed --friction ({args.friction:g}), got "
                                   f"{args.kinetic_friction:g}")
    return {"friction": args.friction, "kinetic_friction": args.kinetic_friction}


def _controllers_help() -> str:
    """The registered controllers, one clause each (:mod:`kneewalker.study.controllers`)."""
    return "; ".join(f"{e.name}: {e.title}" + (" (the ankle passive: needs a gait from `kneewalker gait --hzd`)"
                                               if e.passive_ankle else "")
                     for e in map(controller_entry, controller_names()))


def _add_info_command(add: AddCommand) -> None:
    """The ``info`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    info = add("info", cmd_info, "print the walker's masses, lengths, COMs, inertias and foot radius")
    add_urdf(info)


def _add_gait_command(add: AddCommand) -> None:
    """The ``gait`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    gait = add("gait", cmd_gait, "optimize a periodic gait (Hermite-Simpson collocation + IPOPT) and save it; exit "
                                 "0 when its checks pass, 1 when it is written with warnings (a check failed: "
                                 "torques far above the body's range, the fit's impact mismatch, the knee range, "
                                 "the friction needed), 2 on bad input")
    add_urdf(gait)
    defaults = GaitOptions()
    gait.add_argument("--step-time", type=_in_range(validate.MIN_STEP_TIME, validate.MAX_STEP_TIME),
                      help=f"step duration, s (default {DEFAULT_STEP_TIME} on the default walker, scaled with "
                           "sqrt(leg length) on another)")
    gait.add_argument("--step-length", type=_positive_up_to(validate.MAX_STEP_LENGTH),
                      help=f"foot-to-foot distance, m (default {DEFAULT_STEP_LENGTH} on the default walker, scaled "
                           "with the leg length on another)")
    gait.add_argument("--cost", choices=COSTS, default=defaults.cost,
                      help="torque: the integral of T^2 (default); lagrangian: the paper's integral of L^2 + "
                           "torque regularization; human: the torque cost plus the deviation from normative human "
                           "curves (--human-weight)")
    gait.add_argument("--human-weight", type=HUMAN_WEIGHT, default=defaults.human_weight,
                      metavar="W", help=f"with --cost human, the weight of the deviation from the normative human "
                                        f"curves added to the torque cost, 0 to {validate.MAX_HUMAN_WEIGHT:g} "
                                        f"(default {defaults.human_weight:g})")
    gait.add_argument("--human-weights", metavar="W,W,...",
                      help="plan the gait at each weight of the human cost (0: the torque cost alone), print what "
                           "human-likeness costs (gait profile score against torque effort and peak knee torque) and "
                           "draw it beside -o; writes GAIT_w<weight>.json")
    gait.add_argument("--method", choices=METHODS, default=defaults.method,
                      help=f"collocation method (default {defaults.method})")
    gait.add_argument("--segments", type=_int_in(4, validate.MAX_SEGMENTS), default=defaults.segments,
                      help=f"collocation segments of the first mesh, 4 to {validate.MAX_SEGMENTS} (default "
                           f"{defaults.segments}); the gait is solved again on the canonical mesh "
                           f"({CANONICAL_SEGMENTS} uniform segments) and refined from there, so it does not hang "
                           "on this choice")
    gait.add_argument("--workers", type=WORKERS, default=1,
                      help="processes for the multi-start's starts (default 1: all in this one, which on 2 cores "
                           "is the faster: a worker first builds the NLP's pieces of its own)")
    gait.add_argument("--starts", type=_int_in(1, MAX_STARTS), default=CLI_STARTS,
                      help=f"the multi-start: plan from this many starts (perturbed initial guesses on other first "
                           f"meshes), 1 to {MAX_STARTS}, and keep the best; the report lists the distinct optima "
                           f"within 1%% of its cost (default {CLI_STARTS})")
    gait.add_argument("--double-support", type=_in_range(validate.MIN_DOUBLE_SUPPORT, validate.MAX_DOUBLE_SUPPORT),
                      metavar="F",
                      help="plan a step over two contact domains: double support (both feet roll, the trailing "
                           "foot's ankle pushes off) for this fraction of the step, "
                           f"{validate.MIN_DOUBLE_SUPPORT:g} to {validate.MAX_DOUBLE_SUPPORT:g}, then single "
                           "support; the one-domain gait is planned first and starts it (torque cost, or the "
                           "human cost time-normalised: a step is half the cycle)")
    gait.add_argument("--double-support-segments", type=_int_in(2, validate.MAX_SEGMENTS), default=8, metavar="N",
                      help="with --double-support, collocation segments of the double support (default 8)")
    gait.add_argument("--free-duration", action="store_true",
                      help="with --double-support F, plan the share of the step in double support too (from "
                           f"{validate.MIN_DOUBLE_SUPPORT:g} to {validate.MAX_DOUBLE_SUPPORT:g}): the step at share F "
                           "is solved first and starts the free solve, which may take thousands of iterations")
    gait.add_argument("--moment-weight", type=HUMAN_WEIGHT, default=0.0, metavar="W",
                      help="with --double-support and --cost human, the weight of the hip and knee moments' "
                           "deviation from the class's curves (per kg, time-normalised; default 0: the angles "
                           f"alone), 0 to {validate.MAX_HUMAN_WEIGHT:g}")
    gait.add_argument("--warm-start", type=Path, metavar="GAIT", help="start from a saved gait")
    gait.add_argument("--passive-ankle", action="store_true",
                      help="fix the ankle torque at exactly 0 (an underactuated walker's gait)")
    gait.add_argument("--hzd", action="store_true",
                      help="a passive-ankle gait that also satisfies virtual constraints (Bézier polynomials of the "
                           "hip-over-foot phase), for `simulate --controller hzd`")
    gait.add_argument("--hzd-max-multiplier", type=_positive_up_to(1.0), metavar="X",
                      help="with --hzd, a stability-aware gait: the zero dynamics' restricted Poincaré multiplier at "
                           "most X, in (0, 1] (costs torque)")
    gait.add_argument("--no-refine", action="store_true",
                      help="keep the uniform mesh (no refinement to the replay-error tolerance)")
    gait.add_argument("--tolerance", type=_positive_up_to(1.0), default=1e-5, metavar="RAD",
                      help=f"replay error every segment must reach, rad (default 1e-5; the canonical refinement "
                           f"reaches at least {CANONICAL_TOLERANCE:g}, so every tolerance from it up gives one gait)")
    gait.add_argument("--step-lengths", metavar="START:STOP:STEP",
                      help="plan a family by continuation over these step lengths (m; STOP included) and print "
                           "their peak torques and costs of transport; writes GAIT_<length>.json beside -o")
    gait.add_argument("--speeds", metavar="START:STOP:STEP",
                      help="plan a family by continuation over walking speeds (m/s; STOP included) at --step-length,"
                           " each with step time = step length / speed; writes GAIT_<speed>mps.json beside -o")
    gait.add_argument("--friction", type=FRICTION, metavar="MU",
                      help="keep the stance foot's reaction inside the Coulomb cone abs(F_t) <= MU F_n at every "
                           "knot (default: no bound), so that the gait can be walked on a floor of MU")
    gait.add_argument("--fit", choices=FITS, default=defaults.fit,
                      help="polynomial fit: the paper's least squares over the whole step (default), the same held "
                           "to the periodic start/end states so steps start without the fit's impact mismatch "
                           "(endpoints), or least squares at the grid nodes, which moves with the mesh (nodes)")
    gait.add_argument("-o", "--output", type=Path, default=DEFAULT_GAIT_PATH,
                      help=f"output gait JSON (default ./{DEFAULT_GAIT_PATH})")
    gait.add_argument("--plot", type=Path, metavar="PNG", help="also draw the gait as a stick-figure tile")


def _add_simulate_command(add: AddCommand) -> None:
    """The ``simulate`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    sim = add("simulate", cmd_simulate, "track a gait with a controller (CTM, SMC, torque QP, or HZD on a "
                                        "passive-ankle gait) through steps with impacts, torque limits and model "
                                        "mismatch")
    add_urdf(sim, "the controller's walker model")
    sim.add_argument("--gait", type=Path, help="gait JSON from `kneewalker gait` (default: plan the default gait; "
                                               "for hzd the default `gait --hzd` gait)")
    sim.add_argument("--controller", choices=controller_names(), required=True, help=_controllers_help())
    sim.add_argument("--steps", type=STEPS, default=4, help=f"steps to walk, 1 to {validate.MAX_STEPS} (default 4)")
    sim.add_argument("--ankle-limit", type=LIMIT, metavar="X", help="ankle torque limit, N m")
    sim.add_argument("--torque-limits", metavar="a,b,c,d",
                     help="limits for ankle, stance knee, hip, swing knee, N m ('inf' for none)")
    group = sim.add_mutually_exclusive_group()
    group.add_argument("--plant-urdf", type=Path, help="simulate this walker while the controller keeps its model")
    group.add_argument("--mass-scale", type=MASS_SCALE, metavar="S",
                       help="plant with every mass and inertia scaled by S (e.g. 0.9 or 1.1)")
    sim.add_argument("--omega-n", type=OMEGA_N, metavar="W",
                     help=f"controller natural frequency, rad/s (at most {validate.MAX_OMEGA_N:g})")
    add_backend(sim)
    add_floor(sim)
    sim.add_argument("-o", "--output", type=Path, metavar="RESULT", help="save the run as JSON")
    sim.add_argument("--plot", type=Path, metavar="PNG", help="plot errors and torques per joint")


def _add_reproduce_command(add: AddCommand) -> None:
    """The ``reproduce`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    rep = add("reproduce", cmd_reproduce,
              "rerun the paper's study (no limit, ankle limits, 90% / 110% plants, 20-step runs, thresholds, "
              "Floquet multipliers) and write report.md, results.json and figures")
    rep.add_argument("-o", "--output", type=Path, default=Path("kneewalker-out"),
                     help="output folder (default ./kneewalker-out)")
    rep.add_argument("--steps", type=STEPS, default=4, help="steps per run, as in the paper (default 4)")
    rep.add_argument("--long-steps", type=STEPS, default=20, help="steps of the stability runs (default 20)")
    add_urdf(rep)
    rep.add_argument("--workers", type=WORKERS, help="local worker processes (default: one per core)")
    rep.add_argument("--no-html", action="store_true", help="skip the standalone HTML animation")
    add_backend(rep)
    add_floor(rep)
    rep.add_argument("--quick", action="store_true",
                     help="a reduced study through the same code (2 and 3 steps, 2 sweep limits, coarse thresholds): "
                          "a smoke test")
    rep.add_argument("--fit", choices=FITS, default="least-squares",
                     help="gait polynomial fit: the paper's least squares over the step (default), held to the "
                          "periodic states (endpoints), or least squares at the grid nodes (nodes, earlier releases)")
    rep.add_argument("--ensemble", action="store_true",
                     help="also rerun the headline figures and every claim over an ensemble of admissible choices "
                          "(fit, first mesh, tolerance, control rate, clock, reading of the 99/95 ankle limits, SMC "
                          "boundary layer: one at a time, plus fit x mesh) and mark each claim robust or fragile")
    rep.add_argument("--future-work", action="store_true",
                     help="also the paper's future work (about a minute more): the smallest floor friction each "
                          "controller needs, walks on floors of mu 1.0 to 0.2 (also on a gait planned inside the cone "
                          "at 0.3), the second-order sliding mode beside HZD under mass error, and two claim rows")
    rep.add_argument("--human-timing", action="store_true",
                     help="also the human-like timing section (about two minutes more): a step with the very slow "
                          "class's double support and push-off beside the one-domain gaits against the class, CTM, "
                          "SMC and the QP walking it on the 90%%, 100%% and 110%% plants, and two claim rows")
    rep.add_argument("--scheduler", metavar="ADDRESS",
                     help="with --ensemble, run its configurations on a Dask cluster, e.g. tcp://127.0.0.1:8786")


def _add_sweep_command(add: AddCommand) -> None:
    """The ``sweep`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    sw = add("sweep", cmd_sweep, "robustness map: steps walked over controllers x ankle limits x plant mass "
                                 "scales, on local processes or a Dask cluster; resumes an interrupted sweep")
    add_urdf(sw)
    sw.add_argument("--gait", type=Path, help="gait JSON (default: plan the default gait)")
    sw.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help=f"comma list of {', '.join(controller_names())} (default {','.join(CONTROLLERS)}); the "
                         "passive-ankle ones (hzd, hzd-smc) need a `gait --hzd` gait, whose passive ankle makes the "
                         "ankle-limit axis change nothing")
    sw.add_argument("--ankle-limits", default=SWEEP_ANKLE_LIMITS, metavar="START:STOP:STEP",
                    help=f"ankle torque limits, N m (STOP included), or a comma list (default {SWEEP_ANKLE_LIMITS}: "
                         "41 limits)")
    sw.add_argument("--mass-scales", default=SWEEP_MASS_SCALES, metavar="START:STOP:STEP",
                    help=f"plant mass scales (STOP included), or a comma list (default {SWEEP_MASS_SCALES}: 41 scales)")
    sw.add_argument("--steps", type=STEPS, default=SWEEP_STEPS, help=f"steps per cell (default {SWEEP_STEPS})")
    add_backend(sw)
    add_floor(sw)
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=WORKERS, help="local worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://127.0.0.1:8786")
    sw.add_argument("-o", "--output", type=Path, required=True, help="output folder (cells kept for resuming)")
    sw.add_argument("--fresh", action="store_true",
                    help="discard the cells an earlier run left in the output folder (needed when its gait, walker, "
                         "controllers or backend differ: a sweep never mixes cells of two setups)")


def _add_docs_command(add: AddCommand) -> None:
    """The ``docs`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    docs = add("docs", cmd_docs, "build the documentation site (HTML) from the installed package: the pages in "
                                 "the repository's docs/, the study run now, the API from the docstrings, the "
                                 "tutorials executed; any warning fails the build (needs the docs extra)")
    docs.add_argument("--source", type=Path, default=Path("docs"), help="the pages' folder (default ./docs)")
    docs.add_argument("-o", "--output", type=Path, help="HTML folder (default SOURCE/_build/html)")
    docs.add_argument("--results", type=Path, metavar="RESULTS_JSON",
                      help="render this `kneewalker reproduce` results.json instead of running the study")


def _add_reduce_command(add: AddCommand) -> None:
    """The ``reduce`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    reduce = add("reduce", cmd_reduce, "reduce a 3-D humanoid's or human's URDF to the planar walker: the thigh, "
                                       "the shank with its foot and the HAT (mass, COM, pitch inertia), the leg "
                                       "lengths, the foot radius and the hip, knee and ankle effort limits; --walk "
                                       "plans its gait and walks it 4 steps with CTM, SMC and the QP within the "
                                       "limits")
    reduce.add_argument("robot", metavar="URDF", help="the humanoid's URDF, or an example-robot-data name (human, "
                                                      "talos, g1)")
    reduce.add_argument("-o", "--output", type=Path, required=True, help="the walker URDF to write")
    reduce.add_argument("--joints", metavar="HIP,KNEE,ANKLE",
                        help="one leg's pitch joints by URDF name, when their axes do not find them")
    reduce.add_argument("--foot-radius", type=_positive_up_to(validate.MAX_STEP_LENGTH), metavar="R",
                        help="the rolling radius, m (default: half the foot's length, from its geometry)")
    reduce.add_argument("--walk", action="store_true",
                        help="plan the reduced body's gait (the defaults scaled to its legs) and walk it")


def _add_audit_command(add: AddCommand) -> None:
    """The ``audit`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    audit = add("audit", cmd_audit, "check a result or gait file: a walk's control periods replayed by the other "
                                    "simulator path, its energy balance per step, contact forces, impact maps and "
                                    "slides; a gait's replay, periodicity and fit. Prints a table of the checks "
                                    "with the worst figure of each; exit 0 when all pass, 1 when one fails, 2 on "
                                    "bad input")
    audit.add_argument("file", type=Path, metavar="FILE", help="from `kneewalker simulate -o` or `kneewalker gait -o`")
    audit.add_argument("--replay", choices=("auto", "python", "symbolic"), default="auto",
                       help="the path that replays a walk: auto (the other one than the walk ran on, the default), "
                            "python (Pinocchio) or symbolic (the CasADi transcription)")
    audit.add_argument("--plant-urdf", type=Path, help="the walk's plant, when the URDF its file names is gone")
    add_urdf(audit, "the gait's walker (default: the URDF the gait names)")
    audit.add_argument("--friction", type=FRICTION, metavar="MU",
                       help="a gait must fit this floor's cone (default 1)")


def _add_view_command(add: AddCommand) -> None:
    """The ``view`` command's parser, on ``add`` (:func:`build_parser`'s sub-command maker)."""
    view = add("view", cmd_view, "watch a simulated walk or the planned gait in the browser (Meshcat on "
                                 "127.0.0.1), or write it as a standalone HTML animation")
    add_urdf(view)
    source = view.add_mutually_exclusive_group()
    source.add_argument("--result", type=Path, help="result JSON from `kneewalker simulate -o`")
    source.add_argument("--gait", type=Path, help="gait JSON: animate the planned gait (default: the default gait)")
    view.add_argument("--steps", type=_int_in(1, validate.MAX_VIEW_STEPS), default=3,
                      help=f"steps of a gait replay, 1 to {validate.MAX_VIEW_STEPS} (default 3)")
    view.add_argument("--html", type=Path, metavar="OUT", help="write a self-contained HTML animation and exit")
    view.add_argument("--no-browser", action="store_true", help="print the viewer URL without opening a browser")
    view.add_argument("--port", type=PORT, help="viewer web port, 1 to 65535 (default: first free from 7000)")
    view.add_argument("--controller", choices=controller_names(),
                      help="walk the gait with this controller and show the walk (default: replay the plan)")
    add_floor(view)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = _Parser(
        prog="kneewalker",
        description="Planar biped with knees and rolling feet: model, gait optimization, "
                    "CTM/SMC/QP tracking control, the paper's study and a browser viewer.",
        epilog="examples:\n"
               "  kneewalker reproduce -o out          the paper's whole study (its time: the benchmarks)\n"
               "  kneewalker reproduce --ensemble      ... and every claim over the admissible numerical choices\n"
               "  kneewalker gait -o gait.json         plan the default gait\n"
               "  kneewalker simulate --controller smc --mass-scale 1.1 --plot smc.png\n"
               "  kneewalker view --html walk.html     a walk you can open in any browser\n"
               "Units are SI; angles in rad unless a column says deg. Errors: one line, exit code 2.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    def add(name: str, func: Callable[[argparse.Namespace], int], help_: str) -> argparse.ArgumentParser:
        # argparse %-formats help strings (not descriptions): a literal % must be doubled there only.
        p = sub.add_parser(name, help=help_.replace("%", "%%"), description=help_)
        p.set_defaults(func=func)
        return p

    _add_info_command(add)
    _add_gait_command(add)
    _add_simulate_command(add)
    _add_reproduce_command(add)
    _add_sweep_command(add)
    _add_docs_command(add)
    _add_reduce_command(add)
    _add_audit_command(add)
    _add_view_command(add)
    return parser


class _ClosedPipeSafe:
    """Standard output that stops writing once its reader has gone (``kneewalker info | head -1``): the command
    still finishes, its files are written, and it exits as it would have; nothing is printed about the pipe."""

    def __init__(self, stream):
        self._stream = stream
        self.closed_by_reader = False

    def write(self, text: str) -> int:
        if not self.closed_by_reader:
            try:
                self._stream.write(text)
            except BrokenPipeError:
                self._gone()
        return len(text)

    def flush(self) -> None:
        if not self.closed_by_reader:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._gone()

    def _gone(self) -> None:
        self.closed_by_reader = True
        # Later flushes (at exit too) go nowhere instead of raising again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), self._stream.fileno())

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``kneewalker`` console script."""
    try:
        parser = build_parser()  # reads the controller registry, plug-ins' entry points included
    except WalkerError as exc:
        print(f"kneewalker: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    args = parser.parse_args(argv)
    if not isinstance(sys.stdout, _ClosedPipeSafe) and hasattr(sys.stdout, "fileno"):
        try:
            sys.stdout.fileno()
            sys.stdout = _ClosedPipeSafe(sys.stdout)
        except (OSError, ValueError):  # captured output (tests): nothing to guard
            pass
    try:
        return int(args.func(args))
    except WalkerError as exc:
        print(f"kneewalker: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"kneewalker: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("kneewalker: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
