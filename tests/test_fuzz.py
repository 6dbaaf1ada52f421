"""Property-based fuzzing (hypothesis) of the public API, the file loaders and the command-line parsing.

Bounded examples and no deadline, so the suite stays within its time budget on a loaded machine. The
properties: a bad input raises the package's own error (a ``WalkerError``) and nothing else; a good one
gives finite numbers; the loaders never raise anything but ``DataFileError``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kneewalker.control import ComputedTorque, HybridZeroDynamics, SlidingMode, TorqueQP
from kneewalker.planning import Gait
from kneewalker.study.cli import build_parser
from kneewalker.study.robustness import parse_range
from kneewalker.walker import DataFileError, SimResult, WalkerError
from kneewalker.walker.errors import NonFiniteError

FUZZ = settings(max_examples=80, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                    st.just(1e300), st.just(-1e300))
junk = st.one_of(numbers, st.none(), st.text(max_size=8), st.booleans(), st.lists(numbers, max_size=7))
vectors = st.one_of(st.lists(numbers, min_size=0, max_size=7), junk)
states = st.lists(st.floats(-3.0, 3.0), min_size=4, max_size=4)


def _finite_or_own_error(call):
    try:
        out = call()
    except WalkerError:
        return None
    arrays = out if isinstance(out, tuple | list) else [out]
    for a in arrays:
        values = a.values() if isinstance(a, dict) else [a]
        for x in values:
            assert np.all(np.isfinite(np.asarray(x, dtype=float))), out
    return out


@FUZZ
@given(q=vectors, v=vectors, coords=st.sampled_from(["absolute", "relative", "polar", 3]))
def test_dynamics_and_kinematics_take_anything_and_answer_cleanly(biped, q, v, coords):
    _finite_or_own_error(lambda: biped.dynamics(q, v, coords))
    _finite_or_own_error(lambda: biped.points(q, coords))
    _finite_or_own_error(lambda: biped.forward_dynamics(q, v, [1.0, 2.0, 3.0, 4.0], coords))


@FUZZ
@given(q=states, v=states, x0=junk, swing=st.one_of(st.booleans(), junk))
def test_points_floating_state_and_jacobians_check_their_arguments(biped, q, v, x0, swing):
    ok = isinstance(x0, int | float) and not isinstance(x0, bool) and math.isfinite(x0)
    if ok:
        assert np.isfinite(biped.points(np.array(q) + [0, 0, np.pi, np.pi], x0=x0)["hip"]).all()
    else:
        with pytest.raises(WalkerError):
            biped.points(np.array(q) + [0, 0, np.pi, np.pi], x0=x0)
    qf, _ = biped.floating_state(q, v)
    if isinstance(swing, bool):
        assert biped.foot_point_jacobian(list(qf), swing).shape == (2, 6)
    else:
        with pytest.raises(WalkerError):
            biped.foot_point_jacobian(qf, swing)


@FUZZ
@given(t=junk, q=vectors, v=vectors, kind=st.sampled_from(["ctm", "smc", "qp"]))
def test_controllers_refuse_bad_states_and_never_return_nan(biped, default_gait, t, q, v, kind):
    controller = {"ctm": ComputedTorque, "smc": SlidingMode,
                  "qp": lambda d, g: TorqueQP(d, g, torque_limits=(20.0, np.inf, np.inf, np.inf))}[kind](
        biped.dynamics_model(), default_gait)
    for call in (lambda: controller.reset(t, q, v), lambda: controller.torque(t, q, v)):
        try:
            out = call()
        except (WalkerError, NonFiniteError):
            continue
        if out is not None:
            assert np.isfinite(out).all()


@FUZZ
@given(scale=st.floats(1.0, 1e200))
def test_a_huge_finite_state_is_an_error_not_a_nan_torque(biped, default_gait, scale):
    q, v = default_gait.start_state()
    controller = ComputedTorque(biped.dynamics_model(), default_gait)
    try:
        T = controller.torque(0.1, q, v * scale)
    except NonFiniteError:
        return
    assert np.isfinite(T).all()


def _mutations(draw, data):
    """One random change somewhere in a JSON tree: a value replaced, a key dropped, a list cut."""
    paths = []

    def walk(node, path):
        paths.append(path)
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, (*path, k))
        elif isinstance(node, list) and node:
            walk(node[0], (*path, 0))
            walk(node[-1], (*path, len(node) - 1))

    walk(data, ())
    path = draw(st.sampled_from(paths[1:]))
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    action = draw(st.sampled_from(["replace", "drop", "cut"]))
    if action == "drop" and isinstance(parent, dict):
        parent.pop(path[-1])
    elif action == "cut" and isinstance(parent[path[-1]], list):
        parent[path[-1]] = parent[path[-1]][: draw(st.integers(0, 3))]
    else:
        parent[path[-1]] = draw(junk)
    return data


@FUZZ
@given(data=st.data())
@pytest.mark.parametrize("planned", ["default_gait", "hzd_gait"])
def test_gait_loader_accepts_or_raises_data_file_error(request, planned, data):
    """Gait files mutated anywhere (a gait with virtual constraints: every field of them too)."""
    raw = _mutations(data.draw, json.loads(json.dumps(request.getfixturevalue(planned).to_dict())))
    try:
        gait = Gait.from_dict(raw)
    except DataFileError:
        return
    assert np.isfinite(gait.desired(0.3)).all() and gait.step_time > 0
    vc = gait.virtual_constraints
    if vc is not None:
        y, dy = vc.output(gait.grid_q[0], gait.grid_v[0])
        assert np.isfinite(y).all() and np.isfinite(dy).all() and np.all(np.diff(gait.grid_q @ vc.phase_weights) > 0)


@FUZZ
@given(t=junk, q=vectors, v=vectors)
def test_the_hzd_controller_refuses_bad_states_and_never_returns_nan(biped, hzd_gait, t, q, v):
    controller = HybridZeroDynamics(biped.dynamics_model(), hzd_gait.virtual_constraints)
    try:
        T = controller.torque(t, q, v)
    except (WalkerError, NonFiniteError):
        return
    assert np.isfinite(T).all() and T[0] == 0.0


@pytest.fixture(scope="module")
def one_step(biped, default_gait):
    from kneewalker.study import StudyContext, run_scenario

    return run_scenario(StudyContext(biped, default_gait), "ctm", steps=1).to_dict()


@FUZZ
@given(st.data())
def test_result_loader_accepts_or_raises_data_file_error(one_step, data):
    raw = _mutations(data.draw, json.loads(json.dumps(one_step)))
    try:
        result = SimResult.from_dict(raw)
    except DataFileError:
        return
    assert np.isfinite(result.q).all() and np.isfinite(result.t).all() and len(result.step) == len(result.t)


@FUZZ
@given(blob=st.binary(max_size=400))
def test_files_of_any_bytes_are_refused_cleanly(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("blobs") / "file.json"
    path.write_bytes(blob)
    for load in (Gait.load, SimResult.load):
        with pytest.raises(DataFileError):
            load(path)


@FUZZ
@given(text=st.text(max_size=30))
def test_ranges_parse_or_name_the_option(text):
    try:
        values = parse_range(text, "--ankle-limits")
    except WalkerError as exc:
        assert "--ankle-limits" in str(exc)
        return
    assert values and all(math.isfinite(x) and x > 0 for x in values)


OPTIONS = {
    "simulate": ["--steps", "--ankle-limit", "--mass-scale", "--omega-n"],
    "gait": ["--segments", "--step-time", "--step-length"],
    "view": ["--steps", "--port"],
    "sweep": ["--steps", "--workers"],
    "reproduce": ["--steps", "--long-steps", "--workers"],
}


@FUZZ
@given(command=st.sampled_from(sorted(OPTIONS)), data=st.data(),
       value=st.one_of(st.text(max_size=12), st.integers(-10**30, 10**30).map(str),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr)))
def test_command_line_values_parse_or_fail_in_one_line(command, data, value):
    option = data.draw(st.sampled_from(OPTIONS[command]))
    argv = [command, option, value]
    if command == "simulate":
        argv += ["--controller", "ctm"]
    if command == "sweep":
        argv += ["-o", "out"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 2
            assert len(err.getvalue().strip().splitlines()) == 1, err.getvalue()
            return
    parsed = getattr(args, option.lstrip("-").replace("-", "_"))
    assert isinstance(parsed, int | float) and math.isfinite(parsed) or parsed == float("inf")


URDF_ATTRIBUTES = [("joint", "hip", "origin", "xyz"), ("joint", "knee_a", "axis", "xyz"),
                   ("link", "thigh_b", "inertial/mass", "value"), ("link", "shank_a", "inertial/inertia", "iyy"),
                   ("link", "shank_b", "collision/geometry/cylinder", "radius"),
                   ("link", "shank_a", "collision/origin", "rpy"), ("joint", "knee_b", None, "type"),
                   ("link", "hat", "visual/geometry/sphere", "radius")]


@FUZZ
@given(where=st.sampled_from(URDF_ATTRIBUTES),
       value=st.one_of(st.text(max_size=20), st.lists(numbers, min_size=1, max_size=4).map(
           lambda xs: " ".join(repr(float(x)) for x in xs))))
def test_urdf_attributes_of_any_value_load_or_raise_urdf_error(tmp_path_factory, where, value):
    from conftest import set_attribute, write_mutated_urdf

    from kneewalker.walker import Biped, URDFError

    path = write_mutated_urdf(tmp_path_factory.mktemp("urdf"), "fuzz", set_attribute(*where, value))
    try:
        biped = Biped.from_urdf(path)
    except URDFError as exc:
        assert str(exc).startswith(str(path)) and "\n" not in str(exc)
        return
    assert biped.total_mass > 0 and math.isfinite(biped.foot_radius)


@FUZZ
@given(lines=st.lists(st.one_of(st.text(max_size=40), st.binary(max_size=40).map(lambda b: b.decode("latin-1")),
                                st.just('{"key": "k", "row": {}}')), max_size=5))
def test_sweep_cells_of_any_content_are_read_or_refused_cleanly(tmp_path_factory, biped, default_gait, lines):
    from kneewalker.study.parallel import Payload
    from kneewalker.study.robustness import CELLS_FILE, _read_cells

    folder = tmp_path_factory.mktemp("cells")
    (folder / CELLS_FILE).write_bytes("\n".join(lines).encode("utf-8", "surrogateescape"))
    setup = Payload.of(biped, default_gait).key
    try:
        cells = _read_cells(folder / CELLS_FILE, setup)
    except DataFileError:
        return
    assert all(isinstance(k, str) and isinstance(v, dict) for k, v in cells.items())
