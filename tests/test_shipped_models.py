"""The shipped models (rl-zoo3's layout) load and fly the paper's env: the comparison of ``make reproduce``,
each algorithm on its own ``hyperparams/<algo>.yml`` at one budget (``trained_agents/<algo>/``), whose RDDPG
is the default (``trained_agents/rddpg/``)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import gym_quad_adv
from gym_quad_adv.cost import PAPER_COST

AGENTS = Path(__file__).resolve().parent.parent / "trained_agents"
#: the comparison's 35 models (the recipe's comparison, trained_agents/recipe/, commits no model)
SHIPPED = sorted(AGENTS.glob("*/QuadTrack-v0_*/QuadTrack-v0.zip"))
#: the default RDDPG's 5 models
DEFAULT = sorted((AGENTS / "rddpg").glob("QuadTrack-v0_*/QuadTrack-v0.zip"))
#: the algorithms trained on the default's game (hyperparams/<algo>.yml): the adversary at 0.15 N
GAME = ("rddpg", "rdpg", "rarl")
SEEDS = (1, 2, 3, 4, 5)

# How far a shipped model's costs may lie from its own episodes.csv on another CPU. numpy and torch pick
# SIMD kernels by CPU feature, so the last bits of exp, sin, matmul... differ between machines, and a
# 480-step closed loop amplifies them. For most episodes the amplification stays small: the median over
# the 8 episodes below lay within 2e-5 relative, on an AVX2 machine and under the emulated feature set of
# the CI's second pass, against tables written on an AVX-512 machine (1e-4 at most). A loosely flying
# policy can amplify them chaotically in a single episode near a bifurcation: up to 6.9e-3 in one episode
# of 8 (RARL seed 2, Traj (2) episode 2), which is why the bound is on the median, not on every episode.
# A wrong result shifts every episode: the cost's alpha changed by 1 % shifts each by 0.6-1 % (the
# position term is most of the cost), and another seed's model by 17 % or more. A median bound of 1e-3
# holds across CPUs with a margin of 10 and tells both wrong results apart with a margin of 6.
MEDIAN_RTOL = 1e-3


def _nominal_episodes(path: Path, model_path: Path | None = None, **env_kwargs) -> pd.DataFrame:
    """The first 4 nominal episodes of each trajectory (seed 0, the benchmark's), beside the shipped ones."""
    from sb3_robust import benchmark
    from sb3_robust.evaluation import env_factory, evaluate

    flown = model_path or path
    model = benchmark.load_policy(f"{flown.parent.parent.name}:{flown}", gym_quad_adv.make_quad_track())[0]
    table, _ = evaluate(
        {"shipped": [model]},
        env_factory("QuadTrack-v0", **env_kwargs),
        trajectories=("traj1", "traj2"),
        n_episodes=4,
        disturbance="none",
        bound=0.2,
        seed=0,
        record=(),
        progress=False,
        backend="batched",
    )
    recorded = pd.read_csv(path.parent / "benchmark" / "nominal" / "episodes.csv")
    both = table.merge(
        recorded[recorded["episode"] < 4], on=["trajectory", "episode"], suffixes=("", "_shipped")
    )
    assert len(both) == 8
    return both


def median_relative_difference(both: pd.DataFrame) -> float:
    """The median over episodes of ``|cost / cost_shipped - 1|``."""
    return float(np.median(np.abs(both["cost"] / both["cost_shipped"] - 1.0)))


def _id(path: Path) -> str:
    return str(path.parent.relative_to(AGENTS)).replace("/", "-")


def test_every_algorithm_ships_five_seeds_with_what_enjoy_reads():
    from sb3_robust.zoo.registry import ALGORITHMS

    found = {(path.parent.parent.name, path.parent.name) for path in SHIPPED}
    expected = {(algo, f"QuadTrack-v0_{seed}") for algo in ("td3", *ALGORITHMS) for seed in SEEDS}
    assert found == expected, sorted(found ^ expected)
    assert [path.parent.name for path in DEFAULT] == [f"QuadTrack-v0_{seed}" for seed in SEEDS]
    for path in SHIPPED:  # what enjoy reads beside each model
        assert (path.parent / "QuadTrack-v0" / "config.yml").is_file()
        assert (path.parent / "QuadTrack-v0" / "args.yml").is_file()


@pytest.mark.cpu_sensitive
@pytest.mark.parametrize("path", SHIPPED, ids=_id)
def test_a_shipped_model_flies_nominal_episodes_of_both_trajectories(path):
    both = _nominal_episodes(path)
    assert not both["failed"].any(), both
    assert (both["length"] == 480).all()
    # the model is the one its shipped tables describe: the same seed gives the same first episodes
    assert median_relative_difference(both) <= MEDIAN_RTOL, both[
        ["trajectory", "episode", "cost", "cost_shipped"]
    ]
    if path in DEFAULT:  # precise it is not: it holds a steady offset (nominal means 136 to 347 over seeds)
        assert both["cost"].max() < 500


@pytest.mark.cpu_sensitive
def test_the_comparison_tells_another_seed_and_a_changed_cost_apart():
    """The tolerance above is loose enough for any CPU and tight enough to fail on a wrong result."""
    path = AGENTS / "rddpg" / "QuadTrack-v0_1" / "QuadTrack-v0.zip"
    other_seed = AGENTS / "rddpg" / "QuadTrack-v0_2" / "QuadTrack-v0.zip"
    assert median_relative_difference(_nominal_episodes(path)) <= MEDIAN_RTOL
    assert median_relative_difference(_nominal_episodes(path, model_path=other_seed)) > 10 * MEDIAN_RTOL
    alpha = PAPER_COST.alpha
    assert median_relative_difference(_nominal_episodes(path, alpha=1.01 * alpha)) > 5 * MEDIAN_RTOL


@pytest.mark.parametrize("path", SHIPPED, ids=_id)
def test_a_shipped_run_carries_what_its_evaluation_needs(path):
    """The model acts on the plain env's own spaces (no training wrapper changes them), at full authority,
    and its run records every training-side option it was trained with."""
    from sb3_robust import benchmark
    from sb3_robust.zoo.ship import read_run_args

    plain = gym_quad_adv.make_quad_track()
    model = benchmark.load_policy(f"{path.parent.parent.name}:{path}", plain)[0]
    assert model.observation_space == plain.observation_space
    assert model.action_space == plain.action_space  # [-1, 1]^4: the paper's full RPM range
    config = read_run_args(path.parent / "QuadTrack-v0" / "config.yml")
    randomised = {"disturbance": "uniform"} if path.parent.parent.name == "td3_dr" else {}  # TD3-DR's own
    game = {"disturbance_bound": 0.15} if path.parent.parent.name in GAME else {}  # the default's bound
    assert config["env_kwargs"] == {"max_position_error": 1.0, **randomised, **game}
    assert [next(iter(w)) for w in config["env_wrapper"]] == ["gym_quad_adv.training.FlightReward"]
    assert "action_scale" not in str(config)  # trained at full authority: nothing to carry to deployment
    assert read_run_args(path.parent / "QuadTrack-v0" / "args.yml")["seed"] == int(path.parent.name[-1])


def test_the_readme_rows_of_the_default_are_its_benchmark_tables():
    readme = (AGENTS.parent / "README.md").read_text()
    for condition, row in (("protocol", "| paper's protocol, ±0.2 N"), ("nominal", "| nominal (no force)")):
        tables = [path.parent / "benchmark" / condition / "episodes.csv" for path in DEFAULT]
        episodes = pd.concat([pd.read_csv(table) for table in tables])
        means = episodes.groupby("trajectory")["cost"].mean()
        failed = f"{int(episodes['failed'].sum())} of {len(episodes)} failed"
        (line,) = [line for line in readme.splitlines() if line.startswith(row)]
        assert f"| {means['traj1']:.0f} / {means['traj2']:.0f}, {failed} |" in line, line
