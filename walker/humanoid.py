"""A humanoid's or a human's 3-D URDF reduced to the planar walker: the sagittal segments of its legs and its HAT.

The walker is a thigh, a shank with its foot (a rolling arc), and the head-arms-trunk lumped as a point mass at
the hip (the paper's model). :func:`reduce_humanoid` reads them off a full model standing in its neutral pose:

* **the legs**: the two bodies farthest from the root are the feet, the joints from the root to a foot are its
  leg. "Up" runs from the feet to the hips, "lateral" from the right foot to the left, "forward" is lateral x up
  (so a URDF with z up and x forward, or with y up as example-robot-data's ``human``, reads alike). A leg's
  *pitch joints* are those whose axis is lateral (within 25 deg): the first is the hip, the second the knee, the
  third the ankle. A leg with another count is refused in one line naming the joints it has, unless ``joints``
  names the three (one leg's; the other leg's are found by its own axes).
* **the segments**: the thigh is every body that the hip's pitch moves and the knee's does not (its roll and yaw
  links among them); the shank with its foot is everything the knee moves. Each gets its mass, its centre of
  mass along the leg (from the hip, from the knee) and its inertia about the lateral axis through that centre
  (plus ``m d^2`` for a centre a distance d forward of the thigh's axis, where the walker's cannot sit), from
  Pinocchio's inertias at the neutral pose: the segment's inertia about its proximal joint is the humanoid's.
  The HAT is the rest of the mass (pelvis, trunk, arms, head, the hips' yaw and roll links above the pitch),
  lumped at the hip. (Once the pitch joints are found, "lateral" is the hip's pitch axis itself and "up" the knee
  to hip direction made orthogonal to it, so the sagittal plane is the one the hip swings in.)
* **the lengths**: hip to knee along the leg; knee to sole, the sole being the lowest point of the foot's
  collision geometry (its visual geometry when it has none, the lowest frame when it has neither).
* **the foot**: its rolling radius R is given, or half the foot's heel-to-toe length along "forward" (from the
  same geometry), or, with no geometry, McGeer's 0.2 x the leg length. The arc's centre sits R above the sole.
* **the limits**: the effort limits of the hip, knee and ankle pitch joints become the walker's torque limits
  (ankle, stance knee, hip, swing knee), N m.

Both legs are taken as the first leg's (the walker's legs are identical); the other leg's mass is checked against
it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from kneewalker.walker.body import Segment
from kneewalker.walker.defaults import DEFAULT_URDF
from kneewalker.walker.errors import URDFError
from kneewalker.walker.files import write_text_atomic

#: cos of the largest angle between a pitch joint's axis and the lateral direction (25 deg).
PITCH_ALIGNMENT = math.cos(math.radians(25.0))
#: McGeer's rolling radius, as a share of the leg length, when the foot has no geometry.
MCGEER_RADIUS = 0.2
#: Largest mass difference between the two legs, as a share of the first's.
LEG_ASYMMETRY = 0.05


@dataclass(frozen=True)
class ReducedBody:
    """A humanoid reduced to the planar walker (SI units).

    Attributes:
        source: the humanoid's URDF.
        name: its robot name.
        thigh, shank: the segments (the shank with its foot; COMs from the hip and the knee).
        hip_mass: kg, the HAT (everything but the legs), a point mass at the hip.
        foot_radius: m, the rolling radius R; foot_radius_from: how it was found ("given", "foot geometry" or
            "McGeer's 0.2 x leg").
        total_mass: kg, the humanoid's.
        joints, other_joints: the leg's hip, knee and ankle pitch joints (URDF names), and the other leg's.
        torque_limits: (ankle, stance knee, hip, swing knee) N m, the URDF's effort limits of those joints.
    """

    source: Path
    name: str
    thigh: Segment
    shank: Segment
    hip_mass: float
    foot_radius: float
    foot_radius_from: str
    total_mass: float
    joints: tuple[str, str, str]
    other_joints: tuple[str, str, str]
    torque_limits: tuple[float, float, float, float]

    @property
    def leg_length(self) -> float:
        """Hip to sole with the knee straight, m."""
        return self.thigh.length + self.shank.length

    def write_urdf(self, path: str | Path) -> Path:
        """Write the walker URDF of this body (atomically) and return its path."""
        return write_text_atomic(path, walker_urdf(self))


def _world(model: pin.Model, data: pin.Data, joints: set[int]) -> pin.Inertia:
    total = pin.Inertia.Zero()
    for j in joints:
        total += data.oMi[j].act(model.inertias[j])
    return total


def _axis(model: pin.Model, data: pin.Data, joint: int) -> np.ndarray:
    J = pin.getJointJacobian(model, data, joint, pin.WORLD)
    axis = J[3:6, model.idx_vs[joint]]
    return axis / max(np.linalg.norm(axis), 1e-12)


def _chain(model: pin.Model, leaf: int) -> list[int]:
    """Joint ids from the root to ``leaf`` (leaf included)."""
    out = []
    j = leaf
    while j > 0:
        out.append(j)
        j = model.parents[j]
    return out[::-1]


def _subtree(model: pin.Model, joint: int) -> set[int]:
    return set(model.subtrees[joint])


def _points(model: pin.Model, urdf: Path, package_dirs: list[str], joints: set[int], data: pin.Data
            ) -> np.ndarray | None:
    """World points bounding the geometry (collision, else visual) of the bodies of ``joints``, or None."""
    for kind in (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL):
        try:
            geometry = pin.buildGeomFromUrdf(model, str(urdf), kind, package_dirs=package_dirs)
        except (RuntimeError, ValueError, OSError):
            continue
        points = []
        for obj in geometry.geometryObjects:
            if obj.parentJoint not in joints:
                continue
            shape = obj.geometry
            shape.computeLocalAABB()
            box = shape.aabb_local
            lo, hi = np.array(box.min_), np.array(box.max_)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            placement = data.oMi[obj.parentJoint] * obj.placement
            points.extend(placement.rotation @ c + placement.translation for c in corners)
        if points:
            return np.array(points)
    return None


def _package_dirs(urdf: Path) -> list[str]:
    """Folders a ``package://`` URI may be relative to: the URDF's ancestors (example-robot-data's ``share``)."""
    return [str(p) for p in urdf.resolve().parents][:6]


