"""Deploy a policy (issue 24): the exported ONNX and C policies against the model's own ``predict``.

Every shipped algorithm (seed 1) is exported in both formats and compared on the same observations,
10 582 of them, from real episodes: the shipped RDDPG flying Traj (1) and Traj (2) under the paper's
+-0.2 N forces. The C pair is compiled with ``cc -std=c99 -O2 -Wall -Wextra -Werror``.
"""

from __future__ import annotations

import ctypes
import functools
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
from torch import nn

import gym_quad_adv  # noqa: F401  (registers the environments)
from gym_quad_adv.quad_track import action_to_rpm, rpm_to_action
from sb3_robust.evaluation import draw_scenarios, env_factory, evaluate, load_policy, rollout
from sb3_robust.export import (
    ADVERSARY_ALGORITHMS,
    C_FLAGS,
    EXPORTABLE_ALGORITHMS,
    CPolicy,
    LoadedModel,
    OnnxPolicy,
    compile_shared,
    export_policy,
    load_model,
)
from sb3_robust.export.__main__ import main

SHIPPED = Path(__file__).resolve().parents[1] / "trained_agents"
EXAMPLE = Path(__file__).resolve().parents[1] / "sb3_robust" / "export" / "firmware_example.c"
ATOL = 1e-5  # the issue's tolerance on the action, met with a margin of 4 or more (about 2e-6)


def shipped(algo: str) -> Path:
    return SHIPPED / algo / "QuadTrack-v0_1" / "QuadTrack-v0.zip"


@functools.cache
def loaded(algo: str) -> LoadedModel:
    return load_model(shipped(algo))


@pytest.fixture(scope="module")
def observations() -> np.ndarray:
    model = loaded("rddpg").model
    make_env = env_factory("QuadTrack-v0")
    scenarios = draw_scenarios(11, 480, bound=0.2, seed=0)
    frames = []
    for trajectory in ("traj1", "traj2"):
        env = make_env(trajectory, 0.2)
        result = rollout(model, env, scenarios, record=range(len(scenarios)), backend="batched")
        env.close()
        frames += [record.observations for record in result.records.values()]
    obs = np.concatenate(frames).astype(np.float32)
    assert len(obs) >= 10_000
    return obs


def c_policy(source_dir: Path, name: str, obs_dim: int, action_dim: int) -> CPolicy:
    library = compile_shared([source_dir / f"{name}.c"], source_dir / f"lib{name}.so")
    return CPolicy(library, obs_dim, action_dim, name)


def test_the_c_pair_compiles_with_the_issues_flags():
    assert C_FLAGS == ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")


@pytest.mark.parametrize("algo", EXPORTABLE_ALGORITHMS)
def test_onnx_matches_predict_on_real_episodes(algo, observations, tmp_path):
    [path] = export_policy(shipped(algo), "onnx", tmp_path)
    assert path == tmp_path / "policy.onnx"
    expected = loaded(algo).model.predict(observations, deterministic=True)[0]
    np.testing.assert_allclose(OnnxPolicy(path).predict(observations)[0], expected, rtol=0, atol=ATOL)


@pytest.mark.parametrize("algo", EXPORTABLE_ALGORITHMS)
def test_c_matches_predict_on_real_episodes(algo, observations, tmp_path):
    written = export_policy(shipped(algo), "c", tmp_path)
    assert written == [tmp_path / "policy.h", tmp_path / "policy.c"]
    source = (tmp_path / "policy.c").read_text()
    assert source.count("static const float") == 8  # 3 weights, 3 biases, the box's 2 bounds
    expected = loaded(algo).model.predict(observations, deterministic=True)[0]
    actual = c_policy(tmp_path, "policy", 52, 4).predict(observations)[0]
    np.testing.assert_allclose(actual, expected, rtol=0, atol=ATOL)


