"""CasADi transcription of a Pinocchio model.

PyPI's Pinocchio has no ``pinocchio.casadi``, so this module rebuilds the
recursive algorithms as CasADi SX expressions directly from a ``pin.Model``'s
own data: parents, joint placements, joint types and axes, and inertias.
Supported joints: revolute (RX, RY, RZ, unaligned) and prismatic (PX, PY, PZ,
unaligned), one coordinate each. Composite and multi-DoF joints (free-flyer,
planar, spherical) raise :class:`kneewalker.walker.errors.InvalidArgumentError`; a
planar floating base is expressed as three explicit joints (PX, PZ, RY).

The inertias can be symbolic too (:meth:`SymbolicModel.inverse_dynamics` with an
``inertias`` vector, :func:`inertia_vector` for a model's numbers): one
compiled function then serves every body of the same kinematic structure,
e.g. the walker with its masses scaled.

Conventions follow Pinocchio: spatial motions and forces are (linear,
angular) in the body frame of each joint; ``liMi`` maps child to parent
coordinates; gravity is ``model.gravity``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from kneewalker.walker.errors import InvalidArgumentError

_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}


@dataclass(frozen=True)
class _Joint:
    kind: str  # "revolute" or "prismatic"
    axis: np.ndarray  # unit axis in the joint frame
    parent: int
    placement_R: np.ndarray
    placement_p: np.ndarray
    idx_q: int
    idx_v: int


def _joint_info(model: pin.Model, i: int) -> _Joint:
    joint = model.joints[i]
    name = joint.shortname()
    if joint.nq != 1 or joint.nv != 1:
        raise InvalidArgumentError(f"joint '{model.names[i]}' of type {name} has nq={joint.nq}: only one-coordinate "
                                   "revolute and prismatic joints are transcribed")
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        kind, axis = "revolute", _AXES[name[-1]]
    elif name in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        kind, axis = "prismatic", _AXES[name[-1]]
    elif name == "JointModelRevoluteUnaligned":
        kind, axis = "revolute", np.asarray(joint.extract().axis, dtype=float)
    elif name == "JointModelPrismaticUnaligned":
        kind, axis = "prismatic", np.asarray(joint.extract().axis, dtype=float)
    else:
        raise InvalidArgumentError(f"joint '{model.names[i]}' has unsupported type {name}")
    placement = model.jointPlacements[i]
    return _Joint(kind, axis / np.linalg.norm(axis), model.parents[i], np.array(placement.rotation),
                  np.array(placement.translation), joint.idx_q, joint.idx_v)


def _rotation(axis: np.ndarray, angle) -> ca.SX:
    """Rodrigues' formula, exact for the principal axes."""
    K = ca.SX(_skew_np(axis))
    return ca.SX.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