def reduce_humanoid(urdf: str | Path, *, joints: tuple[str, str, str] | None = None,
                    foot_radius: float | None = None, package_dirs: list[str] | None = None) -> ReducedBody:
    """Reduce the humanoid of ``urdf`` to the planar walker (see the module docstring for the rule).

    Args:
        urdf: a 3-D humanoid's or human's URDF (fixed base: the root is its pelvis or trunk).
        joints: the hip, knee and ankle pitch joints of one leg, by URDF name, when the axes do not find them.
        foot_radius: m, the rolling radius; default from the foot's length (or McGeer's 0.2 x leg).
        package_dirs: where ``package://`` meshes resolve (default: the URDF's ancestor folders).

    Raises:
        URDFError: a model without two recognisable legs (one line naming what is missing), or bad joint names.

    Example:
        >>> from kneewalker.control.robots import robot_urdf  # doctest: +SKIP
        >>> reduce_humanoid(robot_urdf("talos")).joints  # doctest: +SKIP
        ('leg_left_3_joint', 'leg_left_4_joint', 'leg_left_5_joint')
    """
    path = Path(urdf)
    model, data = _loaded(path)
    chains, feet, pitch, across = _pitch_legs(model, data, path, joints)
    hip, knee, ankle = pitch[0]
    lateral, up, forward = _sagittal_axes(model, data, hip, knee, across)
    thigh_set = _subtree(model, hip) - _subtree(model, knee)
    shank_set = _subtree(model, knee)
    thigh_y, shank_y = _world(model, data, thigh_set), _world(model, data, shank_set)
    other_y = _world(model, data, _subtree(model, pitch[1][0]))
    leg_mass = thigh_y.mass + shank_y.mass
    if abs(other_y.mass - leg_mass) > LEG_ASYMMETRY * leg_mass:
        raise URDFError(f"{path}: '{model.name}''s legs weigh {leg_mass:.3f} and {other_y.mass:.3f} kg: the walker's "
                        "legs are identical")
    total = sum(i.mass for i in model.inertias)
    p_hip, p_knee = data.oMi[hip].translation, data.oMi[knee].translation
    thigh_length = float((p_hip - p_knee) @ up)
    p_knee_up = float(p_knee @ up)
    radius, source, shank_length = _foot(model, data, path, package_dirs, ankle, up, forward, p_knee_up,
                                         thigh_length, foot_radius)

    def segment(name: str, inertia: pin.Inertia, proximal: np.ndarray, length: float) -> Segment:
        # The walker's segment has its COM on the leg's axis: a COM forward of the axis adds its m d^2 to the pitch
        # inertia, so that the segment's inertia about its proximal joint is the humanoid's.
        com = float((proximal - inertia.lever) @ up)
        ahead = float((inertia.lever - p_hip) @ forward)  # from the thigh's axis, on which the knee lies
        pitch = float(lateral @ inertia.inertia @ lateral) + float(inertia.mass) * ahead**2
        return Segment(name, float(inertia.mass), length, com, pitch)

    efforts = model.effortLimit
    limits = tuple(float(efforts[model.idx_vs[j]]) if efforts[model.idx_vs[j]] > 0 else math.inf
                   for j in (ankle, knee, hip, knee))
    return ReducedBody(path, model.name, segment("thigh", thigh_y, p_hip, thigh_length),
                       segment("shank", shank_y, p_knee, shank_length), float(total - 2 * leg_mass), radius, source,
                       float(total), tuple(model.names[j] for j in pitch[0]), tuple(model.names[j] for j in pitch[1]),
                       limits)


