"""The ``kneewalker`` command line: the one composition root of the project.

Every sub-command turns a :class:`walker.errors.WalkerError` (bad URDF, bad
file, bad argument, failed solve) into one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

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
