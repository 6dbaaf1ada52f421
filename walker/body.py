"""Reading a walker URDF: validation, the body description and the Pinocchio models.

A walker URDF is a serial chain foot A -> knee A -> hip -> knee B -> foot B
with three revolute joints about +y; fixed joints may hang extra links on it, but
the model has no torso joint, so a link fixed to a thigh (the HAT) must be a point
mass at the hip (no offset, no rotational inertia), and links fixed to the shanks
must be the same on both legs. Each shank carries one collision cylinder whose
origin is its foot-arc centre, whose axis is along y and whose radius is the
rolling radius R. At all joint angles zero the walker must stand straight
with both legs together (knees over feet, hip over knees), and both legs must
be identical (the impact relabeling swaps them); a mass lumped exactly at the
hip may sit on either thigh.

Everything a URDF can get wrong raises :class:`kneewalker.walker.errors.URDFError` with a
message naming the file, the element and the offending value.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import yourdfpy

from kneewalker.walker.errors import URDFError
from kneewalker.walker.validate import MAX_URDF_BYTES

#: Names of the three root joints of the floating planar model (x, z, pitch).
ROOT_JOINTS = ("root_x", "root_z", "root_pitch")
#: Index (Pinocchio joint id) of the stance-shank body in the floating model.
STANCE_SHANK_JOINT = 3
#: Frame names of the foot-arc centres in the floating model.
STANCE_FOOT_FRAME = "stance_foot_centre"
SWING_FOOT_FRAME = "swing_foot_centre"
_TOL = 1e-6


@dataclass(frozen=True)
class Segment:
    """Mass properties of one rigid segment, in its leg's own terms.

    Attributes:
        name: URDF link name of the segment.
        mass: kg, including links fixed to it (the HAT is reported apart).
        length: m, proximal joint to distal joint (shank: knee to sole).
        com: m, distance of the COM from the proximal joint along the leg
            (hip for a thigh, knee for a shank).
        inertia: kg m^2, moment of inertia about the COM, about y.

    Example:
        >>> from kneewalker.walker import Biped
        >>> thigh = Biped.default().body.thigh
        >>> thigh.mass, thigh.length, round(thigh.com, 3), thigh.inertia  # kg, m, m from the hip, kg m^2
        (7.5, 0.429, 0.186, 0.144)
    """

    name: str
    mass: float
    length: float
    com: float
    inertia: float


@dataclass(frozen=True)
class BodyDescription:
    """What the URDF says about the walker, in SI units.

    Attributes:
        path: the URDF file.
        name: the robot name.
        thigh, shank: the segment properties (both legs are identical).
        hip_mass: kg, mass lumped at the hip (HAT) beyond the thighs' own.
        foot_radius: m, rolling radius R of each foot.
        foot_centre_below_knee: m, distance from the knee to the foot-arc centre.
        total_mass: kg.
        joint_names: URDF names of the stance knee, hip and swing knee joints.
        link_names: URDF names of stance shank, stance thigh, swing thigh, swing shank.

    Example:
        >>> from kneewalker.walker import Biped
        >>> body = Biped.default().body
        >>> body.name, round(body.total_mass, 6), round(body.leg_length, 3), body.foot_radius  # kg, m
        ('kneewalker', 75.0, 0.928, 0.186)
    """

    path: Path
    name: str
    thigh: Segment
    shank: Segment
    hip_mass: float
    foot_radius: float
    foot_centre_below_knee: float
    total_mass: float
    joint_names: tuple[str, str, str]
    link_names: tuple[str, str, str, str]

    @property
    def leg_length(self) -> float:
        """Hip to sole with the knee straight, m."""
        return self.thigh.length + self.shank.length


@dataclass(frozen=True)
class LoadedWalker:
    """The outcome of loading a walker URDF.

    Attributes:
        body: the validated description.
        fixed_model: the URDF as Pinocchio builds it (fixed base at shank A's frame).
        floating_model: planar floating model, root joints PX, PZ, RY placed at
            foot A's arc centre, then the URDF chain (nq = nv = 6).
        swing_foot_placement: placement of foot B's arc centre in the frame of
            the last joint (swing knee) of ``floating_model``; both arc centres
            are frames of ``floating_model`` (STANCE_FOOT_FRAME, SWING_FOOT_FRAME).
    """

    body: BodyDescription
    fixed_model: pin.Model
    floating_model: pin.Model
    swing_foot_placement: pin.SE3


def _fail(path: Path, element: str, message: str) -> URDFError:
    return URDFError(f"{path}: {element}: {message}")


#: Numeric attributes of URDF elements: (tag, attribute) -> how many numbers.
_NUMBERS = {("origin", "xyz"): 3, ("origin", "rpy"): 3, ("axis", "xyz"): 3, ("mass", "value"): 1,
            ("cylinder", "radius"): 1, ("cylinder", "length"): 1, ("sphere", "radius"): 1, ("box", "size"): 3,
            ("mesh", "scale"): 3, ("limit", "lower"): 1, ("limit", "upper"): 1, ("limit", "effort"): 1,
            ("limit", "velocity"): 1, ("dynamics", "damping"): 1, ("dynamics", "friction"): 1,
            **{("inertia", k): 1 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}}
_MESH_FORMATS = (".stl", ".dae", ".obj", ".ply")


def _describe(element: ET.Element, parents: dict[ET.Element, ET.Element]) -> str:
    """``link 'shank' <visual><geometry><mesh>``: the named ancestor and the path down to ``element``."""
    tags = []
    node: ET.Element | None = element
    while node is not None and node.tag not in ("link", "joint", "robot"):
        tags.append(f"<{node.tag}>")
        node = parents.get(node)
    owner = f"{node.tag} '{node.get('name')}' " if node is not None and node.tag != "robot" else ""
    return owner + "".join(reversed(tags))


def _prevalidate(path: Path, root: ET.Element, package_dirs: tuple[str, ...]) -> None:
    """What the C++ URDF parser would reject with a multi-line message (or accept and fail on later)."""
    parents = {child: parent for parent in root.iter() for child in parent}
    for kind in ("link", "joint"):
        seen: set[str] = set()
        for element in root.findall(kind):
            name = element.get("name")
            if not name:
                raise _fail(path, f"<{kind}>", "has no name")
            if name in seen:
                raise _fail(path, f"{kind} '{name}'", f"the name is used by two <{kind}> elements")
            seen.add(name)
    for element in root.iter():
        for attribute, value in element.attrib.items():
            count = _NUMBERS.get((element.tag, attribute))
            if count is None:
                continue
            try:
                numbers = [float(x) for x in value.split()]
            except ValueError:
                numbers = []
            if len(numbers) != count or not all(math.isfinite(x) for x in numbers):
                raise _fail(path, f"{_describe(element, parents)} {attribute}",
                            f"must be {count} finite number{'s' if count > 1 else ''}, got {value!r}")
        if element.tag == "mesh":
            _check_mesh(path, element.get("filename") or "", _describe(element, parents), package_dirs)


def _check_mesh(path: Path, filename: str, where: str, package_dirs: tuple[str, ...]) -> None:
    """A mesh must be a local file of a known format: remote URLs are not fetched."""
    if "://" in filename and not filename.startswith(("package://", "file://")):
        raise _fail(path, f"{where} filename", f"only local meshes are read (package:// or a file), got {filename!r}")
    if filename.startswith("package://"):
        rest = filename[len("package://"):]
        candidates = [Path(d) / rest for d in package_dirs]
        if not any(c.is_file() for c in candidates):
            searched = ", ".join(str(d) for d in package_dirs) or "no package folders (pass package_dirs)"
            raise _fail(path, f"{where} filename", f"{filename!r} not found in {searched}")
        target = next(c for c in candidates if c.is_file())
    else:
        local = filename[len("file://"):] if filename.startswith("file://") else filename
        target = Path(local) if Path(local).is_absolute() else path.parent / local
        if not target.is_file():
            raise _fail(path, f"{where} filename", f"mesh file {str(target)!r} not found")
    if target.suffix.lower() not in _MESH_FORMATS:
        raise _fail(path, f"{where} filename", f"{filename!r} is not a mesh ({', '.join(_MESH_FORMATS)})")


@contextlib.contextmanager
def quiet_stderr() -> Iterator[None]:
    """Keep a C++ library's diagnostics (urdfdom's) off the user's terminal: fd 2 goes to /dev/null."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _parse(path: Path, package_dirs: tuple[str, ...] = ()) -> yourdfpy.URDF:
    if not path.is_file():
        raise URDFError(f"{path}: file not found" if not path.exists() else f"{path}: not a regular file")
    if path.stat().st_size > MAX_URDF_BYTES:
        raise URDFError(f"{path}: larger than the {MAX_URDF_BYTES // 2**20} MiB a walker URDF may have")
    raw = path.read_bytes()
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise URDFError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); save the URDF as UTF-8") \
            from exc
    if re.search(rb"<!(DOCTYPE|ENTITY)", raw):  # yourdfpy's parser refuses them with chatter; a URDF needs none
        raise URDFError(f"{path}: has a DOCTYPE or entity declaration; a URDF needs none (write the values out)")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise URDFError(f"{path}: not well-formed XML ({exc})") from exc
    if root.tag != "robot":
        raise _fail(path, f"<{root.tag}>", "the root element must be <robot>")
    _prevalidate(path, root, package_dirs)
    try:
        return yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises assorted types for bad content
        raise URDFError(f"{path}: cannot be read as URDF ({str(exc).splitlines()[0] if str(exc) else exc!r})") \
            from exc