def _skew_np(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


#: Inertial parameters per body in :func:`inertia_vector`: mass, COM (3), rotational inertia about the COM
#: (xx, xy, xz, yy, yz, zz).
PARAMETERS_PER_BODY = 10


def inertia_vector(model: pin.Model) -> np.ndarray:
    """The inertial parameters of every body (joint 1..n) of a Pinocchio model, 10 per body (SI units).

    Example:
        >>> from kneewalker.walker import Biped
        >>> inertia_vector(Biped.default().model).shape  # 10 per body (mass, first moments, rotational inertia)
        (60,)
    """
    out = []
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        Ic = np.array(inertia.inertia)
        out += [float(inertia.mass), *np.array(inertia.lever), Ic[0, 0], Ic[0, 1], Ic[0, 2], Ic[1, 1], Ic[1, 2],
                Ic[2, 2]]
    return np.array(out)


def _inertias_from_vector(p, n: int) -> list[tuple]:
    """(mass, COM, inertia matrix) per body from :func:`inertia_vector`'s layout (numbers or CasADi)."""
    out = []
    for k in range(n):
        b = PARAMETERS_PER_BODY * k
        m, c = p[b], ca.vertcat(p[b + 1], p[b + 2], p[b + 3])
        xx, xy, xz, yy, yz, zz = (p[b + 4 + j] for j in range(6))
        out.append((m, c, ca.vertcat(ca.horzcat(xx, xy, xz), ca.horzcat(xy, yy, yz), ca.horzcat(xz, yz, zz))))
    return out


class SymbolicModel:
    """CasADi twin of a Pinocchio model (revolute/prismatic joints).

    Attributes:
        model: the Pinocchio model transcribed.
        nq, nv: sizes (equal here).
        rnea, crba, gravity: CasADi Functions ``rnea(q, v, a) -> tau``,
            ``crba(q) -> M``, ``gravity(q) -> g`` (SI units of the model).

    Example:
        >>> import casadi as ca
        >>> import numpy as np
        >>> import pinocchio as pin
        >>> from kneewalker.walker import Biped
        >>> model = Biped.default().model
        >>> symbolic = SymbolicModel(model)
        >>> q = np.array([0.0, 0.9, 0.1, -0.2, 0.3, 0.1])
        >>> tau = symbolic.rnea(ca.DM(q), ca.DM.zeros(model.nv), ca.DM.zeros(model.nv))  # gravity, as Pinocchio's
        >>> bool(np.allclose(np.array(tau).ravel(), pin.rnea(model, model.createData(), q, np.zeros(6), np.zeros(6))))
        True
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.nq = model.nq
        self.nv = model.nv
        self._joints = [_joint_info(model, i) for i in range(1, model.njoints)]
        self._inertias = [(float(model.inertias[i].mass), np.array(model.inertias[i].lever),
                           np.array(model.inertias[i].inertia)) for i in range(1, model.njoints)]
        self._gravity = np.array(model.gravity.linear)
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", self.nv)
        a = ca.SX.sym("a", self.nv)
        self.rnea = ca.Function("rnea", [q, v, a], [self._rnea(q, v, a, gravity=True)], ["q", "v", "a"], ["tau"])
        self.gravity = ca.Function("gravity", [q], [self._rnea(q, ca.SX.zeros(self.nv), ca.SX.zeros(self.nv),
                                                                gravity=True)], ["q"], ["g"])
        # CRBA by columns of the gravity-free, velocity-free inverse dynamics (exact: M is linear in a).
        M = ca.horzcat(*[self._rnea(q, ca.SX.zeros(self.nv), ca.DM(np.eye(self.nv)[:, k]), gravity=False)
                         for k in range(self.nv)])
        self.crba = ca.Function("crba", [q], [0.5 * (M + M.T)], ["q"], ["M"])

    # ------------------------------------------------------------------ kinematics
    def _local(self, joint: _Joint, qi):
        """liMi = placement * joint motion: (R, p) of the child in the parent frame."""
        if joint.kind == "revolute":
            Rj = _rotation(joint.axis, qi)
            pj = ca.SX.zeros(3)
        else:
            Rj = ca.SX.eye(3)
            pj = ca.SX(joint.axis) * qi
        R0 = ca.SX(joint.placement_R)
        return R0 @ Rj, ca.SX(joint.placement_p) + R0 @ pj

    def _subspace(self, joint: _Joint) -> tuple[ca.SX, ca.SX]:
        axis = ca.SX(joint.axis)
        zero = ca.SX.zeros(3)
        return (zero, axis) if joint.kind == "revolute" else (axis, zero)

    def placements(self, q) -> list[tuple[ca.SX, ca.SX]]:
        """World placements (R, p) of every joint frame, index 0 = universe."""
        out = [(ca.SX.eye(3), ca.SX.zeros(3))]
        for joint in self._joints:
            R, p = self._local(joint, q[joint.idx_q])
            Rp, pp = out[joint.parent]
            out.append((Rp @ R, pp + Rp @ p))
        return out

    def frame_placement(self, q, frame_id: int) -> tuple[ca.SX, ca.SX]:
        """World rotation and position of a Pinocchio frame."""
        frame = self.model.frames[frame_id]
        R, p = self.placements(q)[frame.parentJoint]
        return R @ ca.SX(np.array(frame.placement.rotation)), p + R @ ca.SX(np.array(frame.placement.translation))

    def frame_position(self, q, frame_id: int) -> ca.SX:
        """World position (3,) of a Pinocchio frame."""
        return self.frame_placement(q, frame_id)[1]

    # ------------------------------------------------------------------ dynamics
    @property
    def n_inertia_parameters(self) -> int:
        """Length of the ``inertias`` vector of :meth:`inverse_dynamics`."""
        return PARAMETERS_PER_BODY * len(self._joints)

    def inverse_dynamics(self, q, v, a, inertias=None, gravity: bool = True):
        """RNEA as an expression: M(q) a + C(q, v) v + g(q), optionally with symbolic inertias.

        Args:
            q, v, a: CasADi expressions (nq, nv, nv).
            inertias: None for the model's own, or a vector laid out as :func:`inertia_vector`.
            gravity: include the gravity term.
        """
        bodies = None if inertias is None else _inertias_from_vector(inertias, len(self._joints))
        return self._rnea(q, v, a, gravity, bodies)

    def _rnea(self, q, v, a, gravity: bool, bodies: list | None = None):
        n = len(self._joints)
        vel: list[tuple] = [(ca.SX.zeros(3), ca.SX.zeros(3))]
        acc: list[tuple] = [(ca.SX(-self._gravity) if gravity else ca.SX.zeros(3), ca.SX.zeros(3))]
        forces = []
        local = []
        for k, joint in enumerate(self._joints):
            R, p = self._local(joint, q[joint.idx_q])
            local.append((R, p))
            S_lin, S_ang = self._subspace(joint)
            qd, qdd = v[joint.idx_v], a[joint.idx_v]
            vp_lin, vp_ang = vel[joint.parent]
            ap_lin, ap_ang = acc[joint.parent]
            # Inverse action of liMi on the parent's motion, plus the joint's own.
            w = R.T @ vp_ang
            lin = R.T @ (vp_lin - ca.cross(p, vp_ang))
            v_lin, v_ang = lin + S_lin * qd, w + S_ang * qd
            aw = R.T @ ap_ang
            alin = R.T @ (ap_lin - ca.cross(p, ap_ang))
            vj_lin, vj_ang = S_lin * qd, S_ang * qd
            # a_i = X a_parent + S qdd + v_i x (S qd)
            a_lin = alin + S_lin * qdd + ca.cross(v_ang, vj_lin) + ca.cross(v_lin, vj_ang)
            a_ang = aw + S_ang * qdd + ca.cross(v_ang, vj_ang)
            vel.append((v_lin, v_ang))
            acc.append((a_lin, a_ang))
            m, c, Ic = self._inertias[k] if bodies is None else bodies[k]
            f_a, n_a = self._inertia_times(m, c, Ic, a_lin, a_ang)
            f_v, n_v = self._inertia_times(m, c, Ic, v_lin, v_ang)
            # f = I a + v x* (I v)
            f = f_a + ca.cross(v_ang, f_v)
            nn = n_a + ca.cross(v_ang, n_v) + ca.cross(v_lin, f_v)
            forces.append([f, nn])
        tau = [None] * self.nv
        for k in range(n - 1, -1, -1):
            joint = self._joints[k]
            f, nn = forces[k]
            S_lin, S_ang = self._subspace(joint)
            tau[joint.idx_v] = ca.dot(S_lin, f) + ca.dot(S_ang, nn)
            if joint.parent > 0:
                R, p = local[k]
                fp = R @ f
                npar = R @ nn + ca.cross(p, fp)
                forces[joint.parent - 1][0] = forces[joint.parent - 1][0] + fp
                forces[joint.parent - 1][1] = forces[joint.parent - 1][1] + npar
        return ca.vertcat(*tau)

    @staticmethod
    def _inertia_times(m, c, Ic, lin, ang):
        cc = ca.SX(c) if isinstance(c, np.ndarray) else c
        f = m * (lin - ca.cross(cc, ang))
        return f, (ca.SX(Ic) if isinstance(Ic, np.ndarray) else Ic) @ ang + ca.cross(cc, f)
