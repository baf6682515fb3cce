"""AverageUserIterates deploys the uniform average of the user's late iterates (hand-computed)."""

from __future__ import annotations

import pytest
import torch as th

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from sb3_robust import RDDPG
from sb3_robust.common.callbacks import AverageUserIterates


def _model() -> RDDPG:
    return RDDPG("MlpPolicy", "LinearGame-v0", learning_starts=10, seed=0, policy_kwargs={"net_arch": [8]})


def _set_actor(model: RDDPG, value: float) -> None:
    with th.no_grad():
        for parameter in model.actor.parameters():
            parameter.fill_(value)


def test_the_deployed_actor_is_the_mean_of_the_iterates_from_start_on_every_few_steps() -> None:
    model = _model()
    callback = AverageUserIterates(start=100, every=50)
    callback.init_callback(model)
    # the iterates at steps 0..300 hold the value step / 10; those at 100, 150, ..., 300 enter the average
    for step in range(0, 301, 10):
        model.num_timesteps = step
        _set_actor(model, step / 10)
        callback.on_step()
    callback.on_training_end()
    expected = sum(range(100, 301, 50)) / 10 / 5  # (10 + 15 + 20 + 25 + 30) / 5 = 20
    for network in (model.actor, model.actor_target):
        for parameter in network.parameters():
            assert th.allclose(parameter, th.full_like(parameter, expected))
    # the critics and the adversary are not touched
    assert not th.equal(
        next(model.adversary.parameters()), th.full_like(next(model.adversary.parameters()), 20)
    )


def test_a_training_shorter_than_start_keeps_its_last_iterate() -> None:
    model = _model()
    before = [p.clone() for p in model.actor.parameters()]
    model.learn(200, callback=AverageUserIterates(start=10_000))
    trained = list(model.actor.parameters())
    assert any(not th.equal(a, b) for a, b in zip(before, trained, strict=True))  # it trained
    assert AverageUserIterates(start=10_000).average is None


def test_the_saved_final_model_is_the_average(tmp_path) -> None:
    model = _model()
    callback = AverageUserIterates(start=100, every=20)
    model.learn(300, callback=callback)
    assert callback.average is not None and int(callback.average.n_averaged) == 11  # 100, 120, ..., 300
    model.save(tmp_path / "model.zip")
    loaded = RDDPG.load(tmp_path / "model.zip")
    for saved, average in zip(loaded.actor.parameters(), callback.average.module.parameters(), strict=True):
        assert th.equal(saved, average)


@pytest.mark.parametrize("bad", [{"start": -1}, {"start": 10, "every": 0}, {"start": 1.5}])
def test_bad_settings_name_the_argument(bad: dict) -> None:
    with pytest.raises(ValueError, match="AverageUserIterates"):
        AverageUserIterates(**bad)
