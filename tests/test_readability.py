"""Names that say what they hold, and functions a reader can take in at once (issue 25, items 5 and 7)."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
#: the longest a function may be, from its ``def`` to its last line; constructors aside
MAX_LINES = 80


def _long_functions() -> dict[tuple[str, str], int]:
    found = {}
    for package in ("sb3_robust", "gym_quad_adv"):
        for path in sorted((REPO / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name != "__init__":
                    lines = node.end_lineno - node.lineno + 1
                    if lines > MAX_LINES:
                        found[(str(path.relative_to(REPO)), node.name)] = lines
    return found


def test_no_function_is_longer_than_80_lines_constructors_aside() -> None:
    found = _long_functions()
    assert not found, f"split these functions to at most {MAX_LINES} lines: {found}"


def test_the_replayed_sequence_no_longer_shadows_collections_abc_sequence() -> None:
    from gym_quad_adv import disturbances

    assert "Sequence" not in vars(disturbances) and "Sequence" not in disturbances.__all__
    model = disturbances.ReplayedSequence(np.array([[0.1, 0.0, -0.1], [0.2, 0.2, 0.2]]))
    model.reset(np.random.default_rng(0))
    draws = [model.sample(np.random.default_rng(0)) for _ in range(3)]
    np.testing.assert_array_equal(draws, [[0.1, 0.0, -0.1], [0.2, 0.2, 0.2], [0.0, 0.0, 0.0]])  # zero after
    assert model.bound == pytest.approx(0.2)  # the largest |value| when no bound is given
    with pytest.raises(ImportError):  # every module of the package imports the new name
        from gym_quad_adv.disturbances import Sequence  # noqa: F401


def test_one_module_named_benchmark_the_evaluation_s() -> None:
    assert callable(importlib.import_module("gym_quad_adv.speed").main)  # the env's speed: make bench
    assert callable(importlib.import_module("sb3_robust.benchmark").main)  # the paper's experiment
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("gym_quad_adv.benchmark")
    assert "gym_quad_adv.speed" in (REPO / "Makefile").read_text()


def test_plots_run_rl_zoo3_s_script_with_explicit_arguments_and_leave_sys_argv_alone(capfd) -> None:
    import sys

    from sb3_robust import plots

    before = list(sys.argv)
    assert plots.script_command("plot_train", ["-a", "td3"]) == [
        sys.executable, "-m", "rl_zoo3.plots.plot_train", "-a", "td3",
    ]  # fmt: skip
    # rl-zoo3's own parser answers: -e and -f are required by plot_train
    assert plots.main(["plot_train", "-a", "td3"]) == 2
    assert "the following arguments are required: -e/--env, -f/--exp-folder" in capfd.readouterr().err
    assert sys.argv == before
    with pytest.raises(ValueError, match="unknown plotting script 'plot'"):
        plots.script_command("plot", [])
