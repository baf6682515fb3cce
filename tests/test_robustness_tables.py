"""The robustness and performance pages' table scripts (``studies/robust_game/``'s ``l2_table.py``,
``lever_curves.py``, ``merge_study.py``, ``worst_force_claim.py`` and ``benchmarks/time_to_fly.py``) on
hand-made inputs whose tables are computed by hand: a crashed run is counted and never averaged, the
controller is read once from several studies, a run settles when its final cost is within 10 % of its best
flown checkpoint, two studies merge with their shared controller once, the third claim reads policies from
separate studies, ``studies/robust_game/ship_lever.sh`` ships each algorithm's studies into its own folder,
and a policy flies at the first checkpoint without failure within twice the controller's cost, and
``game_cycles.py`` bins a Monitor file's episodes by their steps and measures a relapse from the lowest
earlier bin."""

from __future__ import annotations

import importlib.util
import pathlib
import shutil
import subprocess
import sys

import pandas as pd
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
ROBUST_GAME = ROOT / "studies" / "robust_game"


def _load(name: str, folder: pathlib.Path = ROBUST_GAME):
    """A study's script as a module, its folder on ``sys.path`` as when it runs (it imports its siblings)."""
    if str(folder) not in sys.path:
        sys.path.insert(0, str(folder))
    spec = importlib.util.spec_from_file_location(name, folder / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


l2_table = _load("l2_table")
lever_curves = _load("lever_curves")
merge_study = _load("merge_study")
worst_force_claim = _load("worst_force_claim")
time_to_fly = _load("time_to_fly", BENCHMARKS)
game_cycles = _load("game_cycles")


def _summary(policy: str, gains: list[float | None]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "policy": policy,
            "model": range(len(gains)),
            "attack_gain": [g if g is not None else float("nan") for g in gains],
            "attack_crashed": [g is None for g in gains],
        }
    )


def test_l2_table_counts_crashes_apart_and_reads_the_controller_once(tmp_path: pathlib.Path) -> None:
    first = tmp_path / "first.csv"
    second = tmp_path / "second.csv"
    pd.concat([_summary("controller", [6.0]), _summary("td3", [None, 14.0, 16.0])]).to_csv(first, index=False)
    # the second study flew the controller too: its row must not be read twice
    pd.concat([_summary("controller", [99.0]), _summary("rddpg", [8.0, 12.0, None])]).to_csv(
        second, index=False
    )
    summary = l2_table.read_summaries([first, second])
    assert summary.groupby("policy").size().to_dict() == {"controller": 1, "td3": 3, "rddpg": 3}

    table = l2_table.gain_table(summary, eta=10.0)
    assert table.loc["td3", "gain by seed"] == "crash, 14.0, 16.0"
    assert table.loc["td3", "crashed"] == "1 of 3"
    assert table.loc["td3", "mean gain, flown"] == "15.0"  # (14 + 16) / 2: the crash is not averaged
    assert table.loc["rddpg", "mean gain, flown"] == "10.0"
    assert table.loc["controller", "mean gain, flown"] == "6.0"
    # within eta needs every seed to fly and each flown gain at most eta
    assert table["every seed flies within eta = 10"].to_dict() == {
        "controller": True,
        "td3": False,
        "rddpg": False,
    }

    diff = l2_table.differences(summary, "rddpg")
    assert diff.loc["td3", "rddpg minus it"] == "-5.0"  # 10 - 15 over the flown seeds
    low, high = (float(x) for x in diff.loc["td3", "95 % CI"].strip("[]").split(","))
    assert low <= -5.0 <= high


def _curve(
    folder: pathlib.Path, seed: int, costs: dict[int, tuple[float, float]], algo: str = "rddpg"
) -> None:
    """A lever run's evaluations.csv in game_lever.sh's layout: steps -> (mean cost, failed fraction)."""
    run = folder / f"{algo}_{seed}" / algo / "QuadTrack-v0_1"
    run.mkdir(parents=True)
    rows = [
        {"steps": s, "bound": bound, "trajectory": t, "mean_cost": c, "failure_rate": f}
        for s, (c, f) in costs.items()
        for bound in (0.0, 0.2)
        for t in ("traj1", "traj2")
    ]
    pd.DataFrame(rows).to_csv(run / "evaluations.csv", index=False)


