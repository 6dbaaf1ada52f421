"""A :class:`kneewalker.control.base.DynamicsModel` for any fixed-base Pinocchio model."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from kneewalker.walker.errors import InvalidArgumentError, LimitWarning, URDFError

#: Pinocchio joints that make a floating base.
_FLOATING = ("JointModelFreeFlyer", "JointModelPlanar", "JointModelSpherical", "JointModelSphericalZYX")
#: Continuous (unbounded revolute) joints: two configuration entries (cos, sin) for one rate.
CONTINUOUS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")


def require_fixed_base(model: pin.Model) -> None:
    """InvalidArgumentError unless ``model`` is a fixed-base model of independent joints.

    Its joints may be revolute, prismatic or continuous (two configuration entries for one rate, handled through
    ``pin.integrate`` and ``pin.difference``); mimic joints and floating or spherical joints are refused.
    """
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        kind = joint.shortname()
        if kind == "JointModelMimic":
            raise InvalidArgumentError(
                f"model '{model.name}' has a mimic joint ('{model.names[joint_id]}'): kneewalker.control needs "
                "independent joints; build the model without mimic=True (each joint then has its own torque)")
        if kind in _FLOATING or (joint_id == 1 and joint.nv >= 3):
            raise InvalidArgumentError(
                f"model '{model.name}' has a floating base (joint '{model.names[joint_id]}' is a "
                f"{kind}): kneewalker.control serves fixed-base models; a floating robot needs its "
                "contacts in a DynamicsModel of its own (as the walker's rolling foot is)")
        if joint.nq != joint.nv and kind not in CONTINUOUS:
            raise InvalidArgumentError(f"model '{model.name}' has joint '{model.names[joint_id]}' ({kind}) with "
                                       f"{joint.nq} coordinates for {joint.nv} rates: only continuous joints may")


def load_model(model: pin.Model | str | Path) -> pin.Model:
    """``model`` itself, or the ``pin.Model`` of the URDF file it names (URDFError naming the file)."""
    if isinstance(model, pin.Model):
        return model
    if isinstance(model, str | Path):
        path = Path(model)
        if not path.is_file():
            raise URDFError(f"{path}: no such URDF file")
        try:
            return pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise URDFError(f"{path}: Pinocchio cannot build a model from it ({str(exc).strip()[:200]})") from exc
    raise InvalidArgumentError(f"a robot is a pinocchio.Model or the path of its URDF, got {type(model).__name__}")


def effort_limits(model: pin.Model, warn: bool = True) -> np.ndarray:
    """(nv,) the URDF's effort limits (N m, N); a limit of 0, which a URDF gives when it names none, is taken as
    no limit (inf), with a :class:`~kneewalker.walker.errors.LimitWarning` naming those joints."""
    limits = np.asarray(model.effortLimit, dtype=float).copy()
    zero = np.flatnonzero(~(limits > 0.0))
    if zero.size and warn:
        names = [joint_of(model, i) for i in zero]
        warnings.warn(LimitWarning(f"model '{model.name}': joint(s) {', '.join(names)} have an effort limit of 0 in "
                                   "the URDF: taken as unlimited (pass torque_limits to bound them)"), stacklevel=3)
    limits[zero] = math.inf
    return limits


def joint_of(model: pin.Model, v_index: int) -> str:
    """The name of the joint whose rate is ``v_index``."""
    for j in range(1, model.njoints):
        if model.idx_vs[j] <= v_index < model.idx_vs[j] + model.nvs[j]:
            return model.names[j]
    raise IndexError(v_index)


class PinocchioDynamics:
    """M, C, G of a fixed-base ``pin.Model`` (CRBA, Coriolis matrix, generalized gravity).

    Every joint is taken as actuated: ``actuation`` is the identity. Configurations have ``nq`` entries (a
    continuous joint has two, cos and sin), rates and forces ``nv``; :meth:`difference` and :meth:`integrate`
    move between them, so a controller's error is ``difference(q_d, q)``.

    Args:
        model: a ``pin.Model``, or the path of a URDF to build it from.

    Attributes:
        effort_limits: (nv,) the URDF's effort limits (inf where it gives none, see :func:`effort_limits`); the
            torque QP's default bounds.

    Example:
        >>> from kneewalker.control.robots import robot_urdf
        >>> PinocchioDynamics(robot_urdf("kinova")).nq, PinocchioDynamics(robot_urdf("kinova")).nv
        (9, 6)
    """

    def __init__(self, model: pin.Model | str | Path):
        model = load_model(model)
        require_fixed_base(model)
        self.model = model
        self.data = model.createData()
        self.nq = model.nq
        self.nv = model.nv
        self.actuation = np.eye(model.nv)
        self.effort_limits = effort_limits(model)

    def terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, G) at (q, v): kg m^2, kg m^2/s, N m for revolute joints."""
        model, data = self.model, self.data
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        G = pin.computeGeneralizedGravity(model, data, q)
        return M, C, G

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """M a + C v + G by Pinocchio's RNEA."""
        return pin.rnea(self.model, self.data, q, v, a)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """(nv,) the rates that move ``q0`` to ``q1`` in unit time (``q1 - q0`` for revolute joints; a continuous
        joint's angle difference wrapped to (-pi, pi])."""
        return pin.difference(self.model, q0, q1)

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """(nq,) the configuration ``q`` moved by the rates ``dv`` for unit time."""
        return pin.integrate(self.model, q, dv)
