"""The examples run and do what they claim."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_pendulum_swing_up_with_the_collocation_core():
    ex = _load("pendulum_swingup")
    model = ex.double_pendulum()
    data = model.createData()
    for acrobot in (False, True):
        result = ex.swing_up(model, segments=30, acrobot=acrobot)
        assert result.status == "Solve_Succeeded"
        assert np.allclose(result.q[-1], result.target, atol=1e-8)
        assert np.allclose(result.q[0], [np.pi, 0.0], atol=1e-8)
        B = np.array([[0.0], [1.0]]) if acrobot else np.eye(2)
        for q, v, a, u in zip(result.q, result.v, result.a, result.u, strict=True):
            assert np.abs(pin.rnea(model, data, q, v, a) - B @ u).max() < 1e-6
        assert np.abs(result.u).max() <= 5.0 + 1e-9


def _python_blocks(*pages: str) -> list[str]:
    import re

    root = Path(__file__).resolve().parent.parent
    return [b for page in pages for b in re.findall(r"```python\n(.*?)```", (root / page).read_text(), re.S)]


def test_the_readme_python_example_runs_and_prints_what_it_says(capsys):
    """The README's Python block, run on the installed package; it prints what its comment says."""
    blocks = _python_blocks("README.md")
    assert len(blocks) == 1
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    assert capsys.readouterr().out.splitlines()[-1] == "4 None"
    assert namespace["after"].q.shape == (4,) and namespace["M"].shape == (4, 4)


def test_the_docs_python_examples_run_and_print_what_they_say(capsys):
    """The Python blocks of the getting-started and own-robot pages, run in order on the installed package; the
    printed figures match their comments."""
    blocks = _python_blocks("docs/getting-started.md", "docs/robots.md")
    assert len(blocks) == 5
    namespace: dict = {}
    exec(compile("\n".join(blocks), "docs", "exec"), namespace)
    printed = capsys.readouterr().out.splitlines()
    assert printed[-6] == "20 0.0"  # HZD walks 20 steps with the ankle torque exactly 0
    assert 0.0 < float(printed[-5]) < 1.0  # and its zero dynamics contract
    assert printed[-4] == "[0.6, 0.8, 1.0]"  # the speed family's members walk at the speeds asked
    assert printed[-3] == "0.801"  # the reach at touchdown (tests/test_reach.py checks it with Pinocchio)
    assert printed[-2] == "fragile robust"  # 95 N m never binds a 31 N m ankle; SMC walks on the 110% plant anyway
    assert printed[-1] == "True True True"  # SMC on the z1 arm, 10% heavier: one gain per joint, within 5e-3 rad,
    # its torque rate under 100 N m/s
    assert namespace["result"].steps_completed == 20
