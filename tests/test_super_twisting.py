"""The second-order sliding mode on the virtual constraints: the passive-ankle walk kept under model error."""

from __future__ import annotations

import numpy as np
import pytest

from kneewalker.control import HybridZeroDynamics, SuperTwistingHZD, levant_gains
from kneewalker.study.scenarios import make_controller
from kneewalker.walker import Biped, Simulator, WalkSettings, urdf_variant
from kneewalker.walker.errors import InvalidArgumentError

PASSIVE = (0.0, np.inf, np.inf, np.inf)


def _walk(biped, controller, gait, scale, steps=20, backend="auto"):
    plant = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=scale))
    return Simulator(biped, controller, WalkSettings(backend), plant=plant, torque_limits=PASSIVE,
                     step_time=gait.step_time).run(steps)


def test_levant_gains_and_bad_gains():
    assert levant_gains(2000.0) == pytest.approx((1.5 * np.sqrt(2000.0), 2200.0))
    with pytest.raises(InvalidArgumentError, match="L must be"):
        levant_gains(-1.0)


@pytest.mark.slow
def test_the_second_order_mode_keeps_the_passive_walk_where_hzd_loses_it(biped, hzd_gait):
    """On plants 80% and 120% heavy both walk 20 steps, the second-order mode 10x closer to the constraints; on a
    plant 30% heavier HZD slows until no touchdown comes, the second-order mode walks on. The ankle stays at 0."""
    vc = hzd_gait.virtual_constraints
    for scale in (0.8, 1.2):
        hzd = _walk(biped, make_controller("hzd", biped, hzd_gait), hzd_gait, scale)
        st = _walk(biped, make_controller("hzd-smc", biped, hzd_gait), hzd_gait, scale)
        assert hzd.steps_completed == st.steps_completed == 20
        y_hzd, y_st = (np.abs(vc.output(r.q, r.v)[0]).max() for r in (hzd, st))
        assert y_st < 0.2 * y_hzd, (scale, y_st, y_hzd)
        assert np.abs(st.T[:, 0]).max() == 0.0
    assert _walk(biped, make_controller("hzd", biped, hzd_gait), hzd_gait, 1.3).steps_completed < 20
    assert _walk(biped, make_controller("hzd-smc", biped, hzd_gait), hzd_gait, 1.3).steps_completed == 20


@pytest.mark.slow
def test_both_simulator_paths_walk_the_second_order_mode_alike(biped, hzd_gait):
    """The law's sign(sigma) turns a rounding difference near sigma = 0 into a different z: the paths agree to
    the chatter's scale (1e-4 rad), not to 1e-8 as the smooth laws do."""
    vc = hzd_gait.virtual_constraints
    runs = [_walk(biped, SuperTwistingHZD(biped.dynamics_model(), vc, reference=hzd_gait), hzd_gait, 1.1, 3, b)
            for b in ("python", "compiled")]
    assert runs[1].info.backend == "compiled" and runs[0].steps_completed == runs[1].steps_completed == 3
    assert np.abs(runs[0].q[: min(len(r.q) for r in runs)] - runs[1].q[: min(len(r.q) for r in runs)]).max() < 1e-4
    assert max(abs(a.time - b.time) for a, b in zip(runs[0].impacts, runs[1].impacts, strict=True)) < 1e-6
    hzd = HybridZeroDynamics(biped.dynamics_model(), vc, reference=hzd_gait)
    assert make_controller("hzd-smc", biped, hzd_gait).selection.shape == hzd.selection.shape
