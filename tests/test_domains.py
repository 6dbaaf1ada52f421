"""Contact domains: double support's constrained dynamics, its strike, energy and lift-off, and the domain graph."""

from __future__ import annotations

from typing import ClassVar

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from kneewalker.walker import Biped, InvalidArgumentError
from kneewalker.walker.body import SWING_FOOT_FRAME
from kneewalker.walker.domains import (
    DOMAINS,
    DOUBLE_SUPPORT,
    ROLLING,
    ContactDomain,
    DoubleSupport,
    Guard,
    SlidingSupport,
    domain_class,
    edges,
    mermaid,
)
from kneewalker.walker.friction import FrictionCone
from kneewalker.walker.integrator import PlantIntegrator
from kneewalker.walker.rolling import RollingSymbolic
from kneewalker.walker.symbolic import inertia_vector

#: An inverted V on both feet (relative coordinates, rad; the hip solved so that the swing disc touches the floor).
STANCE_V = (0.25, 0.0, -0.5, 0.0)
G = np.array([0.0, 0.0, -9.81])


def on_both_feet(biped: Biped, q, v=None) -> np.ndarray:
    """A double-support state: the hip of q moved until the swing disc touches the floor, and v (default 0)
    projected on the motions that keep both discs rolling."""
    q = np.array(q, float)
    data = biped.create_data()
    for _ in range(50):
        height = biped.step_kinematics(data, q).swing_height
        if abs(height) < 1e-15:
            break
        slope = biped.foot_point_jacobian(biped.to_floating(q)[0], swing=True)[1] @ biped.embedding
        q[2] -= height / slope[2]
    J = biped.foot_point_jacobian(biped.to_floating(q)[0], swing=True) @ biped.embedding
    null = np.linalg.svd(J)[2][2:].T  # (4, 2): both feet roll
    v = np.zeros(4) if v is None else null @ (null.T @ np.asarray(v, float))
    return np.concatenate((q, v))


def random_double_support(biped: Biped, rng: np.random.Generator) -> np.ndarray:
    q = np.array(STANCE_V) + rng.uniform(-0.15, 0.15, 4)
    return on_both_feet(biped, q, rng.uniform(-1.5, 1.5, 4))


def swing_constraint(biped: Biped, q: np.ndarray) -> np.ndarray:
    """g(q) = (x_c - R phi, z_c - R) of the swing disc from Pinocchio's frame placements (phi = sum q)."""
    centre = biped.points(q, "relative")["swing_foot_centre"]
    return np.array([centre[0] - biped.foot_radius * q.sum(), centre[1] - biped.foot_radius])


