"""The ``kneewalker`` command line: the one composition root of the project.

Every sub-command turns a :class:`walker.errors.WalkerError` (bad URDF, bad
file, bad argument, failed solve) into one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from walker.errors import WalkerError

EXIT_USAGE = 2


def _biped(args: argparse.Namespace):
    from walker.biped import Biped

    return Biped.from_urdf(args.urdf) if args.urdf else Biped.default()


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


def load_or_plan_gait(gait_path: Path | None, biped, quiet: bool = False):
    """The gait of ``gait_path``, or the default gait planned now (what ``kneewalker gait`` makes)."""
    from planning import Gait, optimize_gait

    if gait_path is not None:
        return Gait.load(gait_path)
    if not quiet:
        _progress("planning the default gait (no --gait given) ...")
    return optimize_gait(biped)


def cmd_gait(args: argparse.Namespace) -> int:
    """Optimize a periodic gait and save it."""
    from planning import Gait, optimize_gait
    from planning.gait import HUMAN_REFERENCE, human_likeness

    biped = _biped(args)
    guess = Gait.load(args.warm_start) if args.warm_start else None
    _progress(f"optimizing: step time {args.step_time} s, step length {args.step_length} m, cost {args.cost}, "
              f"{args.method} with {args.segments} segments ...")
    gait = optimize_gait(biped, step_time=args.step_time, step_length=args.step_length, cost=args.cost,
                         method=args.method, segments=args.segments, initial_guess=guess)
    s = gait.solver
    c = gait.checks
    print(f"solver: {s['status']}, {s['iterations']} iterations, {s['seconds']:.2f} s "
          f"(+ {s['build_seconds']:.2f} s NLP build, {s['setup_seconds']:.2f} s solver set-up), "
          f"objective {s['objective']:.6g}")
    print(f"  NLP: {s['variables']} variables, {s['constraints']} constraints")
    print("checks (numeric walker):")
    print(f"  max collocation defect       {c.max_defect:.2e}")
    print(f"  periodicity error            {c.periodicity_error:.2e}")
    print(f"  polynomial fit error         {c.fit_error:.2e} rad")
    print(f"  fit impact mismatch          {c.fit_impact_mismatch:.3f} (rad, rad/s)")
    print(f"  min swing-foot clearance     {1000 * c.min_clearance:.1f} mm (middle 80% of the step)")
    print(f"  min knee flexion             {np.degrees(c.min_knee_flexion):.2f} deg")
    print(f"  min normal force             {c.min_normal_force:.1f} N; friction ratio needed "
          f"{c.max_friction_ratio:.2f}")
    h = human_likeness(gait)
    ref = HUMAN_REFERENCE
    print("human-likeness            this gait            typical slow walk")
    print(f"  hip flexion range       {h.hip_flexion_range[0]:+6.1f} to {h.hip_flexion_range[1]:+6.1f} deg   "
          f"{ref['hip_flexion_range'][0]:+.0f} to {ref['hip_flexion_range'][1]:+.0f} deg")
    print(f"  peak swing-knee flexion {h.peak_swing_knee:6.1f} deg            "
          f"{ref['peak_swing_knee'][0]:.0f}-{ref['peak_swing_knee'][1]:.0f} deg")
    print(f"  walking speed           {h.speed:6.2f} m/s            "
          f"{ref['speed'][0]:.2f}-{ref['speed'][1]:.2f} m/s")
    print("  peak torque (ankle, stance knee, hip, swing knee): "
          + ", ".join(f"{x:.1f}" for x in h.peak_torque) + " N m")
    out = gait.save(args.output)
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="kneewalker",
        description="Planar biped with knees and rolling feet: model, gait optimization, "
                    "CTM/SMC/QP tracking control, the paper's study and a browser viewer.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    def add(name: str, func: Callable[[argparse.Namespace], int], help_: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(func=func)
        return p

    info = add("info", cmd_info, "print the walker's masses, lengths, COMs, inertias and foot radius")
    info.add_argument("--urdf", type=Path, help="walker URDF (default: the shipped average adult)")

    gait = add("gait", cmd_gait, "optimize a periodic gait (Hermite-Simpson collocation + IPOPT) and save it")
    gait.add_argument("--urdf", type=Path, help="walker URDF (default: the shipped average adult)")
    gait.add_argument("--step-time", type=float, default=0.88, help="step duration, s (default 0.88)")
    gait.add_argument("--step-length", type=float, default=0.55, help="foot-to-foot distance, m (default 0.55)")
    gait.add_argument("--cost", choices=("torque", "lagrangian"), default="torque",
                      help="integral of |T|^2 (default) or the paper's integral of L^2 + torque regularization")
    gait.add_argument("--method", choices=("hermite-simpson", "trapezoid"), default="hermite-simpson",
                      help="collocation method (default hermite-simpson)")
    gait.add_argument("--segments", type=int, default=24, help="collocation segments (default 24)")
    gait.add_argument("--warm-start", type=Path, metavar="GAIT", help="start from a saved gait")
    gait.add_argument("-o", "--output", type=Path, default=DEFAULT_GAIT_PATH,
                      help=f"output gait JSON (default ./{DEFAULT_GAIT_PATH})")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``kneewalker`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except WalkerError as exc:
        print(f"kneewalker: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"kneewalker: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("kneewalker: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