def _check_inertials(path: Path, robot: yourdfpy.Robot) -> None:
    for link in robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        mass = inertial.mass
        if mass is None or not math.isfinite(mass) or mass <= 0.0:
            raise _fail(path, f"link '{link.name}' <inertial><mass>",
                        f"mass must be positive, got {mass}")
        inertia = np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)))
        if not np.all(np.isfinite(inertia)):
            raise _fail(path, f"link '{link.name}' <inertial><inertia>", "values must be finite")
        eig = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        scale = max(1.0, float(np.abs(eig).max()))
        triangle = (eig[0] + eig[1] >= eig[2] - 1e-12 * scale)
        if eig[0] < -1e-12 * scale or not triangle:
            values = {k: float(inertia[i, j]) for k, (i, j) in
                      {"ixx": (0, 0), "iyy": (1, 1), "izz": (2, 2), "ixy": (0, 1), "ixz": (0, 2),
                       "iyz": (1, 2)}.items()}
            raise _fail(path, f"link '{link.name}' <inertial><inertia>",
                        f"not positive-definite (principal moments {np.round(eig, 6).tolist()}, "
                        f"given {values})")


def _chain(path: Path, robot: yourdfpy.Robot) -> tuple[list[str], list[yourdfpy.Joint]]:
    """Return the four segment links (root first) and the three movable joints."""
    links = {link.name for link in robot.links}
    if not links:
        raise _fail(path, "<robot>", "has no <link>")
    children: dict[str, list[yourdfpy.Joint]] = {}
    parent_of: dict[str, str] = {}
    for joint in robot.joints:
        for role, name in (("parent", joint.parent), ("child", joint.child)):
            if name not in links:
                raise _fail(path, f"joint '{joint.name}' <{role}>", f"link '{name}' does not exist")
        if joint.child in parent_of:
            raise _fail(path, f"joint '{joint.name}'", f"link '{joint.child}' has two parents")
        parent_of[joint.child] = joint.parent
        children.setdefault(joint.parent, []).append(joint)
    roots = sorted(links - set(parent_of))
    if len(roots) != 1:
        raise _fail(path, "<robot>", f"must be one tree with a single root link, found roots {roots}")
    for joint in robot.joints:
        if joint.type == "fixed":
            continue
        if joint.type != "revolute":
            hint = " (Pinocchio makes a continuous joint a 2-coordinate joint)" if joint.type == "continuous" else ""
            raise _fail(path, f"joint '{joint.name}' type",
                        f"must be revolute or fixed, got '{joint.type}'{hint}")
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), dtype=float)
        if np.linalg.norm(axis - np.array([0.0, 1.0, 0.0])) > 1e-9:
            raise _fail(path, f"joint '{joint.name}' <axis>",
                        f"must be '0 1 0' (sagittal plane, rotation about +y), got {axis.tolist()}")
        if joint.mimic is not None:
            raise _fail(path, f"joint '{joint.name}' <mimic>", "mimic joints are not supported")

    revolute = [j for j in robot.joints if j.type != "fixed"]
    if len(revolute) != 3:
        names = ", ".join(f"'{j.name}'" for j in revolute) or "none"
        raise _fail(path, "<robot>", "the walker needs exactly three revolute joints (stance knee, hip, swing knee), "
                    f"found {len(revolute)}: {names}")
    # Walk from the root; fixed joints hang extra links on the current segment.
    segments: list[str] = [roots[0]]
    movable: list[yourdfpy.Joint] = []
    while len(movable) < 3:
        group = _segment_links(children, segments[-1])
        out = [j for link in group for j in children.get(link, []) if j.type != "fixed"]
        if len(out) != 1:
            where = ", ".join(f"'{j.name}'" for j in out) or "no revolute joint"
            raise _fail(path, f"link '{segments[-1]}'",
                        f"the revolute joints must form one serial chain from the root; this segment has {where}")
        movable.append(out[0])
        segments.append(out[0].child)
    return segments, movable