def _loaded(path: Path) -> tuple[pin.Model, pin.Data]:
    """The URDF's Pinocchio model and data at its neutral pose (kinematics, frames and joint Jacobians done)."""
    if not path.is_file():
        raise URDFError(f"{path}: no such URDF file")
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise URDFError(f"{path}: Pinocchio cannot build a model from it ({str(exc).strip()[:160]})") from exc
    data = model.createData()
    q = pin.neutral(model)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    return model, data


def _pitch_legs(model: pin.Model, data: pin.Data, path: Path, joints: tuple[str, str, str] | None
                ) -> tuple[list[list[int]], list[int], list[list[int]], np.ndarray]:
    """Both legs' joint chains, last joints and (hip, knee, ankle) pitch joints, the leg of ``joints`` (or the left
    one) first, and the lateral direction from the right foot to the left (URDFError naming what is missing)."""
    if model.njoints < 7:
        raise URDFError(f"{path}: '{model.name}' has {model.njoints - 1} joints: no two legs of hip, knee and ankle")
    root = np.zeros(3)  # the root link: the world origin of a fixed-base model
    leaves = [j for j in range(1, model.njoints) if len(model.subtrees[j]) == 1]
    leaves.sort(key=lambda j: -np.linalg.norm(data.oMi[j].translation - root))
    feet = _distinct_legs(model, data, leaves)
    if feet is None:
        raise URDFError(f"{path}: '{model.name}' has no two legs (no two limbs branch off below its root)")
    chains = [_chain(model, f) for f in feet]
    left = 0 if _is_left(model, chains[0]) or not _is_left(model, chains[1]) else 1
    feet, chains = [feet[left], feet[1 - left]], [chains[left], chains[1 - left]]
    up = data.oMi[chains[0][0]].translation - data.oMi[feet[0]].translation
    up /= np.linalg.norm(up)
    lateral = data.oMi[feet[0]].translation - data.oMi[feet[1]].translation
    lateral -= (lateral @ up) * up
    if np.linalg.norm(lateral) < 1e-6:
        raise URDFError(f"{path}: '{model.name}''s two lowest limbs end at one point: no left and right leg")
    lateral /= np.linalg.norm(lateral)
    pitch = [_pitch_joints(model, data, chain, lateral) for chain in chains]
    if joints is not None:
        named = [model.getJointId(n) if model.existJointName(n) else None for n in joints]
        missing = [n for n, j in zip(joints, named, strict=True) if j is None]
        if len(joints) != 3 or missing:
            raise URDFError(f"{path}: joints must name the hip, knee and ankle pitch joints of one leg; no joint "
                            f"{', '.join(repr(m) for m in missing) or repr(joints)} in '{model.name}'")
        side = 0 if named[1] in chains[0] else 1
        pitch[side] = list(named)
        if side == 1:
            pitch, chains, feet = pitch[::-1], chains[::-1], feet[::-1]
    for leg, found in zip(("first", "second"), pitch, strict=True):
        if len(found) != 3:
            names = ", ".join(model.names[j] for j in found) or "none"
            raise URDFError(f"{path}: '{model.name}''s {leg} leg has {len(found)} joints about the lateral axis "
                            f"({names}), not a hip, a knee and an ankle: name them with joints=(hip, knee, ankle)")
    return chains, feet, pitch, lateral