def test_lever_curves_rows_follow_the_budget_and_settling_is_within_ten_percent(
    tmp_path: pathlib.Path,
) -> None:
    # seed 1: best flown 200 at 150k (the 100 at 100k failed), final 210 -> 1.05, settles
    _curve(tmp_path, 1, {100_000: (100.0, 0.5), 150_000: (200.0, 0.0), 200_000: (210.0, 0.0)})
    # seed 2 on a longer budget: best 200 at 100k, final 300 at 250k -> 1.50, does not settle
    _curve(tmp_path, 2, {100_000: (200.0, 0.0), 150_000: (250.0, 0.0), 250_000: (300.0, 0.0)})
    curves = lever_curves.seed_curves(tmp_path)
    assert sorted(curves["seed"].unique()) == [1, 2]
    table = lever_curves.table(curves)
    lines = {
        line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in table.splitlines()
    }
    assert lines["final / best"] == ["1.05 settles", "1.50"]
    assert lines["best (steps)"] == ["200 (150k)", "200 (100k)"]
    assert lines["100 000"] == ["100, 50 %", "200, 0 %"]
    assert "250 000" in lines  # the rows go on to the longer run's budget
    assert "300 000" not in lines
    # a lever's folder with two algorithms' runs of one seed: which curve is seed 1's is not for it to guess
    _curve(tmp_path, 1, {100_000: (150.0, 0.0)}, algo="td3")
    with pytest.raises(SystemExit, match="two runs of seed 1"):
        lever_curves.seed_curves(tmp_path)
    with pytest.raises(SystemExit, match=r"no evaluations\.csv under"):
        lever_curves.seed_curves(tmp_path / "rddpg_1" / "nothing")


def _episodes(policy: str, costs: list[float], failed: list[bool]) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "trajectory": "traj1",
            "attack": "td3",
            "policy": policy,
            "model": 0,
            "episode": range(len(costs)),
            "reset_seed": [11, 12, 13, 14][: len(costs)],
            "cost": costs,
            "failed": failed,
            "length": [480 if not f else 50 for f in failed],
        }
    )


def test_merge_study_keeps_the_shared_controller_once_and_refuses_other_episodes() -> None:
    controller = _episodes("controller", [120.0, 130.0], [False, False])
    first = pd.concat([controller, _episodes("rddpg", [600.0, 700.0], [False, False])])
    # the controller again, in the last bits apart (another run), beside two other algorithms
    second = pd.concat(
        [
            controller.assign(cost=controller["cost"] * (1 + 1e-9)),
            _episodes("rarl", [900.0, 3000.0], [False, True]),
            _episodes("rdpg", [800.0, 1000.0], [False, False]),
        ]
    )
    merged = merge_study.merge([first, second])
    assert merged.groupby("policy").size().to_dict() == {"controller": 2, "rarl": 2, "rddpg": 2, "rdpg": 2}
    assert merged.loc[merged["policy"] == "controller", "cost"].tolist() == [120.0, 130.0]  # the first's
    assert merged.loc[merged["policy"] == "rarl", "failed"].mean() == 0.5
    other_seeds = second.assign(reset_seed=second["reset_seed"] + 1)
    with pytest.raises(ValueError, match="'controller' flew other episodes"):
        merge_study.merge([first, other_seeds])
    other_costs = second.assign(cost=second["cost"] * 1.01)  # 1 %: another attacker, not the last bits
    with pytest.raises(ValueError, match="merge only runs of one condition"):
        merge_study.merge([first, other_costs])


def test_worst_force_claim_reads_each_policy_from_its_own_study(tmp_path: pathlib.Path) -> None:
    def study(policy: str, failed_by_seed: list[list[bool]]) -> pathlib.Path:
        seeds = [
            _episodes(policy, [500.0] * len(failed), failed).assign(model=model)
            for model, failed in enumerate(failed_by_seed)
        ]
        path = tmp_path / f"{policy}.csv"
        pd.concat(seeds).to_csv(path, index=False)
        return path

    # the lever's RDDPG (labelled rddpg_game in its study) fails 25 % on one seed and none on the others,
    # TD3 75 % on two seeds and 100 % on three: means 5 % and 90 %, every resampled difference below zero
    flies, one_falls, falls, three_fall = (
        [False] * 4,
        [True, False, False, False],
        [True] * 4,
        [True] * 3 + [False],
    )
    lever = study("rddpg_game", [flies, flies, one_falls, flies, flies])
    baseline = study("td3_budget", [falls, falls, three_fall, falls, three_fall])
    episodes = worst_force_claim.read_policies([f"ours={lever}:rddpg_game", f"theirs={baseline}:td3_budget"])
    assert sorted(set(episodes["policy"])) == ["ours", "theirs"]
    verdict, numbers = worst_force_claim.worst_force_verdict(episodes, "ours")
    assert verdict == "reproduced"
    assert "ours 5 % vs theirs 90 % failed (5 / 5 seeds)" in numbers
    with pytest.raises(SystemExit, match="has no policy 'td3'"):
        worst_force_claim.read_policies([f"theirs={baseline}:td3"])