def _segment_links(children: dict[str, list[yourdfpy.Joint]], link: str) -> set[str]:
    """The link plus every link hung on it by fixed joints."""
    out = {link}
    stack = [link]
    while stack:
        for joint in children.get(stack.pop(), []):
            if joint.type == "fixed":
                out.add(joint.child)
                stack.append(joint.child)
    return out


def _foot(path: Path, robot: yourdfpy.Robot, link_name: str) -> tuple[float, np.ndarray]:
    """Radius and arc-centre position (in the link frame) of the link's foot cylinder."""
    link = next(link for link in robot.links if link.name == link_name)
    cylinders = [c for c in link.collisions if c.geometry is not None and c.geometry.cylinder is not None]
    if len(cylinders) != 1:
        raise _fail(path, f"link '{link_name}' <collision>",
                    f"a shank must carry exactly one foot <cylinder>, found {len(cylinders)}")
    cyl = cylinders[0]
    radius = cyl.geometry.cylinder.radius
    if radius is None or not math.isfinite(radius) or radius <= 0.0:
        raise _fail(path, f"link '{link_name}' <collision><cylinder radius>",
                    f"foot radius must be positive, got {radius}")
    origin = np.eye(4) if cyl.origin is None else np.asarray(cyl.origin)
    axis = origin[:3, 2]
    if abs(abs(axis[1]) - 1.0) > 1e-6:
        raise _fail(path, f"link '{link_name}' <collision><origin rpy>",
                    f"foot cylinder axis must lie along y (rpy='1.5708 0 0'), its axis is {np.round(axis, 6).tolist()}")
    return float(radius), origin[:3, 3].copy()