def _sagittal_axes(model: pin.Model, data: pin.Data, hip: int, knee: int, across: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lateral, up, forward) unit vectors of the sagittal plane, lateral on the side of ``across``."""
    # The sagittal plane is the one the hip swings in: lateral along its pitch axis, up along the thigh (knee to
    # hip), where the walker's knee sits.
    axis = _axis(model, data, hip)
    lateral = axis if axis @ across > 0 else -axis
    up = data.oMi[hip].translation - data.oMi[knee].translation
    up -= (up @ lateral) * lateral
    up /= np.linalg.norm(up)
    forward = np.cross(lateral, up)
    return lateral, up, forward


def _foot(model: pin.Model, data: pin.Data, path: Path, package_dirs: list[str] | None, ankle: int,
          up: np.ndarray, forward: np.ndarray, p_knee_up: float, thigh_length: float, foot_radius: float | None
          ) -> tuple[float, str, float]:
    """The rolling radius (m), where it came from, and the shank's length (m, knee to sole)."""
    foot_set = _subtree(model, ankle)
    points = _points(model, path, package_dirs or _package_dirs(path), foot_set, data)
    if points is None:  # no geometry: the lowest frame of the foot
        points = np.array([data.oMf[i].translation for i in range(model.nframes)
                           if model.frames[i].parentJoint in foot_set])
    sole = float(np.min(points @ up)) if len(points) else float(data.oMi[ankle].translation @ up)
    shank_length = float(p_knee_up - sole)
    leg = thigh_length + shank_length
    if foot_radius is not None:
        if not (math.isfinite(foot_radius) and 0.0 < foot_radius < shank_length):
            raise URDFError(f"{path}: foot_radius must be in (0, {shank_length:.3f}) m (the shank), got "
                            f"{foot_radius!r}")
        radius, source = float(foot_radius), "given"
    elif len(points) >= 2 and float(np.ptp(points @ forward)) > 0.02 * leg:
        radius, source = 0.5 * float(np.ptp(points @ forward)), "foot geometry"
    else:
        radius, source = MCGEER_RADIUS * leg, "McGeer's 0.2 x leg"
    radius = min(radius, 0.9 * shank_length)
    return radius, source, shank_length


def _distinct_legs(model: pin.Model, data: pin.Data, leaves: list[int]) -> list[int] | None:
    """The two legs' last joints: among the leaves farthest from the root, the pair that mirrors best (about as far,
    apart across the root-to-midpoint direction), whose chains part at or just below the root."""
    root = np.zeros(3)  # the root link: the world origin of a fixed-base model
    best, score = None, -math.inf
    candidates = leaves[:12]
    for i, a in enumerate(candidates):
        for b in candidates[i + 1:]:
            if len(set(_chain(model, a)) & set(_chain(model, b))) > 2:
                continue  # two ends of one limb
            pa, pb = data.oMi[a].translation - root, data.oMi[b].translation - root
            da, db = np.linalg.norm(pa), np.linalg.norm(pb)
            if min(da, db) < 0.9 * max(da, db):
                continue  # not a pair of legs: one limb is much shorter
            middle, across = 0.5 * (pa + pb), pa - pb
            if np.linalg.norm(middle) < 1e-9 or abs(across @ middle) > 0.5 * np.linalg.norm(across) * \
                    np.linalg.norm(middle):
                continue  # they do not sit side by side below the root
            if da + db > score:
                best, score = [a, b], da + db
    return best


def _is_left(model: pin.Model, chain: list[int]) -> bool:
    names = " ".join(model.names[j].lower() for j in chain)
    return "left" in names or "_l_" in names or names.startswith("l_") or " l_" in names