@pytest.mark.parametrize("algo", ADVERSARY_ALGORITHMS)
def test_the_adversary_exports_predict_disturbance(algo, observations, tmp_path):
    model = loaded(algo).model
    expected = model.predict_disturbance(observations)  # newtons (RDDPG, RDPG, RARL), or the action box
    export_policy(shipped(algo), "c", tmp_path, adversary=True)
    actual = c_policy(tmp_path, "adversary", 52, expected.shape[1]).predict(observations)[0]
    np.testing.assert_allclose(actual, expected, rtol=0, atol=ATOL)
    if algo in ("rddpg", "prmdp"):  # one of each box: the channel's force, the user's action
        [path] = export_policy(shipped(algo), "onnx", tmp_path, adversary=True)
        np.testing.assert_allclose(OnnxPolicy(path).predict(observations)[0], expected, rtol=0, atol=ATOL)


def test_the_observation_statistics_of_the_run_are_included(observations, tmp_path):
    # An rl-zoo3 run trained under VecNormalize: the benchmark applies <run>/<env>/vecnormalize.pkl,
    # and so must the exported files; clip_obs = 3 clips many of these observations.
    run = tmp_path / "td3" / "QuadTrack-v0_1"
    (run / "QuadTrack-v0").mkdir(parents=True)
    shutil.copy(shipped("td3"), run / "QuadTrack-v0.zip")
    (run / "QuadTrack-v0" / "config.yml").write_text("normalize: true\n")
    stats = VecNormalize(DummyVecEnv([lambda: gym.make("QuadTrack-v0")]), norm_reward=False, clip_obs=3.0)
    rng = np.random.default_rng(0)
    stats.obs_rms.mean = rng.normal(0.0, 0.1, 52)
    stats.obs_rms.var = rng.uniform(0.001, 2.0, 52)
    with (run / "QuadTrack-v0" / "vecnormalize.pkl").open("wb") as handle:
        pickle.dump(stats, handle)
    env = gym.make("QuadTrack-v0")
    [reference] = load_policy(str(run / "QuadTrack-v0.zip"), env)
    env.close()
    expected = reference.predict(observations)[0]
    raw = loaded("td3").model.predict(observations, deterministic=True)[0]
    assert np.abs(expected - raw).max() > 0.1  # the statistics change the actions
    [onnx_path] = export_policy(run / "QuadTrack-v0.zip", "onnx", tmp_path / "out")
    export_policy(run / "QuadTrack-v0.zip", "c", tmp_path / "out")
    np.testing.assert_allclose(OnnxPolicy(onnx_path).predict(observations)[0], expected, rtol=0, atol=ATOL)
    actual = c_policy(tmp_path / "out", "policy", 52, 4).predict(observations)[0]
    np.testing.assert_allclose(actual, expected, rtol=0, atol=ATOL)


@pytest.mark.parametrize("activation", [nn.ReLU, nn.LeakyReLU, nn.ELU, nn.Tanh])
def test_each_supported_activation_on_another_box(activation, tmp_path):
    # Pendulum-v1's torque box is [-2, 2]: the rescaling of the tanh is exercised too
    kwargs = {"net_arch": [16, 8], "activation_fn": activation}
    model = TD3("MlpPolicy", "Pendulum-v1", buffer_size=1, policy_kwargs=kwargs)
    obs = np.random.default_rng(1).uniform(-8.0, 8.0, (2_000, 3)).astype(np.float32)
    expected = model.predict(obs, deterministic=True)[0]
    [onnx_path] = export_policy(model, "onnx", tmp_path)
    export_policy(model, "c", tmp_path)
    np.testing.assert_allclose(OnnxPolicy(onnx_path).predict(obs)[0], expected, rtol=0, atol=ATOL)
    np.testing.assert_allclose(
        c_policy(tmp_path, "policy", 3, 1).predict(obs)[0], expected, rtol=0, atol=ATOL
    )


