"""``--search-space exploration``: eta and the players' exploration scales, the yml's recipe for the rest."""

from __future__ import annotations

import optuna
import pytest

from sb3_robust.zoo import cli, registry, samplers


@pytest.fixture()
def zoo_dicts():
    registry.register()
    from rl_zoo3 import hyperparams_opt

    yield hyperparams_opt
    registry.use_search_space("rddpg", "full")
    registry.use_search_space("rarl", "full")


def _sample(hyperparams_opt, algo: str, seed: int = 0) -> tuple[dict, dict]:
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=seed))
    trial = study.ask()
    return hyperparams_opt.HYPERPARAMS_SAMPLER[algo](trial, 4, 1, {}), trial.params


def test_exploration_space_samples_eta_and_both_noises_only(zoo_dicts) -> None:
    registry.use_search_space("rddpg", "exploration")
    for seed in range(20):
        kwargs, params = _sample(zoo_dicts, "rddpg", seed)
        assert set(params) == {"eta", "noise_std", "adversary_noise_std"}
        # rl-zoo3 updates the yml's hyperparameters with these: nothing else of the recipe moves
        assert set(kwargs) == {"eta", "action_noise", "adversary_noise"}
        assert samplers.ETA_RANGE[0] <= kwargs["eta"] <= samplers.ETA_RANGE[1]
        assert kwargs["action_noise"] == params["noise_std"]
        assert kwargs["adversary_noise"] == params["adversary_noise_std"]
    # a reload (--trial-id) gives the same hyperparameters
    assert zoo_dicts.HYPERPARAMS_CONVERTER["rddpg"](params) == kwargs


def test_exploration_space_without_eta_for_the_other_two_player_algorithms(zoo_dicts) -> None:
    registry.use_search_space("rarl", "exploration")
    kwargs, params = _sample(zoo_dicts, "rarl")
    assert set(params) == {"noise_std", "adversary_noise_std"}
    assert set(kwargs) == {"action_noise", "adversary_noise"}


def test_full_space_is_restored(zoo_dicts) -> None:
    registry.use_search_space("rddpg", "exploration")
    registry.use_search_space("rddpg", "full")
    _, params = _sample(zoo_dicts, "rddpg")
    assert {"learning_rate", "net_width", "critic_learning_rate", "eta"} <= set(params)


def test_exploration_space_for_td3_is_refused_with_the_algorithms_that_have_one(capsys) -> None:
    with pytest.raises(SystemExit):
        cli.prepare_argv(["--algo", "td3", "--env", "QuadTrack-v0", "-optimize", "--search-space",
                          "exploration"], "train", "sb3-robust-train")  # fmt: skip
    err = capsys.readouterr().err
    assert "no space for --algo td3" in err and "'rddpg'" in err and "--search-space full" in err
    with pytest.raises(SystemExit):
        cli.prepare_argv(["--algo", "rddpg", "--env", "QuadTrack-v0", "--search-space", "eta"], "train",
                         "sb3-robust-train")  # fmt: skip
    assert "choose from ['full', 'exploration']" in capsys.readouterr().err
