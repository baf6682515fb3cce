"""The benchmark's parts: the policy-spec parser, the CLI -> config mapping and the studies table."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import gym_quad_adv  # noqa: F401  (registers the environments)
from sb3_robust import benchmark
from sb3_robust.evaluation import report, study_table
from sb3_robust.evaluation.benchmark_config import (
    STUDIES,
    AttackConfig,
    BenchmarkConfig,
    L2Config,
    MismatchConfig,
    SweepConfig,
)
from sb3_robust.evaluation.policy_specs import PolicySpec, parse_spec


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("controller", PolicySpec("controller")),
        ("zero", PolicySpec("zero")),
        ("mine=controller", PolicySpec("controller", label="mine")),
        ("model.zip", PolicySpec("path", path=Path("model.zip"))),
        ("TD3:runs/model.zip", PolicySpec("path", algo="td3", path=Path("runs/model.zip"))),
        ("a=rddpg:logs/rddpg", PolicySpec("path", label="a", algo="rddpg", path=Path("logs/rddpg"))),
        ("seeds=logs/td3", PolicySpec("path", label="seeds", path=Path("logs/td3"))),
    ],
)
def test_policy_specs_parse(text, expected):
    assert parse_spec(text) == expected


def test_an_existing_path_is_a_path_whatever_it_holds(tmp_path):
    for name in ("odd:name.zip", "lr=0.1"):
        (tmp_path / name).touch()
        assert parse_spec(str(tmp_path / name)) == PolicySpec("path", path=tmp_path / name)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "an empty policy spec"),
        ("=controller", "has an empty label"),
        ("mine=", "names no policy after its label"),
        ("td3:", "write algo:path with both parts"),
        (":model.zip", "write algo:path with both parts"),
    ],
)
def test_bad_policy_specs_are_named(text, message):
    with pytest.raises(ValueError, match=message):
        parse_spec(text)


def test_labels_default_to_the_builtin_or_the_algorithm_and_group_seeds(tmp_path):
    env = gym.make("LinearGame-v0")
    policies = benchmark.parse_policies(["zero", "both=zero", "both=zero"], env)
    assert {k: len(v) for k, v in policies.items()} == {"zero": 1, "both": 2}
    with pytest.raises(FileNotFoundError, match=r"from the policy spec 'td3:.*missing\.zip'"):
        benchmark.parse_policies([f"x=TD3:{tmp_path / 'missing.zip'}"], env)
    with pytest.raises(ValueError, match="has an empty label"):
        benchmark.parse_policies(["=zero"], env)


def test_every_cli_default_is_the_api_default():
    args = benchmark.build_parser().parse_args(["controller"])
    assert benchmark.config_from_args(args) == BenchmarkConfig()


def test_every_flag_reaches_its_config_field():
    argv = [
        "controller", "--env", "LinearGame-v0", "--env-kwargs", '{"u_max": 3}', "--trajectories", "none",
        "--episodes", "7", "--disturbance", "gusts", "--bound", "0.5", "--seed", "3", "--horizon", "50",
        "--out", "somewhere", "--studies", "all", "--sweep-bounds", "0", "0.5", "--study-episodes", "4",
        "--attack-steps", "9", "--attack-eta", "1.5", "--mismatch-scales", "0.9", "1.1",
        "--l2-frequencies", "0", "0.1",
        "--l2-amplitude", "0.3", "--l2-env-kwargs", '{"x0_scale": 0}', "--l2-reset-options",
        '{"state": [0]}', "--eta", "2", "--backend", "sequential", "--no-progress", "--video", "3",
    ]  # fmt: skip
    config = benchmark.config_from_args(benchmark.build_parser().parse_args(argv))
    assert config == BenchmarkConfig(
        out=Path("somewhere"),
        env_id="LinearGame-v0",
        trajectories=(None,),
        episodes=7,
        disturbance="gusts",
        bound=0.5,
        seed=3,
        env_kwargs={"u_max": 3},
        horizon=50,
        backend="sequential",
        progress=False,
        video_seconds=3.0,
        studies=STUDIES,
        sweep=SweepConfig(bounds=(0.0, 0.5), episodes=4),
        attack=AttackConfig(steps=9, episodes=4, eta=1.5),
        mismatch=MismatchConfig(scales=(0.9, 1.1), episodes=4),
        l2=L2Config(
            frequencies=(0.0, 0.1),
            amplitude=0.3,
            env_kwargs={"x0_scale": 0},
            reset_options={"state": [0]},
            eta=2.0,
        ),
    )
    bare_video = benchmark.build_parser().parse_args(["controller", "--video"])
    assert benchmark.config_from_args(bare_video).video_seconds == 10.0


def test_flat_options_build_the_config_and_are_checked():
    config = BenchmarkConfig.from_options(
        study_episodes=4, sweep_episodes=2, studies_to_run=["sweep"], sweep_bounds=[0.0, 0.1], eta=5.0
    )
    assert config.studies == ("sweep",) and config.l2.eta == 5.0
    assert config.sweep == SweepConfig(bounds=(0.0, 0.1), episodes=2)  # its own episodes win
    assert config.episodes_of(config.attack) == 4 and config.episodes_of(config.mismatch) == 4
    assert BenchmarkConfig(episodes=9).episodes_of(AttackConfig()) == 9
    assert BenchmarkConfig().rollout_backend == "batched"
    assert BenchmarkConfig(env_id="LinearGame-v0").rollout_backend == "sequential"
    with pytest.raises(TypeError, match=r"unknown benchmark options \['sweep_bound'\]"):
        BenchmarkConfig.from_options(sweep_bound=[0.1])
    with pytest.raises(ValueError, match="unknown studies"):
        BenchmarkConfig(studies=("bogus",))
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        BenchmarkConfig(episodes=0)
    with pytest.raises(TypeError, match="give a config or options, not both"):
        benchmark.run_benchmark({}, BenchmarkConfig(), episodes=3)


def test_the_studies_table_runs_the_protocol_and_the_chosen_studies_in_its_order(tmp_path, monkeypatch):
    assert list(study_table.STUDY_TABLE) == ["protocol", "nominal", "sweep", "attack", "mismatch", "l2"]
    assert set(study_table.STUDY_TABLE) - {"protocol"} == set(STUDIES)
    calls = []

    def fake(name):
        def run(run):
            calls.append(("run", name))
            return f"{name} measured with {len(run.policies['p'])} model(s)"

        def write(folder, result, run):
            calls.append(("write", name, folder.name))
            return {"markdown": result + "\n"}

        return study_table.Study(run, write)

    for name in study_table.STUDY_TABLE:
        monkeypatch.setitem(study_table.STUDY_TABLE, name, fake(name))
    results = benchmark.run_benchmark(
        {"p": object()}, out=tmp_path, env_id="LinearGame-v0", trajectories=(None,),
        studies_to_run=("l2", "sweep"),
    )  # fmt: skip
    assert list(results) == ["protocol", "sweep", "l2"]
    assert calls == [
        ("run", "protocol"), ("write", "protocol", "protocol"), ("run", "sweep"), ("write", "sweep", "sweep"),
        ("run", "l2"), ("write", "l2", "l2"),
    ]  # fmt: skip
    text = (tmp_path / "report.md").read_text()
    assert text.index("## protocol") < text.index("## sweep") < text.index("## l2")
    assert "sweep measured with 1 model(s)" in text


def test_the_mismatch_and_gain_figures_are_written(tmp_path):
    summary = pd.DataFrame(
        [
            {"policy": p, "mass_scale": m, "kf_scale": k, "mean": float(m + k)}
            for p in ("a", "b")
            for m in (0.9, 1.1)
            for k in (0.9, 1.1)
        ]
    )
    assert [p.name for p in report.plot_mismatch(summary, tmp_path / "mismatch")] == [
        "mismatch.png",
        "mismatch.svg",
    ]
    sweep = pd.DataFrame({"policy": "a", "frequency": [0.0, 1.0, 2.0], "gain": np.array([1.0, 3.0, 2.0])})
    paths = report.plot_gain(sweep, tmp_path / "gain", [0.0, 1.0, 2.0], dt=1 / 48, eta=2.5)
    assert all(p.stat().st_size > 0 for p in paths)


def test_every_zoo_algorithm_name_loads_in_the_benchmark(tmp_path):
    """A zoo run's ``algo:path`` spec (``td3_dr:.../best_model.zip``) loads with the class the zoo trains."""
    from stable_baselines3 import TD3

    from sb3_robust.evaluation.policy_specs import _load_model, algorithms
    from sb3_robust.zoo.registry import ALGORITHMS, load_algorithm

    algos = algorithms()
    for name in ALGORITHMS:
        assert algos[name] is load_algorithm(name), name
    env = gym.make("QuadTrack-v0")
    TD3("MlpPolicy", env, learning_starts=0).save(tmp_path / "dr.zip")
    name, model = _load_model("td3_dr", tmp_path / "dr.zip", env)
    assert name == "td3_dr" and isinstance(model, TD3)


def test_the_attacker_s_eta_reaches_both_attackers(tmp_path, monkeypatch):
    """--attack-eta: the attack and l2 studies' attackers play c_user - eta^2 |w|^2 (default 0)."""
    from sb3_robust.evaluation import studies

    seen = []
    train = studies.train_attacker

    def spy(*args, eta=0.0, **kwargs):
        seen.append(eta)
        return train(*args, eta=eta, **kwargs)

    monkeypatch.setattr(studies, "train_attacker", spy)
    policy = lambda obs: np.zeros(1)  # noqa: E731  (LinearGame-v0's zero control)
    options = dict(
        env_id="LinearGame-v0", trajectories=(None,), episodes=2, horizon=20, studies_to_run=("attack", "l2"),
        attack_steps=30, l2_frequencies=(0.0,), l2_env_kwargs={"max_episode_steps": 1000}, progress=False,
    )  # fmt: skip
    benchmark.run_benchmark({"zero": policy}, out=tmp_path / "default", **options)
    benchmark.run_benchmark({"zero": policy}, out=tmp_path / "game", attack_eta=2.0, **options)
    assert seen == [0.0, 0.0, 2.0, 2.0]