@pytest.mark.parametrize(
    ("activation", "libm"), [(nn.Tanh, {"tanhf"}), (nn.ReLU, set()), (nn.ELU, {"expm1f"})]
)
def test_the_c_file_needs_no_heap_and_only_its_activations_from_libm(activation, libm, tmp_path):
    kwargs = {"net_arch": [8], "activation_fn": activation}
    model = TD3("MlpPolicy", "Pendulum-v1", buffer_size=1, policy_kwargs=kwargs)
    export_policy(model, "c", tmp_path)
    obj = tmp_path / "policy.o"
    subprocess.run(["cc", *C_FLAGS, "-c", str(tmp_path / "policy.c"), "-o", str(obj)], check=True)
    undefined = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True, check=True).stdout
    # the output layer's tanh needs tanhf whatever the hidden activation
    assert {line.split()[-1] for line in undefined.splitlines()} == libm | {"tanhf"}


class Shadowed:
    """The exported C policy flies; each step also asks the torch model and keeps the largest difference."""

    def __init__(self, c_policy: CPolicy, model: TD3) -> None:
        self.c_policy, self.model, self.worst, self.steps = c_policy, model, 0.0, 0

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        action = self.c_policy.predict(observation)[0]
        reference = self.model.predict(observation, deterministic=True)[0]
        self.worst, self.steps = max(self.worst, float(np.abs(action - reference).max())), self.steps + 1
        return action, None


def fly(policies: dict, episodes: int):
    """The paper's protocol (Traj 1 and 2, +-0.2 N, seed 0), as the benchmark runs it, ``episodes`` each."""
    table, _ = evaluate(
        {label: [policy] for label, policy in policies.items()},
        env_factory("QuadTrack-v0"),
        trajectories=("traj1", "traj2"),
        n_episodes=episodes,
        bound=0.2,
        record=(),
        progress=False,
        backend="batched",
    )
    return table.pivot_table(index=["trajectory", "episode"], columns="policy", values=["cost", "failed"])


@pytest.mark.parametrize("algo", EXPORTABLE_ALGORITHMS)
def test_the_c_policy_flies_the_protocol_as_the_torch_model_acts(algo, tmp_path):
    # Along the episodes the C policy itself flies, every action is the model's to 1e-5.
    export_policy(shipped(algo), "c", tmp_path)
    shadow = Shadowed(c_policy(tmp_path, "policy", 52, 4), loaded(algo).model)
    fly({"c": shadow}, episodes=2)
    assert shadow.steps >= 2 * 48  # at least 2 s of each trajectory
    assert shadow.worst <= ATOL


@pytest.mark.parametrize("algo", ["td3", "prmdp"])
def test_the_c_policy_flies_the_torch_models_costs(algo, tmp_path):
    # The issue's 1e-4 on the episode costs. Rounding (1e-7 in the action) grows in some closed loops to
    # percents of an episode's cost, for torch's own predict too (one observation at a time against a
    # batch: docs/guide/deploy.md); these two models' loops damp it, so the costs are the export's.
    export_policy(shipped(algo), "c", tmp_path)
    flown = fly({"c": c_policy(tmp_path, "policy", 52, 4), "torch": loaded(algo).model}, episodes=2)
    np.testing.assert_allclose(flown["cost"]["c"], flown["cost"]["torch"], rtol=1e-4)
    assert (flown["failed"]["c"] == flown["failed"]["torch"]).all()


# --- the firmware example ------------------------------------------------------------------------------
class State(ctypes.Structure):
    _fields_ = [(name, ctypes.c_float * n) for name, n in (("p", 3), ("v", 3), ("q", 4), ("omega", 3))]  # noqa: RUF012


class Target(ctypes.Structure):
    _fields_ = [("p", ctypes.c_float * 3), ("v", ctypes.c_float * 3)]  # noqa: RUF012


class Controller(ctypes.Structure):
    _fields_ = [("stack", ctypes.c_float * 52), ("started", ctypes.c_int), ("last_step", ctypes.c_uint32)]  # noqa: RUF012