def hand_kkt(biped: Biped, x: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Double support solved by hand: the rolling stance's M, h (CRBA, NLE) and the swing constraint's Jacobian and
    drift by finite differences of g; the fifth torque mapped by the swing shank's angular Jacobian; the stance foot's
    force from the whole body's linear momentum. Returns (q'' (4,), forces (4,))."""
    q, v = x[:4], x[4:]
    model, data, E = biped.model, biped.model.createData(), biped.embedding
    qf, vf = biped.to_floating(q, v)
    M = E.T @ pin.crba(model, data, qf) @ E
    M = np.triu(M) + np.triu(M, 1).T
    h = E.T @ pin.nonLinearEffects(model, data, qf, vf)
    eps = 1e-6
    J = np.column_stack([(swing_constraint(biped, q + eps * e) - swing_constraint(biped, q - eps * e)) / (2 * eps)
                         for e in np.eye(4)])
    d = 1e-4
    drift = (swing_constraint(biped, q + d * v) - 2 * swing_constraint(biped, q)
             + swing_constraint(biped, q - d * v)) / d**2
    frame = model.getFrameId(SWING_FOOT_FRAME)
    spin = (pin.computeFrameJacobian(model, data, qf, frame, pin.LOCAL_WORLD_ALIGNED)[4] @ E)
    tau = T[:4] + spin * T[4]
    K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
    solution = np.linalg.solve(K, np.concatenate((tau - h, -drift)))
    a, swing = solution[:4], solution[4:]
    pin.centerOfMass(model, data, qf, vf, E @ a)
    stance = (pin.computeTotalMass(model) * (data.acom[0] - G))[[0, 2]] - swing
    return a, np.concatenate((stance, swing))


def test_swing_frame_is_the_disc_centre(biped):
    frame = biped.model.getFrameId(SWING_FOOT_FRAME)
    q = np.array(STANCE_V)
    data = biped.model.createData()
    pin.framesForwardKinematics(biped.model, data, biped.to_floating(q)[0])
    assert np.allclose(data.oMf[frame].translation[[0, 2]], biped.points(q, "relative")["swing_foot_centre"])


def test_double_support_matches_a_hand_kkt(biped, rng):
    data = biped.create_data()
    for _ in range(6):
        x = random_double_support(biped, rng)
        T = rng.normal(scale=15.0, size=5)
        out = biped.double_support_dynamics(data, *biped.to_floating(x[:4], x[4:]), T)
        a, forces = hand_kkt(biped, x, T)
        assert np.abs(out.acceleration[2:] - a).max() < 1e-5 * (1 + np.abs(a).max())
        assert np.abs(out.contact_force - forces).max() < 1e-5 * (1 + np.abs(forces).max())
        assert np.abs(forces).max() > 10.0  # the forces carry the body: the check is not vacuous


def test_double_support_casadi_matches_pinocchio(biped, rng):
    rolling = RollingSymbolic(biped)
    q, v, T = ca.SX.sym("q", 4), ca.SX.sym("v", 4), ca.SX.sym("T", 5)
    p = ca.SX.sym("p", rolling.n_inertia)
    f = ca.Function("ds", [q, v, T, p], list(rolling.double_support_dynamics(q, v, T, p)))
    data, inertias = biped.create_data(), inertia_vector(biped.model)
    for _ in range(6):
        x = random_double_support(biped, rng)
        torques = rng.normal(scale=15.0, size=5)
        out = biped.double_support_dynamics(data, *biped.to_floating(x[:4], x[4:]), torques)
        a, forces = (np.asarray(z).ravel() for z in f(x[:4], x[4:], torques, inertias))
        assert np.abs(a - out.acceleration[2:]).max() < 1e-9 * (1 + np.abs(a).max())
        assert np.abs(forces - out.contact_force).max() < 1e-9 * (1 + np.abs(forces).max())


@pytest.mark.parametrize("domain", [ROLLING, SlidingSupport(-0.4), DOUBLE_SUPPORT], ids=repr)
def test_each_domain_numpy_and_casadi_rates_agree(biped, rng, domain):
    """One description: a domain's numpy rates (on what it integrates) and its CasADi rates (relative state)."""
    rolling = RollingSymbolic(biped)
    x_sym = ca.SX.sym("x", domain.state_size)
    T_sym = ca.SX.sym("T", domain.torque_size)
    p = ca.SX.sym("p", rolling.n_inertia)
    f = ca.Function("f", [x_sym, T_sym, p], [domain.symbolic_rates(rolling, x_sym, T_sym, p),
                                             domain.symbolic_forces(rolling, x_sym, T_sym, p)])
    data, inertias = biped.create_data(), inertia_vector(biped.model)
    for _ in range(4):
        x = random_double_support(biped, rng)
        if domain.state_size == 11:
            x = np.concatenate((x, (0.01, 0.3, 0.0)))
        T = rng.normal(scale=10.0, size=domain.torque_size)
        rates = domain.lower(biped, domain.rates(biped, data, domain.lift(biped, x), T))
        rates_sym, forces_sym = (np.asarray(z).ravel() for z in f(x, T, inertias))
        assert np.abs(rates_sym - rates).max() < 1e-9 * (1 + np.abs(rates).max())
        forces = domain.forces(biped, data, x, T)
        assert forces.shape == (2 * len(domain.feet),)
        assert np.abs(forces_sym - forces).max() < 1e-9 * (1 + np.abs(forces).max())


def test_double_support_energy_is_the_work_of_the_five_torques(biped, rng):
    """Rolling contacts do no work: kinetic + potential energy changes by the torques' work. With T held, the work
    is exact: (T[:4] + T[4]) . (q_end - q_start), the fifth torque acting on the swing shank's pitch sum(q)."""
    integrator, data = PlantIntegrator(biped), biped.create_data()
    for _ in range(3):
        x0 = random_double_support(biped, rng)
        T = rng.normal(scale=8.0, size=5)
        x = x0
        for _ in range(150):
            x = integrator.step(DOUBLE_SUPPORT, x, T, 1e-3)

        def energy(state):
            return biped.kinetic_energy(state[:4], state[4:], "relative") + biped.potential_energy(state[:4],
                                                                                                  "relative")

        work = float((T[:4] + T[4]) @ (x[:4] - x0[:4]))
        assert abs(work) > 0.05
        assert abs(energy(x) - energy(x0) - work) < 1e-7 * (1 + abs(work))
        height, velocity = DoubleSupport.constraint_residual(biped, data, x)
        assert abs(height) < 1e-9 and np.abs(velocity).max() < 1e-7


def test_strike_into_double_support(biped, rng):
    """The KKT holding both feet: both discs roll after it, it dissipates at least what the single-support strike
    does (a plastic impact under more constraints), and the two impulses are the body's change of momentum."""
    model, data = biped.model, biped.model.createData()
    mass = pin.computeTotalMass(model)
    for _ in range(4):
        q = on_both_feet(biped, np.array(STANCE_V) + rng.uniform(-0.1, 0.1, 4))[:4]
        v = rng.uniform(-1.5, 1.5, 4)
        single = biped.impact(q, v, "relative")
        double = biped.impact(q, v, "relative", into="double")
        after = np.concatenate((double.q, double.v))
        height, velocity = DoubleSupport.constraint_residual(biped, biped.create_data(), after)
        assert abs(height) < 1e-12 and np.abs(velocity).max() < 1e-10
        assert double.energy_lost >= single.energy_lost - 1e-12
        assert single.trailing_impulse is None
        pin.centerOfMass(model, data, *biped.to_floating(q, v))
        v_com_before = data.vcom[0].copy()
        pin.centerOfMass(model, data, *biped.to_floating(double.q, double.v))
        impulse = np.asarray(double.impulse) + np.asarray(double.trailing_impulse)
        assert np.allclose(mass * (data.vcom[0] - v_com_before)[[0, 2]], impulse, atol=1e-9 * (1 + mass))


def test_strike_into_double_support_needs_a_floor_without_friction_limits(biped):
    q = on_both_feet(biped, STANCE_V)[:4]
    with pytest.raises(InvalidArgumentError, match="friction=None"):
        biped.impact(q, np.zeros(4), "relative", friction=FrictionCone(0.5, 0.4), into="double")
    with pytest.raises(InvalidArgumentError, match="into"):
        biped.impact(q, np.zeros(4), "relative", into="triple")


def test_liftoff_is_located_where_the_trailing_normal_force_crosses_zero(biped):
    """At rest on both feet, a torque at the second foot's ankle unloads it: the lift-off guard's root is the time
    its normal force reaches 0, on the same RK4 map (to the root finder's 1e-13 s)."""
    integrator = PlantIntegrator(biped)
    T = np.array([0.0, 0.0, 0.0, 0.0, -20.0])

    def trailing_load(state: np.ndarray) -> float:
        return DOUBLE_SUPPORT.normal_force(integrator.forces(DOUBLE_SUPPORT, state, T), "swing")

    x, dt = on_both_feet(biped, STANCE_V), 1e-3
    assert trailing_load(x) > 100.0
    for _ in range(1000):
        x_next = integrator.step(DOUBLE_SUPPORT, x, T, dt)
        if trailing_load(x_next) <= 0.0:
            break
        x = x_next
    else:
        pytest.fail("the trailing foot never unloaded")
    s, x_off = integrator.locate(DOUBLE_SUPPORT, x, T, dt, trailing_load)
    assert 0.0 < s <= dt
    assert abs(trailing_load(x_off)) < 1e-7
    assert trailing_load(integrator.run(DOUBLE_SUPPORT, x, T, s - 1e-8)) > 0.0
    assert trailing_load(integrator.run(DOUBLE_SUPPORT, x, T, s + 1e-8)) < 0.0
    assert DOUBLE_SUPPORT.normal_force(integrator.forces(DOUBLE_SUPPORT, x_off, T), "stance") > 0.0
    with pytest.raises(InvalidArgumentError, match="no crossing"):
        integrator.locate(DOUBLE_SUPPORT, x_off, T, dt, lambda state: 1.0)


def test_normal_force_names_the_feet(biped):
    assert ROLLING.normal_force(np.array([3.0, 400.0]), "stance") == 400.0
    with pytest.raises(InvalidArgumentError, match="no 'swing' foot"):
        ROLLING.normal_force(np.array([3.0, 400.0]), "swing")


def test_the_graph_connects_registered_domains():
    graph = edges()
    assert {e.source for e in graph} == set(DOMAINS)
    assert all(e.target in DOMAINS or e.target == "failure" for e in graph)
    assert any(e.source == "rolling" and e.target == "double support" and e.guard.reset == "impact" for e in graph)
    assert any(e.source == "double support" and e.target == "rolling" and e.guard.kind == "liftoff" for e in graph)
    chart = mermaid()
    assert chart.startswith("flowchart") and all(f'"{name}"' in chart for name in DOMAINS)
    assert domain_class("double support") is DoubleSupport
    with pytest.raises(InvalidArgumentError, match="registered: rolling, sliding, double support"):
        domain_class("hopping")


class _Hopping(ContactDomain):
    """A toy domain: registering it is all the graph needs."""

    name: ClassVar[str] = "hopping"
    feet: ClassVar[tuple[str, ...]] = ()
    degrees_of_freedom: ClassVar[int] = 6
    guards: ClassVar[tuple[Guard, ...]] = (Guard("touchdown", "stance", "rolling", "impact"),)

    def rates(self, plant, data, y, T):
        raise NotImplementedError

    def forces(self, plant, data, x, T):
        return np.zeros(0)

    def symbolic_rates(self, symbolic, x, T, inertias):
        raise NotImplementedError

    def symbolic_forces(self, symbolic, x, T, inertias):
        return ca.SX.zeros(0)


def test_a_registered_domain_joins_the_graph(monkeypatch):
    monkeypatch.setitem(DOMAINS, _Hopping.name, _Hopping)
    assert any(e.source == "hopping" and e.target == "rolling" for e in edges())
    assert '"hopping"' in mermaid()
    monkeypatch.setattr(_Hopping, "guards", (Guard("touchdown", "stance", "skating", "impact"),))
    with pytest.raises(InvalidArgumentError, match="'skating', which is not registered"):
        edges()