def _floating_model(fixed: pin.Model, foot_centre: np.ndarray) -> pin.Model:
    base = pin.Model()
    base.name = fixed.name
    parent = 0
    for name, joint in zip(ROOT_JOINTS, (pin.JointModelPX(), pin.JointModelPZ(), pin.JointModelRY()), strict=True):
        parent = base.addJoint(parent, joint, pin.SE3.Identity(), name)
        base.addJointFrame(parent)
    mount = base.addFrame(pin.Frame(STANCE_FOOT_FRAME, parent, base.getFrameId(ROOT_JOINTS[-1]),
                                    pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    # The URDF root frame sits at -foot_centre from the arc centre.
    return pin.appendModel(base, fixed, mount, pin.SE3(np.eye(3), -foot_centre))


def _world_inertia(model: pin.Model, data: pin.Data, joint: int) -> tuple[float, np.ndarray, float]:
    """(mass, COM in world x-z, I_yy about COM) of a joint's body at the current placement."""
    inertia = data.oMi[joint].act(model.inertias[joint])
    com = inertia.lever
    return float(inertia.mass), np.array([com[0], com[2]]), float(inertia.inertia[1, 1])


def _about(mass: float, com: np.ndarray, i_com: float, point: np.ndarray) -> tuple[np.ndarray, float]:
    """First moment (kg m) and y-inertia (kg m^2) of a body about a point of the x-z plane."""
    r = com - point
    return mass * r, i_com + mass * float(r @ r)


def _check_standing(path: Path, floating: pin.Model, data: pin.Data, joints: list, swing_foot: pin.SE3
                    ) -> tuple[np.ndarray, np.ndarray]:
    """At zero angles: knee A over foot A, hip over knee A, and leg B on leg A. Returns (knee A, hip) x-z."""
    knee_a = data.oMi[STANCE_SHANK_JOINT + 1].translation[[0, 2]]
    hip = data.oMi[STANCE_SHANK_JOINT + 2].translation[[0, 2]]
    knee_b = data.oMi[STANCE_SHANK_JOINT + 3].translation[[0, 2]]
    foot_b = (data.oMi[floating.njoints - 1] * swing_foot).translation[[0, 2]]
    foot_a = np.zeros(2)
    stand = "at zero joint angles the walker must stand straight with the legs together"
    for joint, label, lower, upper in ((joints[0], "knee A over foot A", foot_a, knee_a),
                                       (joints[1], "hip over knee A", knee_a, hip)):
        if abs(upper[0] - lower[0]) > _TOL or upper[1] <= lower[1]:
            raise _fail(path, f"joint '{joint.name}' <origin>",
                        f"{stand} ({label}: offset {np.round(upper - lower, 6).tolist()} m)")
    for label, a, b in (("knee", knee_a, knee_b), ("foot centre", foot_a, foot_b)):
        if np.linalg.norm(a - b) > _TOL:
            raise _fail(path, f"joint '{joints[2].name}' <origin>",
                        f"{stand}: the two legs differ, {label} A at {np.round(a, 6).tolist()} m, "
                        f"{label} B at {np.round(b, 6).tolist()} m")
    return knee_a, hip


def _check_identical_legs(path: Path, floating: pin.Model, data: pin.Data, segments: list[str],
                          knee: np.ndarray, hip: np.ndarray) -> list[tuple[float, np.ndarray, float]]:
    """Shanks alike about the knee, thighs alike about the hip (a hip point mass aside).

    Returns (mass, COM x-z, I_yy about the COM) of stance shank, stance thigh, swing thigh, swing shank.
    """
    bodies = [_world_inertia(floating, data, STANCE_SHANK_JOINT + k) for k in range(4)]
    (m_sa, c_sa, i_sa), (m_ta, c_ta, i_ta), (m_tb, c_tb, i_tb), (m_sb, c_sb, i_sb) = bodies
    first_sa, inertia_sa = _about(m_sa, c_sa, i_sa, knee)
    first_sb, inertia_sb = _about(m_sb, c_sb, i_sb, knee)
    first_ta, inertia_ta = _about(m_ta, c_ta, i_ta, hip)
    first_tb, inertia_tb = _about(m_tb, c_tb, i_tb, hip)
    checks = (
        (segments[3], "mass", m_sa, m_sb),
        (segments[3], "first moment about the knee", first_sa, first_sb),
        (segments[3], "inertia about the knee", inertia_sa, inertia_sb),
        (segments[2], "first moment about the hip", first_ta, first_tb),
        (segments[2], "inertia about the hip", inertia_ta, inertia_tb),
    )
    for link, what, a, b in checks:
        if np.max(np.abs(np.asarray(a) - np.asarray(b))) > _TOL * max(1.0, float(np.max(np.abs(a)))):
            raise _fail(path, f"link '{link}' <inertial>",
                        f"both legs must be identical: {what} is {np.round(a, 6).tolist()} on leg A "
                        f"and {np.round(b, 6).tolist()} on leg B")
    return bodies


def _check_hip_masses(path: Path, robot: yourdfpy.Robot, floating: pin.Model, data: pin.Data, segments: list[str],
                      hip: np.ndarray) -> None:
    """Links fixed to a thigh (the HAT) must be point masses at the hip: the model has no torso joint, and a
    mass anywhere else on one thigh would make the legs differ. The message names the offending link."""
    children: dict[str, list[yourdfpy.Joint]] = {}
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint)
    links = {link.name: link for link in robot.links}
    pin.updateFramePlacements(floating, data)
    for thigh in segments[1:3]:
        for name in sorted(_segment_links(children, thigh) - {thigh}):
            inertial = links[name].inertial
            if inertial is None or inertial.mass is None or inertial.mass <= 0.0:
                continue
            origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, float)
            frame = data.oMf[floating.getFrameId(name)]
            com = frame.rotation @ origin[:3, 3] + frame.translation
            offset = float(np.linalg.norm(com[[0, 2]] - hip))
            rule = (f"the model has no torso joint, so a link fixed to thigh '{thigh}' (a HAT) must be a point "
                    "mass at the hip")
            if offset > 1e-6:
                raise _fail(path, f"link '{name}' <inertial>", f"{rule}; its centre of mass is {offset:.4f} m from "
                                                               "the hip")
            inertia = np.asarray(inertial.inertia, float)
            if np.abs(inertia).max() > 1e-9:
                raise _fail(path, f"link '{name}' <inertial><inertia>",
                            f"{rule}; it has rotational inertia (largest entry {np.abs(inertia).max():.4g} kg m^2)")