@pytest.fixture(scope="module")
def firmware(tmp_path_factory) -> ctypes.CDLL:
    folder = tmp_path_factory.mktemp("firmware")
    export_policy(shipped("rddpg"), "c", folder)
    shutil.copy(EXAMPLE, folder)
    library = compile_shared([folder / "firmware_example.c", folder / "policy.c"], folder / "libfirmware.so")
    lib = ctypes.CDLL(str(library))
    lib.action_to_rpm.restype = ctypes.c_float
    lib.action_to_rpm.argtypes = [ctypes.c_float]
    lib.control_due.restype = ctypes.c_int
    lib.control_due.argtypes = [ctypes.POINTER(Controller), ctypes.c_uint32, ctypes.c_uint32]
    return lib


def test_the_example_keeps_the_frame_stack_and_flies_the_env(firmware):
    # The firmware's step, fed the simulator's state and target, sees the env's own observation and
    # commands the model's motor speeds; the env then flies those speeds.
    env = gym.make("QuadTrack-v0", trajectory="traj2", disturbance="uniform", disturbance_bound=0.2)
    obs, _ = env.reset(seed=3)
    quad, model = env.unwrapped, loaded("rddpg").model
    controller, rpm = Controller(), (ctypes.c_float * 4)()
    firmware.controller_reset(ctypes.byref(controller))
    for k in range(96):  # 2 s
        p_v = quad.state
        target = quad.current_trajectory.table(np.array([k * quad.dt]))
        state = State(*(tuple(p_v[a:b]) for a, b in ((0, 3), (3, 6), (6, 10), (10, 13))))
        goal = Target(tuple(target[:3]), tuple(target[3:6]))
        firmware.control_step(ctypes.byref(controller), ctypes.byref(state), ctypes.byref(goal), rpm)
        np.testing.assert_allclose(np.array(controller.stack), obs, rtol=0, atol=1e-6)
        expected = action_to_rpm(model.predict(obs, deterministic=True)[0])
        np.testing.assert_allclose(np.array(rpm), expected, rtol=0, atol=0.5)  # 1e-5 of the action: 0.2 RPM
        obs, _, terminated, truncated, _ = env.step(rpm_to_action(np.array(rpm)))
        assert not (terminated or truncated)
    env.close()


def test_the_example_reports_the_quaternion_with_w_positive(firmware):
    state = State((0.0,) * 3, (0.0,) * 3, (-0.6, 0.0, 0.8, 0.0), (0.1, 0.2, 0.3))
    goal, frame = Target((1.0, 2.0, 3.0), (0.5, 0.0, -0.5)), (ctypes.c_float * 13)()
    firmware.observation_frame(ctypes.byref(state), ctypes.byref(goal), frame)
    expected = [1.0, 2.0, 3.0, 0.5, 0.0, -0.5, 0.6, 0.0, -0.8, 0.0, 0.1, 0.2, 0.3]
    np.testing.assert_allclose(np.array(frame), expected, rtol=0, atol=1e-7)


def test_the_example_maps_actions_to_rpm_as_the_env_does(firmware):
    actions = np.linspace(-1.5, 1.5, 61)
    rpm = [firmware.action_to_rpm(float(a)) for a in actions]
    np.testing.assert_allclose(rpm, action_to_rpm(actions), rtol=1e-6, atol=1e-3)


@pytest.mark.parametrize("loop_hz", [1000, 500])
def test_the_example_steps_48_times_a_second_in_the_main_loop(firmware, loop_hz):
    controller = Controller()
    firmware.controller_reset(ctypes.byref(controller))
    due = [t for t in range(3 * loop_hz) if firmware.control_due(ctypes.byref(controller), t, loop_hz)]
    assert len(due) == 3 * 48 and due[0] == 0
    assert max(np.diff(due)) - min(np.diff(due)) == 1  # 20 or 21 ticks at 1 kHz: the jitter is one tick


# --- bad input -----------------------------------------------------------------------------------------
def run_cli(argv: list[str], capsys) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err.strip()
    return code, err


def test_the_cli_writes_the_pair_and_names_it(tmp_path, capsys):
    assert main([str(shipped("rdpg")), "--format", "c", "--out", str(tmp_path / "c")]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "c" / "policy.h"), str(tmp_path / "c" / "policy.c")]


