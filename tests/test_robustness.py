"""``make robustness`` and its section of the results page."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from sb3_robust import results, robustness


def _ship(root: Path, algo: str, seed: int) -> Path:
    model = root / algo / f"QuadTrack-v0_{seed}" / "QuadTrack-v0.zip"
    model.parent.mkdir(parents=True)
    model.write_bytes(b"zip")
    return model


def test_policy_specs_label_each_algorithm_s_shipped_seeds_beside_the_controller(tmp_path: Path) -> None:
    td3_1, td3_2, rddpg_1 = _ship(tmp_path, "td3", 1), _ship(tmp_path, "td3", 2), _ship(tmp_path, "rddpg", 1)
    _ship(tmp_path, "rarl", 3)  # not among the seeds asked for
    assert robustness.policy_specs(tmp_path, [1, 2]) == [
        "controller",
        f"td3=td3:{td3_1}",
        f"td3=td3:{td3_2}",  # one label, two models: the benchmark's seeds of one algorithm
        f"rddpg=rddpg:{rddpg_1}",
    ]
    with pytest.raises(FileNotFoundError, match=r"no model of seeds \[4\].*make reproduce"):
        robustness.policy_specs(tmp_path, [4])
    assert robustness.main(["--shipped", str(tmp_path), "--seeds", "4"]) == 2


def test_the_sweep_hands_the_benchmark_bounds_from_zero_to_twice_the_paper_s(
    tmp_path: Path, monkeypatch
) -> None:
    model = _ship(tmp_path, "td3", 1)
    commands = []
    monkeypatch.setattr(robustness.benchmark, "main", lambda command: commands.append(command) or 1)
    assert robustness.main(["--shipped", str(tmp_path), "--algos", "td3", "--studies", "sweep"]) == 1
    (command,) = commands
    assert command[:2] == ["controller", f"td3=td3:{model}"]
    start = command.index("--sweep-bounds") + 1
    bounds = [float(b) for b in command[start : command.index("--out")]]
    assert bounds[0] == 0.0 and 0.2 in bounds and bounds[-1] == pytest.approx(2 * 0.2)  # the protocol's 0.2 N
    assert bounds == sorted(bounds)


def test_robustness_tables_average_the_trajectories_and_name_failures(tmp_path: Path) -> None:
    (tmp_path / "sweep").mkdir()
    pd.DataFrame(
        {
            "trajectory": ["traj1", "traj2"] * 4,
            "bound": [0.0, 0.0, 0.0, 0.0, 0.4, 0.4, 0.4, 0.4],
            "policy": ["controller", "controller", "rddpg", "rddpg"] * 2,
            "mean": [10.0, 14.0, 30.0, 50.0, 200.0, 220.0, 900.0, 1000.0],
            "failure_rate": [0, 0, 0, 0, 0, 0, 0.5, 0.3],
        }
    ).to_csv(tmp_path / "sweep" / "summary.csv", index=False)
    table = results.robustness_tables(tmp_path)["sweep"]
    assert list(table.columns) == ["0 N", "0.4 N"]
    assert table.loc["controller", "0 N"] == "12"
    assert table.loc["RDDPG", "0 N"] == "40"
    assert table.loc["RDDPG", "0.4 N"] == "950 (40.0 % failed)"

    section = "\n".join(results.robustness_section(tmp_path, tmp_path / "figures", Path("_static")))
    assert "| RDDPG | 40 | 950 (40.0 % failed) |" in section
    assert "Not in" in section and "--studies attack" in section  # the studies not run are named


def test_prune_for_shipping_keeps_the_csvs_and_pngs(tmp_path: Path) -> None:
    from sb3_robust.evaluation.report import prune_for_shipping

    names = [
        "sweep/episodes.csv",
        "sweep/episodes.json",
        "sweep/summary.json",
        "sweep/curve.png",
        "curve.svg",
    ]
    for name in names:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("x")
    prune_for_shipping(tmp_path)
    kept = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    assert kept == ["sweep/curve.png", "sweep/episodes.csv", "sweep/summary.json"]


def test_the_l2_summary_takes_gains_from_runs_that_flew_and_counts_crashes_apart():
    """A crashed run's gain (over the steps before the crash) enters no gain; it is counted instead."""
    import pandas as pd

    from sb3_robust.evaluation.study_table import l2_summary

    sweep = pd.DataFrame(
        {
            "policy": ["a", "a", "a", "b", "b"],
            "model": [0, 0, 0, 0, 0],
            "frequency": [0.0, 1.0, 2.0, 0.0, 1.0],
            "gain": [3.0, 50.0, 4.0, 7.0, 9.0],
            "failed": [False, True, False, True, True],
        }
    )
    attack = pd.DataFrame(
        {
            "policy": ["a", "b"],
            "model": [0, 0],
            "gain": [6.0, 30.0],
            "failed": [False, True],
            "steps": [240, 28],
        }
    )
    summary = l2_summary(sweep, attack).set_index("policy")
    assert summary.loc["a", "peak_sinusoid_gain"] == 4.0  # not the crashed 50
    assert summary.loc["a", "sinusoid_crashes"] == 1 and summary.loc["b", "sinusoid_crashes"] == 2
    assert pd.isna(summary.loc["b", "peak_sinusoid_gain"]) and pd.isna(summary.loc["b", "attack_gain"])
    assert summary.loc["a", "attack_gain"] == 6.0 and not summary.loc["a", "attack_crashed"]
    assert summary.loc["b", "attack_crashed"] and summary.loc["b", "attack_steps"] == 28