def _pitch_joints(model: pin.Model, data: pin.Data, chain: list[int], lateral: np.ndarray) -> list[int]:
    return [j for j in chain if model.joints[j].nv == 1 and abs(_axis(model, data, j) @ lateral) >= PITCH_ALIGNMENT]


def walker_urdf(body: ReducedBody) -> str:
    """The walker URDF of ``body``: the shipped walker's structure with this body's segments, lengths, foot and
    effort limits (a comment records where each came from)."""
    root = ET.fromstring(DEFAULT_URDF.read_text())
    root.set("name", f"{body.name}_walker")
    links = {link.get("name"): link for link in root.iter("link")}
    t, s, R = body.thigh, body.shank, body.foot_radius
    centre = s.length - R

    def inertial(link: ET.Element, z: float, mass: float, inertia: float) -> None:
        el = link.find("inertial")
        el.find("origin").set("xyz", f"0 0 {z:.10g}")
        el.find("mass").set("value", f"{mass:.10g}")
        moment = max(inertia, 1e-9)
        el.find("inertia").attrib.update({"ixx": f"{moment:.10g}", "iyy": f"{moment:.10g}",
                                          "izz": f"{0.02 * moment:.10g}"})

    for name, sign in (("shank_a", 1), ("shank_b", -1)):
        link = links[name]
        inertial(link, -s.com, s.mass, s.inertia)
        visuals = link.findall("visual")
        visuals[0].find("origin").set("xyz", f"0 {0.06 * sign:g} {-centre / 2:.10g}")
        visuals[0].find("geometry/box").set("size", f"0.05 0.04 {centre:.10g}")
        visuals[1].find("origin").set("xyz", f"0 {0.06 * sign:g} {-centre:.10g}")
        visuals[1].find("geometry/cylinder").set("radius", f"{R:.10g}")
        collision = link.find("collision")
        collision.find("origin").set("xyz", f"0 0 {-centre:.10g}")
        collision.find("geometry/cylinder").set("radius", f"{R:.10g}")
    for name, z, sign in (("thigh_a", t.length - t.com, 1), ("thigh_b", -t.com, -1)):
        link = links[name]
        inertial(link, z, t.mass, t.inertia)
        visual = link.find("visual")
        visual.find("origin").set("xyz", f"0 {0.06 * sign:g} {(t.length / 2) * (1 if sign > 0 else -1):.10g}")
        visual.find("geometry/box").set("size", f"0.07 0.04 {t.length:.10g}")
    links["hat"].find("inertial/mass").set("value", f"{body.hip_mass:.10g}")
    ankle, knee, hip, _ = body.torque_limits
    for joint in root.iter("joint"):
        name = joint.get("name")
        if name in ("hat_mount", "hip"):
            joint.find("origin").set("xyz", f"0 0 {t.length:.10g}")
        if name == "knee_b":
            joint.find("origin").set("xyz", f"0 0 {-t.length:.10g}")
        limit = joint.find("limit")
        if limit is not None:
            effort = hip if name == "hip" else knee
            limit.set("effort", f"{effort:.10g}" if math.isfinite(effort) else "400")
    ET.indent(root)
    lines = [f"The planar walker reduced from {body.source.name} ('{body.name}', {body.total_mass:.2f} kg) by",
             "kneewalker.walker.humanoid.reduce_humanoid.",
             f"Leg joints (hip, knee, ankle pitch): {', '.join(body.joints)}.",
             f"Thigh: {t.mass:.3f} kg, {t.length:.4f} m, COM {t.com:.4f} m from the hip, I {t.inertia:.5f} kg m^2.",
             f"Shank with foot: {s.mass:.3f} kg, {s.length:.4f} m, COM {s.com:.4f} m from the knee, "
             f"I {s.inertia:.5f} kg m^2.",
             f"HAT: {body.hip_mass:.3f} kg at the hip. Foot radius {R:.4f} m ({body.foot_radius_from}).",
             f"Effort limits (ankle, knee, hip), N m: {ankle:g}, {knee:g}, {hip:g}."]
    note = "\n" + "".join(f"  {line}\n" for line in lines)
    return f'<?xml version="1.0"?>\n<!--{note}-->\n' + ET.tostring(root, encoding="unicode") + "\n"
