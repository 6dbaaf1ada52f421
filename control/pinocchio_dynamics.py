"""A :class:`kneewalker.control.base.DynamicsModel` for any fixed-base Pinocchio model."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kneewalker.walker.errors import InvalidArgumentError

#: Pinocchio joints that make a floating base.
_FLOATING = ("JointModelFreeFlyer", "JointModelPlanar", "JointModelSpherical", "JointModelSphericalZYX")


def require_fixed_base(model: pin.Model) -> None:
    """InvalidArgumentError unless ``model`` is a fixed-base model with one coordinate per joint."""
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        if joint.shortname() in _FLOATING or (joint_id == 1 and joint.nv >= 3):
            raise InvalidArgumentError(
                f"model '{model.name}' has a floating base (joint '{model.names[joint_id]}' is a "
                f"{joint.shortname()}): kneewalker.control serves fixed-base models; a floating robot needs its "
                "contacts in a DynamicsModel of its own (as the walker's rolling foot is)")
    if model.nq != model.nv:
        bad = next(model.names[j] for j in range(1, model.njoints) if model.joints[j].nq != model.joints[j].nv)
        raise InvalidArgumentError(f"model '{model.name}' has nq={model.nq} != nv={model.nv} (joint '{bad}'): use "
                                   "joints with one coordinate each (no continuous or spherical joints)")


class PinocchioDynamics:
    """M, C, G of a fixed-base ``pin.Model`` (CRBA, Coriolis matrix, generalized gravity).

    Every joint is taken as actuated: ``actuation`` is the identity. Coordinates
    are Pinocchio's (nq must equal nv: no continuous or spherical joints).
    """

    def __init__(self, model: pin.Model):
        require_fixed_base(model)
        self.model = model
        self.data = model.createData()
        self.nv = model.nv
        self.actuation = np.eye(model.nv)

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