def test_the_within_bound_studies_fly_at_the_training_bound_and_its_half(tmp_path: Path, monkeypatch) -> None:
    """attack_0.1 and attack_0.05: the attack study at those bounds, each in its folder; wind at 0.1 N."""
    model = _ship(tmp_path / "shipped", "rddpg", 1)
    out = tmp_path / "out"
    calls: list[list[str]] = []

    def fake_benchmark(command: list[str]) -> int:
        calls.append(command)
        attack = Path(command[command.index("--out") + 1]) / "attack"
        attack.mkdir(parents=True)
        (attack / "episodes.csv").write_text(command[command.index("--bound") + 1])
        return 0

    winds: list[list[str]] = []
    monkeypatch.setattr(robustness.benchmark, "main", fake_benchmark)
    monkeypatch.setattr("sb3_robust.evaluation.wind.main", lambda argv: winds.append(argv) or 0)
    argv = ["--shipped", str(tmp_path / "shipped"), "--algos", "rddpg", "--out", str(out)]
    assert (
        robustness.main([*argv, "--studies", "attack_0.1", "attack_0.05", "wind", "--attack-steps", "500"])
        == 0
    )
    assert [c[c.index("--bound") + 1] for c in calls] == ["0.1", "0.05"]
    assert all(c[c.index("--studies") + 1] == "attack" and "traj1" in c and "500" in c for c in calls)
    assert (out / "attack_0.1" / "episodes.csv").read_text() == "0.1"  # moved out of its scratch folder
    assert (out / "attack_0.05" / "episodes.csv").read_text() == "0.05"
    assert sorted(p.name for p in out.iterdir()) == ["attack_0.05", "attack_0.1", "wind"]
    (wind,) = winds
    assert wind[:2] == ["controller", f"rddpg=rddpg:{model}"] and wind[wind.index("--bound") + 1] == "0.1"
    assert "--calibrate" in wind
    assert "--studies attack_0.1 attack_0.05 wind" in (out / "wind" / "command.txt").read_text()


def test_the_within_bound_tables_report_failures_apart_from_the_cost_of_the_flights(tmp_path: Path) -> None:
    (tmp_path / "attack_0.1").mkdir()
    rows = [
        # policy, seed, attack, cost, failed: seed 1 of rddpg survives the attacker, seed 2 does not
        ("rddpg", 0, "td3", 300.0, False), ("rddpg", 0, "td3", 500.0, False),
        ("rddpg", 1, "td3", 4000.0, True), ("rddpg", 1, "td3", 6000.0, True),
        ("rddpg", 0, "uniform", 100.0, False), ("rddpg", 1, "uniform", 120.0, False),
    ]  # fmt: skip
    pd.DataFrame(rows, columns=["policy", "model", "attack", "cost", "failed"]).to_csv(
        tmp_path / "attack_0.1" / "episodes.csv", index=False
    )
    (tmp_path / "wind").mkdir()
    wind = pd.DataFrame(
        {
            "policy": ["controller"] * 2 + ["rddpg"] * 2,
            "condition": ["constant"] * 4,
            "cost": [170.0, 190.0, 600.0, 9000.0],
            "failed": [False, False, False, True],
        }
    )
    wind.to_csv(tmp_path / "wind" / "episodes.csv", index=False)
    pd.DataFrame({"condition": ["constant"], "controller_survives_up_to_N": [0.1]}).to_csv(
        tmp_path / "wind" / "calibration.csv", index=False
    )
    tables = results.robustness_tables(tmp_path)
    attack = tables["attack_0.1"].loc["RDDPG"]
    assert attack["failures under the attacker"] == "50 %" and attack["by seed"] == "0, 100 %"
    assert attack["failures under i.i.d. forces"] == "0 %"
    assert attack["cost of the flown episodes"] == "400"  # (300 + 500) / 2: the crashes' costs stay out
    assert tables["wind"].loc["controller", "constant"] == "0 % · 180"
    assert tables["wind"].loc["RDDPG", "constant"] == "50 % · 600"
    assert tables["wind"].loc["controller survives up to", "constant"] == "0.1 N"


def _attacked(rates: dict[str, list[float]], episodes: int = 10) -> pd.DataFrame:
    """Episodes under the attacker with the given failed fraction per (policy, seed)."""
    rows = [
        {"policy": p, "model": j, "attack": "td3", "failed": i < round(rate * episodes), "cost": 1.0}
        for p, seeds in rates.items()
        for j, rate in enumerate(seeds)
        for i in range(episodes)
    ]
    return pd.DataFrame(rows)


def test_the_third_claim_is_decided_by_the_failures_under_the_attacker_over_seeds() -> None:
    from sb3_robust.results.compute import worst_force_verdict

    robust = {"controller": [0.0], "rddpg": [0.0, 0.0, 0.1, 0.0, 0.0], "td3": [0.5, 0.4, 0.6, 0.3, 0.5]}
    verdict, numbers = worst_force_verdict(_attacked(robust))
    assert verdict == "reproduced"  # the controller is not a learned policy: it is not a baseline here
    assert "RDDPG 2 % vs TD3 46 % failed (5 / 5 seeds)" in numbers and "Controller" not in numbers
    fragile = {**robust, "prmdp": [0.0, 0.0, 0.0, 0.0, 0.0], "rddpg": [0.8, 0.9, 0.7, 1.0, 0.8]}
    assert worst_force_verdict(_attacked(fragile))[0] == "not reproduced"
    assert worst_force_verdict(_attacked({"rddpg": [0.0], "td3": [1.0]}))[0] == "inconclusive"  # one seed
    assert worst_force_verdict(None)[0] == "inconclusive"