def test_ship_lever_puts_each_algorithms_studies_in_its_own_folder(tmp_path: pathlib.Path) -> None:
    # robust_game.sh names another algorithm's studies <study>_<algo>_<seeds>/: td3_dr's are not td3's
    (tmp_path / "studies" / "robust_game").mkdir(parents=True)
    shutil.copy(ROBUST_GAME / "ship_lever.sh", tmp_path / "studies" / "robust_game")
    lever = tmp_path / "runs" / "levers" / "budget"
    for algo in ("rddpg", "td3", "td3_dr"):
        model = lever / f"{algo}_1" / algo / "QuadTrack-v0_1"
        model.mkdir(parents=True)
        for file in ("QuadTrack-v0.zip", "evaluations.csv"):
            (model / file).write_text(algo)
        tag = "1_2" if algo == "rddpg" else f"{algo}_1_2"  # RDDPG, the lever's own, without its name
        (lever / f"wind_{tag}").mkdir()
        (lever / f"wind_{tag}" / "episodes.csv").write_text(algo)
    subprocess.run(["bash", "studies/robust_game/ship_lever.sh", "budget"], cwd=tmp_path, check=True)
    shipped = tmp_path / "studies" / "robust_game" / "tables" / "levers" / "budget"
    assert (shipped / "wind_episodes.csv").read_text() == "rddpg"
    for algo in ("td3", "td3_dr"):
        assert (shipped / algo / "wind_episodes.csv").read_text() == algo
        assert (shipped / algo / "QuadTrack-v0_1" / "QuadTrack-v0.zip").read_text() == algo


def test_time_to_fly_reads_shipped_runs_and_finds_the_first_flying_checkpoint(tmp_path: pathlib.Path) -> None:
    # the controller costs 100 / 110; at 50 000 steps no failure but 2.5x; at 75 000 2x and no failure
    (tmp_path / "controller.json").write_text('{"traj1": 100.0, "traj2": 110.0}')
    rows = [
        {"steps": steps, "bound": 0.2, "trajectory": t, "mean_cost": ratio * base, "failure_rate": failed,
         "wall_seconds": wall}
        for steps, ratio, failed, wall in ((25_000, 1.5, 0.1, 30.0), (50_000, 2.5, 0.0, 55.0),
                                           (75_000, 2.0, 0.0, 80.0), (100_000, 3.0, 0.0, 104.0))
        for t, base in (("traj1", 100.0), ("traj2", 110.0))
    ]  # fmt: skip
    shipped = tmp_path / "batched" / "td3_1"  # a shipped run: its curve beside its wall clock
    shipped.mkdir(parents=True)
    pd.DataFrame(rows).to_csv(shipped / "evaluations.csv", index=False)
    (shipped / "wall_seconds.txt").write_text("130.0\n")
    zoo = time_to_fly.run_folder(tmp_path, "batched", "rddpg", 2)  # a run as the zoo writes it
    zoo.mkdir(parents=True)
    pd.DataFrame(rows).assign(failure_rate=0.02).to_csv(zoo / "evaluations.csv", index=False)
    (tmp_path / "batched" / "rddpg_2" / "wall_seconds.txt").write_text("140.0\n")
    table = time_to_fly.report(tmp_path, tmp_path / "table.md").set_index("algo")
    assert table.loc["td3", "steps_to_fly"] == 75_000  # the first checkpoint within 2x without failure
    assert table.loc["td3", "wall_to_fly_s"] == 80.0
    assert table.loc["td3", "best_cost"] == pytest.approx((200.0 + 220.0) / 2)  # the lowest without failure
    assert table.loc["td3", "final_cost"] == pytest.approx((300.0 + 330.0) / 2)
    assert table.loc["td3", "run_wall_s"] == 130.0
    assert pd.isna(table.loc["rddpg", "steps_to_fly"])  # it failed 2 % of every checkpoint's episodes
    assert "Controller on the same episodes (+-0.2 N): 100.0 / 110.0." in (tmp_path / "table.md").read_text()
    # train and split print the table without writing the committed one
    (tmp_path / "table.md").unlink()
    assert time_to_fly.report(tmp_path, None).set_index("algo").equals(table)
    assert not (tmp_path / "table.md").exists()


def test_game_cycles_bins_episodes_by_steps_and_measures_the_relapse(tmp_path: pathlib.Path) -> None:
    # 50 000-step bins by the episodes' cumulative length: 100 episodes of 480 steps (48 000), 4 failed of
    # 100 steps and 2 full ones (49 360), one failed of 200 (49 560) and one of 440 that ends at 50 000
    # exactly: 108 episodes, 6 failed, in the bin (0, 50 000]; then 3 full ones (51 440) in (50 000, 100 000]
    lengths = [480] * 100 + [100] * 4 + [480] * 2 + [200, 440] + [480] * 3
    monitor = tmp_path / "0.monitor.csv"
    monitor.write_text('#{"t_start": 0}\nr,l,t\n' + "".join(f"-1.0,{n},0.1\n" for n in lengths))
    bins = game_cycles.run_bins(monitor)
    assert bins["steps"].tolist() == [50_000, 100_000]
    assert bins["episodes"].tolist() == [108, 3]
    assert bins["failure_rate"].iloc[0] == pytest.approx(6 / 108)
    assert bins["failure_rate"].iloc[1] == 0.0
    # the relapse counts only after the adversary starts (100 000 steps): 1.0 at 100k is not a low
    curve = pd.Series([0.0, 1.0, 0.05, 0.55, 0.30], index=[50_000, 100_000, 150_000, 200_000, 250_000])
    assert game_cycles.relapse(curve) == pytest.approx(0.5)
    falling = pd.Series([1.0, 0.6, 0.2, 0.0], index=[100_000, 150_000, 200_000, 250_000])
    assert game_cycles.relapse(falling) == 0.0