def load_walker(path: str | Path, package_dirs: tuple[str, ...] = ()) -> LoadedWalker:
    """Read, validate and model a walker URDF.

    Args:
        path: URDF file.
        package_dirs: folders where ``package://`` meshes are looked for.

    Returns:
        The validated :class:`LoadedWalker`.

    Raises:
        URDFError: the file is missing, malformed, or not a valid walker.
    """
    path = Path(path)
    urdf = _parse(path, tuple(str(d) for d in package_dirs))
    robot = urdf.robot
    _check_inertials(path, robot)
    segments, joints = _chain(path, robot)
    for name in segments:
        link = next(link for link in robot.links if link.name == name)
        if link.inertial is None:
            raise _fail(path, f"link '{name}'", "a walker segment needs an <inertial> with positive mass")
    radius_a, centre_a = _foot(path, robot, segments[0])
    radius_b, centre_b = _foot(path, robot, segments[3])
    if abs(radius_a - radius_b) > _TOL * max(1.0, radius_a):
        raise _fail(path, f"link '{segments[3]}' <collision><cylinder radius>",
                    f"both feet must have the same radius, got {radius_a} and {radius_b}")
    try:
        with quiet_stderr():
            fixed = pin.buildModelFromUrdf(str(path))
    except Exception as exc:
        raise URDFError(f"{path}: Pinocchio cannot build it ({str(exc).splitlines()[0] if str(exc) else exc!r})") \
            from exc
    floating = _floating_model(fixed, centre_a)

    swing_joint = floating.njoints - 1
    body_frame = floating.frames[floating.getFrameId(segments[3])]
    swing_foot = body_frame.placement * pin.SE3(np.eye(3), centre_b)
    floating.addFrame(pin.Frame(SWING_FOOT_FRAME, swing_joint, floating.getFrameId(segments[3]), swing_foot,
                                pin.FrameType.OP_FRAME))

    data = floating.createData()
    pin.forwardKinematics(floating, data, pin.neutral(floating))
    knee_a, hip = _check_standing(path, floating, data, joints, swing_foot)
    _check_hip_masses(path, robot, floating, data, segments, hip)
    (m_sa, c_sa, i_sa), (m_ta, c_ta, i_ta), (m_tb, c_tb, i_tb), (m_sb, c_sb, i_sb) = _check_identical_legs(
        path, floating, data, segments, knee_a, hip)
    # A point mass at the hip (the HAT) may sit on either thigh: the lighter one is the bare thigh.
    hip_mass = abs(m_ta - m_tb)
    m_t, c_t, i_t = (m_tb, c_tb, i_tb) if m_tb <= m_ta else (m_ta, c_ta, i_ta)
    thigh_length = float(hip[1] - knee_a[1])
    centre_below_knee = float(knee_a[1])
    if radius_a > thigh_length + centre_below_knee:
        # A rolling foot is a short arc under the shank, not a wheel larger than the leg.
        raise _fail(path, f"link '{segments[0]}' <collision><cylinder radius>",
                    f"foot radius {radius_a} m exceeds the leg from hip to arc centre "
                    f"({thigh_length + centre_below_knee:.4f} m)")
    thigh = Segment(segments[2] if m_tb <= m_ta else segments[1], m_t, thigh_length, float(hip[1] - c_t[1]), i_t)
    shank = Segment(segments[3], m_sb, centre_below_knee + radius_a, float(knee_a[1] - c_sb[1]), i_sb)
    body = BodyDescription(
        path=path, name=robot.name, thigh=thigh, shank=shank, hip_mass=float(hip_mass),
        foot_radius=radius_a, foot_centre_below_knee=centre_below_knee,
        total_mass=float(m_sa + m_ta + m_tb + m_sb),
        joint_names=(joints[0].name, joints[1].name, joints[2].name),
        link_names=(segments[0], segments[1], segments[2], segments[3]),
    )
    return LoadedWalker(body, fixed, floating, swing_foot)
