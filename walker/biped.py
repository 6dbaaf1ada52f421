"""The walker model: Pinocchio dynamics of the planar biped on its rolling stance foot.

Coordinates (SI units, sagittal plane x forward, z up, rotations about +y):

* relative (Pinocchio's joint coordinates) ``q_rel = (theta, k_a, h, k_b)``:
  stance-foot rolling angle (absolute stance-shank rotation), stance knee,
  hip and swing knee joint angles. Generalized forces conjugate to them are
  the physical joint torques ``T = (ankle, stance knee, hip, swing knee)``.
* absolute (the paper's q): angle of each link's chain-direction vector
  (foot -> knee -> hip -> knee -> foot) from upward vertical, clockwise
  (positive tilts +z toward +x). Stance links sit near 0, swing links near pi.
  ``q_abs = A q_rel + (0, 0, pi, pi)`` with A lower-triangular ones; the
  generalized force is ``tau = A^-T T = Phi T`` (paper eq. 2).

Rolling: the stance foot is a disc of radius R whose centre is at height R and
at ``x = x0 + R theta``. It is imposed on a floating planar Pinocchio model
(root joints PX, PZ, RY at the stance foot's arc centre) through the constant
embedding Jacobian ``E`` (6 x 4): ``M_r = E' M E``, ``C_r = E' C E``,
``G_r = E' G``.

Positions are in the *step frame*: x from the point where the stance disc
touched the ground at ``theta = 0`` (``x0 = 0`` unless given), z from the ground.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, NamedTuple, get_args

import numpy as np
import pinocchio as pin

from kneewalker.walker import coordinates, validate
from kneewalker.walker.body import (
    STANCE_FOOT_FRAME,
    STANCE_SHANK_JOINT,
    SWING_FOOT_FRAME,
    BodyDescription,
    LoadedWalker,
    load_walker,
)
from kneewalker.walker.coordinates import A_INV, A_MATRIX, OFFSET, PHI
from kneewalker.walker.defaults import DEFAULT_URDF
from kneewalker.walker.errors import InvalidArgumentError, NonFiniteError
from kneewalker.walker.friction import FrictionCone
from kneewalker.walker.humanoid import reduce_humanoid
from kneewalker.walker.impact import (
    ImpactResult,
    KKTImpact,
    relabel_absolute,
    solve_impact,
    solve_impact_in_cone,
    symmetric_from_upper,
)
from kneewalker.walker.model_terms import model_error_terms
from kneewalker.walker.validate import Coordinates

#: Which feet a strike leaves on the ground (see :meth:`Biped.impact`).
Support = Literal["single", "double"]
SUPPORTS: tuple[str, ...] = get_args(Support)


class BipedData:
    """A workspace for a :class:`Biped`'s computations, as Pinocchio's ``model.createData()``.

    Every consumer (a simulator, a controller's dynamics interface, a viewer, a
    thread) makes its own with :meth:`Biped.create_data`, so none of them sees
    another's intermediate results.

    Attributes:
        pin: the Pinocchio ``Data`` of the floating model.
        tau: (6,) scratch generalized force of the floating model.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> data = biped.create_data()  # this caller's own workspace
        >>> q, v = biped.floating_state(np.array([0.1, -0.05, 0.3, -0.4]))  # at rest
        >>> out = biped.stance_dynamics(data, q, v, np.zeros(4))  # no torque
        >>> out.acceleration.shape, bool(0 < out.contact_force[1] < biped.total_mass * biped.gravity)
        ((6,), True)
    """

    def __init__(self, model: pin.Model):
        self.pin: pin.Data = model.createData()
        self.tau = np.zeros(model.nv)


class StanceDynamics(NamedTuple):
    """The rolling stance dynamics at one floating state.

    Attributes:
        acceleration: (6,) floating-model acceleration (x, z in m/s^2; pitch and joints in rad/s^2).
        contact_force: (2,) (tangential, normal) ground reaction at the contact point, N.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> q, v = biped.floating_state(np.array([0.1, -0.05, 0.3, -0.4]))
        >>> acceleration, force = biped.stance_dynamics(biped.create_data(), q, v, np.zeros(4))  # a named pair
        >>> acceleration.shape, force.shape  # floating model (x, z, pitch, 3 joints); (tangential, normal), N
        ((6,), (2,))
    """

    acceleration: np.ndarray
    contact_force: np.ndarray


class DoubleSupportTerms(NamedTuple):
    """The double-support dynamics at one state, in a controller's coordinates (:meth:`Biped.double_support_terms`).

    With both feet rolling, ``M a + bias = B T + J' f`` and ``J a + drift = 0``: the stance foot's constraint is
    already eliminated by the coordinates (as in single support), ``f`` = (F_t, F_n) is the trailing foot's reaction
    (N) and T the five torques (N m; the fifth the trailing foot's ankle). The stance foot's reaction is affine in
    ``z = (a, T, f)``: ``stance_force_matrix @ z + stance_force_offset`` (N).

    Attributes:
        mass: (4, 4) M, kg m^2 (as :meth:`Biped.dynamics`).
        bias: (4,) C v + G, N m.
        actuation: (4, 5) B, the generalized force of the five torques.
        jacobian: (2, 4) J, the trailing foot's constraint (its contact point's velocity is J v, m/s).
        drift: (2,) m/s^2, J' v.
        stance_force_matrix: (2, 11); stance_force_offset: (2,) N.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> terms = Biped.default().dynamics_model().double_support_terms(np.array([0.2, 0.0, -0.4, 0.0]), np.zeros(4))
        >>> terms.mass.shape, terms.actuation.shape, terms.jacobian.shape  # M, B (five torques), J (trailing foot)
        ((4, 4), (4, 5), (2, 4))
    """

    mass: np.ndarray
    bias: np.ndarray
    actuation: np.ndarray
    jacobian: np.ndarray
    drift: np.ndarray
    stance_force_matrix: np.ndarray
    stance_force_offset: np.ndarray


class StepKinematics(NamedTuple):
    """What ends or breaks a step, from one forward-kinematics pass (m, step frame).

    Attributes:
        swing_height: height of the swing foot's lowest point above the ground.
        swing_ahead: horizontal distance of the swing-foot centre ahead of the stance-foot centre.
        hip_height: height of the hip above the ground.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> kinematics = biped.step_kinematics(biped.create_data(), np.zeros(4))  # legs together, straight
        >>> k = kinematics
        >>> abs(round(k.swing_height, 9)), abs(round(k.swing_ahead, 9)), bool(k.hip_height > 0.8)  # m
        (0.0, 0.0, True)
    """

    swing_height: float
    swing_ahead: float
    hip_height: float


@dataclass(frozen=True)
class ContactForce:
    """Ground reaction on the stance foot at its contact point, N.

    Attributes:
        tangential: along +x (forward).
        normal: along +z (up); negative means the ground would have to pull.

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> biped = Biped.default()
        >>> force = biped.contact_force(np.array([0.1, -0.05, 3.3, 2.9]), np.zeros(4), np.zeros(4))  # absolute, at rest
        >>> bool(force.normal > 0.0), round(force.friction_ratio, 3) == round(abs(force.tangential) / force.normal, 3)
        (True, True)
    """

    tangential: float
    normal: float

    @property
    def friction_ratio(self) -> float:
        """|tangential| / normal: the friction coefficient needed (inf if normal <= 0)."""
        return abs(self.tangential) / self.normal if self.normal > 0.0 else float("inf")


class Biped:
    """A planar biped with knees and rolling feet, backed by Pinocchio.

    Build one with :meth:`from_urdf` or :meth:`default`. A Biped is an
    immutable description (``body``, ``model``) plus, for its convenience
    methods, one private workspace: it is not safe to share one Biped between
    threads; use :meth:`copy` per thread or process. The hot-path methods
    (:meth:`stance_dynamics`, :meth:`step_kinematics`) take the caller's own
    :class:`BipedData` from :meth:`create_data`.

    Example:
        >>> biped = Biped.default()  # the shipped average adult, kneewalker/urdf/kneewalker.urdf
        >>> round(biped.total_mass, 2), round(biped.body.leg_length, 3)  # kg, m
        (75.0, 0.928)
        >>> biped.dynamics_model().nv  # the four relative joint coordinates of single support
        4
    """

    def __init__(self, loaded: LoadedWalker, package_dirs: tuple[str, ...] = ()):
        """Wrap an already loaded and validated walker (use :meth:`from_urdf`)."""
        self._loaded = loaded
        self.body: BodyDescription = loaded.body
        self.package_dirs = package_dirs
        #: Floating planar Pinocchio model (nq = nv = 6).
        self.model: pin.Model = loaded.floating_model
        self._work = self.create_data()  # the convenience methods' own workspace
        #: The URDF's own fixed-base model (root: stance shank frame).
        self.fixed_model: pin.Model = loaded.fixed_model
        self.foot_radius: float = loaded.body.foot_radius
        self.total_mass: float = loaded.body.total_mass
        R = self.foot_radius
        E = np.zeros((6, 4))
        E[0, 0] = R
        E[2, 0] = 1.0
        E[3:, 1:] = np.eye(3)
        #: Embedding Jacobian d q_float / d q_rel (constant).
        self.embedding = E
        # q_float = P q + c and v_float = P v, for q in either coordinate set.
        self._P = {"relative": E, "absolute": E @ A_INV}
        self._PT = {k: P.T.copy() for k, P in self._P.items()}
        base = np.array([0.0, R, 0.0, 0.0, 0.0, 0.0])
        self._c = {"relative": base, "absolute": base - self._P["absolute"] @ OFFSET}
        self._swing_frame = self.model.getFrameId(SWING_FOOT_FRAME)
        self._stance_frame = self.model.getFrameId(STANCE_FOOT_FRAME)
        # Disc-centre rolling constraint on the floating model (x_c - R theta, z_c): constant.
        self._rolling_jacobian = np.array([[1.0, 0.0, -R, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]])
        self._zeros2 = np.zeros(2)
        self._zeros6 = np.zeros(6)
        # The five torques of double support on the floating model: the joints', and the swing foot's ankle torque,
        # which enters every joint coordinate (the swing shank's pitch is their sum).
        self._double_support_actuation = np.zeros((6, 5))
        self._double_support_actuation[2:, :4] = np.eye(4)
        self._double_support_actuation[2:, 4] = 1.0
        J_st = self._rolling_jacobian
        self._stance_force_rows = np.linalg.solve(J_st @ J_st.T, J_st)  # (J J')^-1 J: the stance reaction
        #: Sliding embedding d q_float / d (s, q_rel) (6 x 5): the slip s moves the disc centre along x.
        self.sliding_embedding = np.hstack((np.eye(6)[:, :1], E))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(cls, path: str | Path, *, package_dirs: list[str] | tuple[str, ...] | None = None) -> Biped:
        """Load a walker from a URDF file.

        Args:
            path: URDF file (see :mod:`kneewalker.walker.body` for what it must describe).
            package_dirs: folders searched for ``package://`` meshes (viewer only).

        Raises:
            URDFError: if the file is missing, malformed or not a valid walker.
        """
        dirs = tuple(str(d) for d in (package_dirs or ()))
        return cls(load_walker(path, dirs), dirs)

    @classmethod
    def default(cls) -> Biped:
        """The shipped average-adult walker (``urdf/kneewalker.urdf``)."""
        return cls.from_urdf(DEFAULT_URDF)

    @classmethod
    def from_humanoid(cls, urdf: str | Path, *, output: str | Path | None = None,
                      joints: tuple[str, str, str] | None = None, foot_radius: float | None = None) -> Biped:
        """The planar walker of a 3-D humanoid's or human's URDF (:func:`kneewalker.walker.humanoid.reduce_humanoid`:
        its thigh, shank with foot and HAT, the foot's radius; its hip, knee and ankle effort limits are that
        function's ``torque_limits``).

        Args:
            urdf: the humanoid (example-robot-data's ``talos``, ``g1``, ``human``, ...).
            output: where the walker URDF is written (default: a file named after the humanoid in the temporary
                folder's ``kneewalker-reduced``).
            joints, foot_radius: as :func:`~kneewalker.walker.humanoid.reduce_humanoid`.

        Raises:
            URDFError: a model without two recognisable legs (one line naming what is missing).
        """
        reduced = reduce_humanoid(urdf, joints=joints, foot_radius=foot_radius)
        if output is None:
            folder = Path(tempfile.gettempdir()) / "kneewalker-reduced"
            folder.mkdir(parents=True, exist_ok=True)
            output = folder / f"{Path(urdf).stem}-walker.urdf"
        return cls.from_urdf(reduced.write_urdf(output))

    def create_data(self) -> BipedData:
        """A fresh workspace for this walker's computations (see :class:`BipedData`)."""
        return BipedData(self.model)

    def copy(self) -> Biped:
        """A Biped sharing the description but with its own workspace."""
        return Biped(self._loaded, self.package_dirs)

    @property
    def gravity(self) -> float:
        """m/s^2, the magnitude of the Pinocchio model's gravity (acting along -z)."""
        return float(np.linalg.norm(self.model.gravity.linear))

    @property
    def urdf_path(self) -> Path:
        """The URDF this walker was loaded from."""
        return self.body.path

    # ------------------------------------------------------------------ coordinates
    def to_absolute(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Relative (joint) coordinates -> absolute link angles (rad, rad/s)."""
        return coordinates.to_absolute(validate.vector("q", q, 4), validate.vector("v", v, 4))

    def to_relative(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Absolute link angles -> relative (joint) coordinates (rad, rad/s)."""
        return coordinates.to_relative(validate.vector("q", q, 4), validate.vector("v", v, 4))

    def _rel(self, q: np.ndarray, coords: Coordinates) -> np.ndarray:
        q = validate.vector("q", q, 4)
        return A_INV @ (q - OFFSET) if validate.coords(coords) == "absolute" else q

    def _rel_v(self, v: np.ndarray, coords: Coordinates) -> np.ndarray:
        v = validate.vector("v", v, 4)
        return A_INV @ v if coords == "absolute" else v

    def floating_state(self, q_rel: np.ndarray, v_rel: np.ndarray | None = None, x0: float = 0.0
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Floating-model configuration and velocity (6,) of a rolling stance state.

        Args:
            q_rel, v_rel: relative coordinates (rad, rad/s); v_rel may be None (zeros).
            x0: m, step-frame x of the stance disc's ground contact at theta = 0.
        """
        q_rel = validate.vector("q_rel", q_rel, 4)
        v_rel = None if v_rel is None else validate.vector("v_rel", v_rel, 4)
        qf, vf = self.to_floating(q_rel, v_rel)
        qf[0] += validate.finite("x0", x0)
        return qf, vf

    def to_floating(self, q_rel: np.ndarray, v_rel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`floating_state` at x0 = 0 without argument checks (hot path: (4,) float arrays)."""
        qf = self.embedding @ q_rel + self._c["relative"]  # (R theta, R, theta, joints)
        vf = self.embedding @ v_rel if v_rel is not None else np.zeros(6)
        return qf, vf

    # ------------------------------------------------------------------ dynamics
    def dynamics(self, q: np.ndarray, v: np.ndarray, coords: Coordinates = "absolute"
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mass matrix, Coriolis matrix and gravity vector on the rolling stance foot.

        ``M qdd + C qd + G`` equals the generalized force: ``Phi T`` in absolute
        coordinates, ``T`` in relative ones (T: ankle, stance knee, hip, swing
        knee torques in N m). Units: M in kg m^2, C in kg m^2/s, G in N m.
        """
        validate.coords(coords)
        return _finite("dynamics", self._dynamics(self._work, validate.vector("q", q, 4), validate.vector("v", v, 4),
                                                  coords))

    def _dynamics(self, data: BipedData, q: np.ndarray, v: np.ndarray, coords: Coordinates
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, G) in ``coords`` without argument checks (hot path)."""
        P, PT = self._P[coords], self._PT[coords]
        qf = P @ q + self._c[coords]
        vf = P @ v
        model, d = self.model, data.pin
        M = pin.crba(model, d, qf)
        C = pin.computeCoriolisMatrix(model, d, qf, vf)
        G = pin.computeGeneralizedGravity(model, d, qf)
        return PT @ M @ P, PT @ C @ P, PT @ G

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, T: np.ndarray, coords: Coordinates = "absolute"
                         ) -> np.ndarray:
        """Accelerations (rad/s^2, in ``coords``) from physical joint torques T (N m)."""
        a = self._stance(q, v, T, coords).acceleration[2:6]
        return _finite("forward_dynamics", A_MATRIX @ a if coords == "absolute" else a)

    def _stance(self, q: np.ndarray, v: np.ndarray, T: np.ndarray, coords: Coordinates) -> StanceDynamics:
        """Checked arguments in ``coords`` -> :meth:`stance_dynamics` on the private workspace."""
        validate.coords(coords)
        qf, vf = self.to_floating(self._rel(q, coords), self._rel_v(v, coords))
        return self.stance_dynamics(self._work, qf, vf, validate.vector("T", T, 4))

    def stance_dynamics(self, data: BipedData, q_float: np.ndarray, v_float: np.ndarray, T: np.ndarray
                        ) -> StanceDynamics:
        """Accelerations and contact force of the floating model rolling on its stance foot under torques T.

        The hot path of the simulator: no argument checks. (q_float, v_float)
        must satisfy the rolling constraint (see :meth:`floating_state`); T are
        the physical joint torques (N m). The constraint holds the disc centre
        (``z_c'' = 0``, ``x_c'' = R theta''``), so the rolling drift of the
        material contact point is accounted for.

        Args:
            data: the caller's workspace (:meth:`create_data`).
        """
        a = self.stance_acceleration(data, q_float, v_float, T)
        return StanceDynamics(a, data.pin.lambda_c.copy())

    def stance_acceleration(self, data: BipedData, q_float: np.ndarray, v_float: np.ndarray, T: np.ndarray
                            ) -> np.ndarray:
        """The acceleration (6,) of :meth:`stance_dynamics` alone (a fresh array; hot path, no checks)."""
        tau = data.tau
        tau[2:] = T
        return pin.forwardDynamics(self.model, data.pin, q_float, v_float, tau, self._rolling_jacobian, self._zeros2)

    def swing_rolling_constraint(self, data: BipedData, q_float: np.ndarray, v_float: np.ndarray
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """The swing foot rolling on the ground as a constraint on the floating model (hot path, no checks).

        The swing disc's centre holds its height and rolls: ``g = (x_c - R phi, z_c - R)`` is constant, phi the
        swing shank's pitch (rad). Its Jacobian (2 x 6) is also the velocity of the disc's lowest material point
        (x, z); its drift ``J' v`` (2,) is the centre's acceleration at zero joint acceleration (m/s^2), not the
        material point's (which accelerates at R w^2 toward the centre, see :meth:`stance_dynamics`).

        Returns:
            (J (2, 6), drift (2,)).
        """
        model, d, frame, R = self.model, data.pin, self._swing_frame, self.foot_radius
        pin.forwardKinematics(model, d, q_float, v_float, self._zeros6)
        drift = pin.getFrameClassicalAcceleration(model, d, frame, pin.LOCAL_WORLD_ALIGNED)
        J = pin.computeFrameJacobian(model, d, q_float, frame, pin.LOCAL_WORLD_ALIGNED)
        jacobian = np.vstack((J[0] - R * J[4], J[2]))
        return jacobian, np.array((drift.linear[0] - R * drift.angular[1], drift.linear[2]))

    def double_support_dynamics(self, data: BipedData, q_float: np.ndarray, v_float: np.ndarray, T: np.ndarray
                                ) -> StanceDynamics:
        """Both feet rolling: accelerations and both contact forces under five torques (hot path, no checks).

        The chain is closed through the ground: the stance disc rolls as in :meth:`stance_dynamics` and the swing
        disc as in :meth:`swing_rolling_constraint`, four constraint rows on the floating model in one KKT solve
        (Pinocchio's ``forwardDynamics``), 2 degrees of freedom left.

        Args:
            data: the caller's workspace (:meth:`create_data`).
            q_float, v_float: a floating state with both feet on the ground (velocity consistent with both).
            T: (5,) N m: ankle, stance knee, hip, swing knee, and the swing foot's ankle torque (the ground's on the
                swing shank, about +y: the push-off of a trailing foot), which enters every relative coordinate
                (the swing shank's pitch is their sum).

        Returns:
            acceleration (6,) and ``contact_force`` (4,): (F_t, F_n) at the stance foot, then at the swing foot, N.
        """
        J_swing, drift = self.swing_rolling_constraint(data, q_float, v_float)
        J = np.vstack((self._rolling_jacobian, J_swing))
        gamma = np.concatenate((self._zeros2, drift))
        tau = data.tau
        tau[2:] = T[:4] + T[4]
        a = pin.forwardDynamics(self.model, data.pin, q_float, v_float, tau, J, gamma)
        return StanceDynamics(a, data.pin.lambda_c.copy())

    def double_support_terms(self, data: BipedData, q: np.ndarray, v: np.ndarray, coords: Coordinates
                             ) -> DoubleSupportTerms:
        """The double-support dynamics at (q, v) in ``coords`` for a controller (:class:`DoubleSupportTerms`; hot
        path, no checks).

        The same physics as :meth:`double_support_dynamics` (CRBA, nonlinear effects, the swing disc's rolling
        constraint), left unsolved so that a controller can choose the torques: projected on the stance foot's
        rolling (the coordinates' embedding), the trailing foot's constraint and its reaction kept.
        """
        P, PT = self._P[coords], self._PT[coords]
        qf, vf = P @ q + self._c[coords], P @ v
        model, d = self.model, data.pin
        M = pin.crba(model, d, qf)
        M = symmetric_from_upper(M)
        h = pin.nonLinearEffects(model, d, qf, vf)
        J_swing, drift = self.swing_rolling_constraint(data, qf, vf)
        S = self._double_support_actuation
        W = self._stance_force_rows
        return DoubleSupportTerms(PT @ M @ P, PT @ h, PT @ S, J_swing @ P, drift,
                                  W @ np.hstack((M @ P, -S, -J_swing.T)), W @ h)

    def sliding_dynamics(self, data: BipedData, q_rel: np.ndarray, v_rel: np.ndarray, slip_rate: float,
                         T: np.ndarray, sigma: float) -> tuple[np.ndarray, float, np.ndarray]:
        """The stance dynamics while the foot slides: only the contact height is held (hot path, no checks).

        The disc centre sits at ``x = R theta + s`` (s the slip, m), height R. The ground pushes at the contact
        point with ``(F_t, F_n) = (sigma F_n, F_n)``; with the rows of Pinocchio's CRBA mass matrix and its
        nonlinear effects h, ``M E_s a_s + h = (0, 0, T) + (J_z + sigma J_x)' F_n`` (6 equations) gives the
        accelerations ``a_s = (s'', q_rel'')`` and F_n at once.

        Args:
            q_rel, v_rel: relative coordinates (rad, rad/s); slip_rate: s', m/s.
            T: joint torques (N m); sigma: the signed kinetic coefficient (see :class:`FrictionCone`).

        Returns:
            (q_rel'' (4,) rad/s^2, s'' m/s^2, contact force (F_t, F_n) N).
        """
        qf = self.embedding @ q_rel + self._c["relative"]
        vf = self.embedding @ v_rel
        vf[0] += slip_rate
        model, d = self.model, data.pin
        M = pin.crba(model, d, qf)
        M = symmetric_from_upper(M)
        h = pin.nle(model, d, qf, vf)
        R = self.foot_radius
        system = np.empty((6, 6))
        system[:, :5] = M @ self.sliding_embedding
        system[:, 5] = (-sigma, -1.0, R * sigma, 0.0, 0.0, 0.0)  # -(J_z + sigma J_x)'
        rhs = -h
        rhs[2:] += T
        solution = np.linalg.solve(system, rhs)
        normal = float(solution[5])
        return solution[1:5], float(solution[0]), np.array([sigma * normal, normal])

    def _inverse_dynamics(self, data: BipedData, q: np.ndarray, v: np.ndarray, a: np.ndarray, coords: Coordinates
                          ) -> np.ndarray:
        """Generalized force M a + C v + G in ``coords`` by one RNEA (hot path, no checks)."""
        P, PT = self._P[coords], self._PT[coords]
        return PT @ pin.rnea(self.model, data.pin, P @ q + self._c[coords], P @ v, P @ a)

    def contact_force(self, q: np.ndarray, v: np.ndarray, T: np.ndarray, coords: Coordinates = "absolute"
                      ) -> ContactForce:
        """Ground reaction on the stance foot during stance (N), from the constrained dynamics."""
        lam = _finite("contact_force", self._stance(q, v, T, coords).contact_force)
        return ContactForce(float(lam[0]), float(lam[1]))

    # ------------------------------------------------------------------ kinematics
    def points(self, q: np.ndarray, coords: Coordinates = "absolute", x0: float = 0.0) -> dict[str, np.ndarray]:
        """Positions (x, z) in m, step frame, of the walker's landmarks.

        Keys: ``stance_contact``, ``stance_foot_centre``, ``stance_knee``,
        ``hip``, ``swing_knee``, ``swing_foot_centre``, ``swing_foot_lowest``.
        """
        qr = self._rel(q, coords)
        qf, _ = self.floating_state(qr, None, x0)
        model, data = self.model, self._work.pin
        pin.forwardKinematics(model, data, qf)
        pin.updateFramePlacement(model, data, self._swing_frame)
        j = STANCE_SHANK_JOINT
        xz = [0, 2]
        centre = data.oMi[j].translation[xz]
        swing = data.oMf[self._swing_frame].translation[xz]
        R = self.foot_radius
        _finite("points", data.oMi[j + 3].translation, swing)
        return {
            "stance_contact": centre - np.array([0.0, R]),
            "stance_foot_centre": centre.copy(),
            "stance_knee": data.oMi[j + 1].translation[xz].copy(),
            "hip": data.oMi[j + 2].translation[xz].copy(),
            "swing_knee": data.oMi[j + 3].translation[xz].copy(),
            "swing_foot_centre": swing.copy(),
            "swing_foot_lowest": swing - np.array([0.0, R]),
        }

    def swing_foot_height(self, q: np.ndarray, coords: Coordinates = "absolute") -> float:
        """Height (m) of the swing foot's lowest point above the ground."""
        return self.step_kinematics(self._work, self._rel(q, coords)).swing_height

    def step_kinematics(self, data: BipedData, q_rel: np.ndarray) -> StepKinematics:
        """Swing-foot height and lead, hip height (m): what the simulator checks every control period.

        One forward-kinematics pass, no argument checks (hot path).

        Args:
            data: the caller's workspace (:meth:`create_data`).
            q_rel: relative coordinates (rad).
        """
        qf, _ = self.to_floating(q_rel)
        model, d = self.model, data.pin
        pin.forwardKinematics(model, d, qf)
        swing = pin.updateFramePlacement(model, d, self._swing_frame).translation
        hip_z = d.oMi[STANCE_SHANK_JOINT + 2].translation[2]
        return StepKinematics(float(swing[2] - self.foot_radius), float(swing[0] - qf[0]), float(hip_z))

    def swing_foot_velocity(self, q: np.ndarray, v: np.ndarray, coords: Coordinates = "absolute") -> np.ndarray:
        """Velocity (x, z) in m/s of the swing foot's material point at its lowest position."""
        qf, vf = self.floating_state(self._rel(q, coords), self._rel_v(v, coords))
        return self.foot_point_jacobian(qf, swing=True) @ vf

    def foot_distance(self, q: np.ndarray, coords: Coordinates = "absolute") -> float:
        """Horizontal distance (m) from the stance foot centre to the swing foot centre (+ = swing ahead)."""
        p = self.points(q, coords)
        return float(p["swing_foot_centre"][0] - p["stance_foot_centre"][0])

    def knee_flexion(self, q: np.ndarray, coords: Coordinates = "absolute") -> tuple[float, float]:
        """(stance, swing) knee flexion in rad: 0 straight, > 0 flexed the human way, < 0 hyperextended."""
        qr = self._rel(q, coords)
        return float(-qr[1]), float(qr[3])

    def foot_point_jacobian(self, q_float: np.ndarray, swing: bool) -> np.ndarray:
        """Jacobian (2 x 6) of the x, z velocity of a foot's material point at its lowest position.

        Args:
            q_float: floating configuration (6,).
            swing: True for the swing foot, False for the stance foot.
        """
        q_float = validate.vector("q_float", q_float, 6)
        if not isinstance(swing, bool | np.bool_):
            raise InvalidArgumentError(f"swing must be True or False, got {swing!r}")
        return self._foot_jacobian(q_float, self._swing_frame if swing else self._stance_frame)

    def _foot_jacobian(self, q_float: np.ndarray, frame: int) -> np.ndarray:
        """:meth:`foot_point_jacobian` of a foot's frame, without argument checks."""
        J = pin.computeFrameJacobian(self.model, self._work.pin, q_float, frame, pin.LOCAL_WORLD_ALIGNED)
        # v_point = v_centre + w x (0, 0, -R): x gains -R w_y.
        return np.vstack([J[0] - self.foot_radius * J[4], J[2]])

    # ------------------------------------------------------------------ energy
    def kinetic_energy(self, q: np.ndarray, v: np.ndarray, coords: Coordinates = "absolute") -> float:
        """Kinetic energy (J) of the rolling walker."""
        qf, vf = self.floating_state(self._rel(q, coords), self._rel_v(v, coords))
        return float(pin.computeKineticEnergy(self.model, self._work.pin, qf, vf))

    def potential_energy(self, q: np.ndarray, coords: Coordinates = "absolute") -> float:
        """Gravitational potential energy (J), datum at the ground (z = 0)."""
        qf, _ = self.floating_state(self._rel(q, coords))
        return float(pin.computePotentialEnergy(self.model, self._work.pin, qf))

    def lagrangian(self, q: np.ndarray, v: np.ndarray, coords: Coordinates = "absolute") -> float:
        """Lagrangian L = kinetic - potential energy (J)."""
        return self.kinetic_energy(q, v, coords) - self.potential_energy(q, coords)

    # ------------------------------------------------------------------ impact
    def impact(self, q: np.ndarray, v: np.ndarray, coords: Coordinates = "absolute", *,
               friction: FrictionCone | None = None, slip_rate: float = 0.0, into: Support = "single"
               ) -> ImpactResult:
        """Swing-foot strike (paper eq. 4) followed by the relabeling (eq. 5).

        Args:
            friction: the floor's cone: the strike sticks if its impulse fits, else the new stance foot slides
                through it (:func:`kneewalker.walker.impact.solve_impact_in_cone`); None: it always sticks.
            slip_rate: m/s, the stance foot's slip rate before the strike (0 while it rolls).
            into: "single": the old stance foot leaves the ground with no impulse (the paper's strike);
                "double": the KKT holds both feet, the walk goes on in double support (the old stance foot,
                now the trailing one, keeps rolling; its impulse is ``trailing_impulse``, consistent while its
                normal part is >= 0). Double support is modelled on a floor without friction limits only.

        Returns the post-impact relabeled state in ``coords``, the impulse,
        the kinetic energy lost and the old stance foot's lift-off velocity; after a sliding strike, the new
        stance foot's slip rate.
        """
        validate.coords(coords)
        validate.choice("into", into, SUPPORTS)
        if into == "double" and (friction is not None or slip_rate != 0.0):
            raise InvalidArgumentError("an impact into double support holds both feet: it needs a floor without "
                                       "friction limits (friction=None) and a rolling stance foot (slip_rate=0)")
        q_rel, v_rel = self._rel(q, coords), self._rel_v(v, coords)
        qf, vf = self.to_floating(q_rel, v_rel)
        vf[0] += validate.finite("slip_rate", slip_rate)
        J_swing = self._foot_jacobian(qf, self._swing_frame)
        J_stance = self._foot_jacobian(qf, self._stance_frame)
        trailing = None
        if into == "double":
            both = np.vstack((J_swing, J_stance))
            kkt = solve_impact(self.model, self._work.pin, qf, vf, both)
            trailing = (float(kkt.impulse[2]), float(kkt.impulse[3]))
            kkt = KKTImpact(kkt.v_after, kkt.impulse[:2].copy(), kkt.energy_lost)
        elif friction is None:
            kkt = solve_impact(self.model, self._work.pin, qf, vf, J_swing)
        else:
            kkt = solve_impact_in_cone(self.model, self._work.pin, qf, vf, J_swing, friction.static, friction.kinetic)
        slip_after = float(J_swing[0] @ kkt.v_after) if kkt.sliding else 0.0
        liftoff = J_stance @ kkt.v_after
        # Absolute link angular rates are cumulative sums of the pitch and joint rates.
        q_new, v_new = relabel_absolute(*coordinates.to_absolute(q_rel, kkt.v_after[2:6]))
        model, d = self.model, self._work.pin
        pin.forwardKinematics(model, d, qf)  # the swing disc's centre, as points() finds it
        swing_centre_x = pin.updateFramePlacement(model, d, self._swing_frame).translation[0]
        x_shift = float(swing_centre_x - self.foot_radius * q_new[0])
        if coords == "relative":
            q_new, v_new = coordinates.to_relative(q_new, v_new)
        _finite("impact", q_new, v_new, kkt.impulse, liftoff, np.array((x_shift,)))
        return ImpactResult(q_new, v_new, kkt.impulse, kkt.energy_lost, liftoff, x_shift, kkt.sliding, slip_after,
                            trailing)

    def relabel(self, q: np.ndarray, v: np.ndarray, coords: Coordinates = "absolute") -> tuple[np.ndarray, np.ndarray]:
        """Swap the legs' roles (paper eq. 5); angles kept on the reference branch."""
        validate.coords(coords)
        q = validate.vector("q", q, 4)
        v = validate.vector("v", v, 4)
        if coords == "absolute":
            return relabel_absolute(q, v)
        return coordinates.to_relative(*relabel_absolute(*coordinates.to_absolute(q, v)))

    # ------------------------------------------------------------------ interfaces
    def dynamics_model(self, coords: Coordinates = "absolute") -> BipedDynamics:
        """The walker as a controller's dynamics interface (M, C, G and the torque map)."""
        return BipedDynamics(self, validate.coords(coords))


def _finite(what: str, *values):
    """``values`` (one, or all as a tuple) if every number is finite; NonFiniteError otherwise."""
    for value in values:
        parts = value if isinstance(value, tuple) else (value,)
        if not all(validate.all_finite(x) for x in parts):
            raise NonFiniteError(f"Biped.{what}: finite arguments gave non-finite results (a state far outside "
                                 "any walk: check the magnitudes of the angles and rates)")
    return values[0] if len(values) == 1 else values


class BipedDynamics:
    """Dynamics interface of a walker for the controllers.

    ``terms(q, v) -> (M, C, G)`` in the chosen coordinates, the same
    ``inverse_dynamics(q, v, a) = M a + C v + G`` by one RNEA, and the constant
    ``actuation`` matrix B with generalized force = B T (Phi for absolute
    coordinates, identity for relative).

    Example:
        >>> import numpy as np
        >>> from kneewalker.walker import Biped
        >>> dynamics = Biped.default().dynamics_model("absolute")
        >>> M, C, G = dynamics.terms(np.zeros(4), np.zeros(4))  # kg m^2, N m s, N m
        >>> M.shape, bool(np.allclose(M, M.T)), bool(np.all(np.linalg.eigvalsh(M) > 0))
        ((4, 4), True, True)
    """

    def __init__(self, biped: Biped, coords: Coordinates):
        self.biped = biped
        self.coords = coords
        self.nv = 4
        self.actuation = PHI.copy() if coords == "absolute" else np.eye(4)
        self._data = biped.create_data()  # this interface's own workspace

    def terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, G) at state (q, v) in this interface's coordinates (no argument checks)."""
        return self.biped._dynamics(self._data, q, v, self.coords)

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """M a + C v + G (generalized force) by one RNEA, in this interface's coordinates."""
        return self.biped._inverse_dynamics(self._data, q, v, a, self.coords)

    def double_support_terms(self, q: np.ndarray, v: np.ndarray) -> DoubleSupportTerms:
        """The walker's dynamics with both feet rolling at (q, v), in this interface's coordinates (no argument
        checks; :meth:`Biped.double_support_terms`)."""
        return self.biped.double_support_terms(self._data, q, v, self.coords)

    def model_error_terms(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``|M a| + |C v| + |G|`` and ``1 / (M^-1)_ii`` at each of the (n, 4) states, in this interface's
        coordinates: the sliding mode's gain rule along a reference, in one compiled call per 64 states
        (:func:`kneewalker.walker.model_terms.model_error_terms`)."""
        return model_error_terms(self.biped, self.coords, q, v, a)