def test_an_unwritable_out_is_noticed_before_any_work(tmp_path, capsys, monkeypatch):
    import sb3_robust.export.api as api

    monkeypatch.setattr(api, "load_model", lambda *a, **k: pytest.fail("the model was loaded first"))
    (tmp_path / "a_file").write_text("")
    code, err = run_cli(["missing.zip", "--format", "c", "--out", str(tmp_path / "a_file" / "out")], capsys)
    assert code == 2 and len(err.splitlines()) == 1
    assert "--out" in err and "cannot be written" in err and "choose a writable folder" in err


class ImageEnv(gym.Env):
    """Camera frames in, two commands out: a TD3 CnnPolicy's env."""

    observation_space = spaces.Box(0, 255, (1, 36, 36), np.uint8)
    action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def test_an_image_policy_is_refused_naming_what_is_supported(tmp_path, capsys):
    gym.register("ExportImageTest-v0", entry_point=ImageEnv)
    try:
        TD3("CnnPolicy", ImageEnv(), buffer_size=1).save(tmp_path / "td3_cnn.zip")
        out = tmp_path / "out"
        code, err = run_cli(
            [
                str(tmp_path / "td3_cnn.zip"),
                "--format",
                "onnx",
                "--out",
                str(out),
                "--env",
                "ExportImageTest-v0",
            ],
            capsys,
        )
    finally:
        gym.registry.pop("ExportImageTest-v0")
    assert code == 2 and len(err.splitlines()) == 1
    assert "does not support the NatureCNN features extractor" in err
    assert "FlattenExtractor on a 1-D Box observation" in err and "ReLU, Tanh, LeakyReLU or ELU" in err
    assert not out.exists()  # the folder the call made is gone again, and no file was written


def test_a_zip_of_an_unknown_algorithm_names_the_known_ones(tmp_path, capsys):
    SAC("MlpPolicy", "Pendulum-v1", buffer_size=1).save(tmp_path / "sac.zip")
    code, err = run_cli([str(tmp_path / "sac.zip"), "--format", "c", "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and len(err.splitlines()) == 1
    assert "stable_baselines3.sac.policies" in err
    assert "td3, td3_dr, rarl, prmdp, nrmdp, rddpg, rdpg" in err
    code, err = run_cli(
        [f"sac:{tmp_path / 'sac.zip'}", "--format", "c", "--out", str(tmp_path / "out")], capsys
    )
    assert code == 2 and "unknown algorithm 'sac'; the exporter knows td3, td3_dr" in err
    assert not (tmp_path / "out").exists()


def test_the_adversary_of_an_algorithm_without_one_is_refused(tmp_path, capsys):
    code, err = run_cli([str(shipped("td3")), "--format", "c", "--adversary", "--out", str(tmp_path)], capsys)
    assert code == 2 and "td3 has no adversary" in err and "rarl, prmdp, nrmdp, rddpg, rdpg" in err
    assert list(tmp_path.iterdir()) == []


def test_a_name_that_is_no_c_identifier_is_refused(tmp_path, capsys):
    code, err = run_cli(
        [str(shipped("td3")), "--format", "c", "--name", "my-policy", "--out", str(tmp_path)], capsys
    )
    assert code == 2 and "--name 'my-policy' is not a C identifier" in err


def test_onnx_without_the_extra_names_it_before_loading(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "onnxscript", None)  # what an install without the extra imports
    code, err = run_cli([str(shipped("td3")), "--format", "onnx", "--out", str(tmp_path / "out")], capsys)
    extra = "the ONNX export needs the export extra: pip install 'sb3-robust[export]'"
    assert code == 2 and err == f"error: {extra} (no module onnxscript)"
    assert not (tmp_path / "out").exists()


def test_a_failed_write_leaves_no_partial_pair(tmp_path):
    (tmp_path / "policy.c").mkdir()  # the source cannot take its place: the header must not stay alone
    with pytest.raises(OSError):
        export_policy(loaded("td3"), "c", tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.c"]
    assert (tmp_path / "policy.c").is_dir()
