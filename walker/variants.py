"""URDF variants of a walker (yourdfpy): scaled masses and lengths, another foot radius.

Parameter uncertainty in the paper ("parameters at 90% / 110% of nominal")
is a *plant* built from such a variant while the controller keeps the
nominal model. Scaling every mass and inertia by s scales M, C and G by s
exactly; scaling lengths by l moves every origin by l, scales geometry by l
and inertias by l^2 (a geometrically similar body).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import yourdfpy

from kneewalker.walker import validate
from kneewalker.walker.body import load_walker
from kneewalker.walker.errors import URDFError
from kneewalker.walker.files import write_text_atomic


def _scaled_origin(origin: np.ndarray | None, length_scale: float) -> np.ndarray | None:
    if origin is None:
        return None
    out = np.array(origin, dtype=float)
    out[:3, 3] *= length_scale
    return out


def _scale_geometry(geometry, length_scale: float) -> None:
    if geometry is None:
        return
    if geometry.box is not None:
        geometry.box.size = np.asarray(geometry.box.size) * length_scale
    if geometry.cylinder is not None:
        geometry.cylinder.radius *= length_scale
        geometry.cylinder.length *= length_scale
    if geometry.sphere is not None:
        geometry.sphere.radius *= length_scale
    if geometry.mesh is not None:
        scale = geometry.mesh.scale if geometry.mesh.scale is not None else np.ones(3)
        geometry.mesh.scale = np.asarray(scale, dtype=float) * length_scale


def _move_foot(link, centre_z: float, old_radius: float, radius: float) -> None:
    """Give a shank's foot the rolling ``radius`` (m), the sole kept where it was: every cylinder of the foot
    (collision and visual) takes the radius and its centre moves along the shank (link z) by the change, and a
    box reaching down to the old arc centre (``centre_z``, m in the link frame) is stretched to the new one."""
    new_z = centre_z + (radius - old_radius)  # the sole, centre - radius, stays put
    for element in (*link.collisions, *link.visuals):
        geometry, origin = element.geometry, element.origin
        if geometry is None or origin is None:
            continue
        if geometry.cylinder is not None and abs(origin[2, 3] - centre_z) < 1e-6:
            geometry.cylinder.radius = radius
            origin[2, 3] = new_z
        elif geometry.box is not None:
            size = np.asarray(geometry.box.size, dtype=float)
            top, bottom = origin[2, 3] + size[2] / 2, origin[2, 3] - size[2] / 2
            if abs(bottom - centre_z) < 1e-6 and top > new_z:
                size[2] = top - new_z
                geometry.box.size = size
                origin[2, 3] = (top + new_z) / 2


def urdf_variant(path: str | Path, *, mass_scale: float = 1.0, length_scale: float = 1.0,
                 foot_radius: float | None = None, output: str | Path | None = None) -> Path:
    """Write a variant of a walker URDF and return its path.

    Args:
        path: the walker URDF to start from (validated first).
        mass_scale: factor on every mass and inertia.
        length_scale: factor on every length (origins, geometry); inertias gain length_scale^2.
        foot_radius: m, new rolling radius of both feet (after length scaling); the
            arc centre moves along the shank so the knee-to-sole length is kept.
        output: file to write; default a file in the system temp folder named after the variant.

    Raises:
        URDFError: the source is not a valid walker, or the variant is not (e.g. a foot
            radius longer than the shank).

    Example:
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> tall = Biped.from_urdf(urdf_variant(biped.urdf_path, length_scale=1.1, foot_radius=0.25))
        >>> round(tall.body.leg_length / biped.body.leg_length, 6), tall.foot_radius, round(tall.total_mass, 6)
        (1.1, 0.25, 75.0)
    """
    loaded = load_walker(path)
    mass_scale = validate.positive("mass_scale", mass_scale)
    length_scale = validate.positive("length_scale", length_scale)
    if foot_radius is not None:
        foot_radius = validate.positive("foot_radius", foot_radius)
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False, load_collision_meshes=False)
    robot = urdf.robot
    for link in robot.links:
        if link.inertial is not None:
            link.inertial.mass *= mass_scale
            if link.inertial.inertia is not None:
                link.inertial.inertia = np.asarray(link.inertial.inertia) * mass_scale * length_scale**2
            link.inertial.origin = _scaled_origin(link.inertial.origin, length_scale)
        for element in (*link.visuals, *link.collisions):
            element.origin = _scaled_origin(element.origin, length_scale)
            _scale_geometry(element.geometry, length_scale)
    for joint in robot.joints:
        joint.origin = _scaled_origin(joint.origin, length_scale)
    if foot_radius is not None:
        body = loaded.body
        knee_to_sole = body.shank.length * length_scale
        if foot_radius >= knee_to_sole:
            raise URDFError(f"{path}: foot_radius {foot_radius} m is not shorter than the knee-to-sole "
                            f"length {knee_to_sole:.3f} m")
        for name in (body.link_names[0], body.link_names[3]):
            link = next(link for link in robot.links if link.name == name)
            _move_foot(link, -body.foot_centre_below_knee * length_scale, body.foot_radius * length_scale,
                       foot_radius)
    if output is None:
        tag = f"m{mass_scale:g}-l{length_scale:g}" + (f"-r{foot_radius:g}" if foot_radius is not None else "")
        folder = Path(tempfile.gettempdir()) / "kneewalker-variants"
        folder.mkdir(parents=True, exist_ok=True)
        output = folder / f"{Path(path).stem}-{tag}.urdf"
    # A unique temporary file, then a rename: parallel workers may write the same variant at once.
    output = write_text_atomic(output, urdf.write_xml_string().decode("ascii"))
    load_walker(output)  # the variant must itself be a valid walker
    return output
