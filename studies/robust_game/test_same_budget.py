"""The game study's section on the seven algorithms at one budget (``studies/robust_game/same_budget.py``).

Made-up study files in the levers' layout, whose numbers are hand-computed: each algorithm's folder holds
the controller and that algorithm, the controller is read once, and the claims are decided on these models.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import same_budget  # this folder's study module (pytest puts a test's folder on sys.path)

#: per seed, the cost of every protocol episode (constant, so a seed's mean is its value and its std 0)
PROTOCOL = {"rddpg": [100.0, 110.0, 120.0], "td3": [200.0, 220.0, 240.0]}
#: per seed, the failures of the fresh attacker's 4 episodes
ATTACK = {"rddpg": [0, 0, 1], "td3": [4, 3, 4]}
LABELS = {"rddpg": "rddpg_game", "td3": "td3_budget"}


def _protocol(algo: str) -> pd.DataFrame:
    rows = [
        {"trajectory": t, "policy": "controller", "model": 0, "episode": e, "cost": 50.0 + e, "failed": False}
        for t in ("traj1", "traj2")
        for e in range(4)
    ]
    rows += [
        {"trajectory": t, "policy": LABELS[algo], "model": m, "episode": e, "cost": cost, "failed": False}
        for t in ("traj1", "traj2")
        for m, cost in enumerate(PROTOCOL[algo])
        for e in range(4)
    ]
    return pd.DataFrame(rows)


def _attack(algo: str) -> pd.DataFrame:
    rows = [
        {"trajectory": "traj1", "attack": a, "policy": "controller", "model": 0, "episode": e, "cost": 40.0,
         "failed": False}
        for a in ("uniform", "td3")
        for e in range(4)
    ]  # fmt: skip
    rows += [
        {"trajectory": "traj1", "attack": "td3", "policy": LABELS[algo], "model": m, "episode": e,
         "cost": 900.0 if e < n_failed else 300.0, "failed": e < n_failed}
        for m, n_failed in enumerate(ATTACK[algo])
        for e in range(4)
    ]  # fmt: skip
    return pd.DataFrame(rows)


@pytest.fixture
def robustness(tmp_path: Path) -> Path:
    """``studies/robust_game/tables/`` with RDDPG's and TD3's folders: the protocol and the attacker."""
    for algo in PROTOCOL:
        folder = tmp_path / "levers" / same_budget.FOLDERS[algo]
        folder.mkdir(parents=True, exist_ok=True)
        _protocol(algo).to_csv(folder / "protocol_episodes.csv", index=False)
        _attack(algo).to_csv(folder / "attack_episodes.csv", index=False)
    return tmp_path


def test_each_algorithm_is_read_from_its_folder_and_the_controller_once(robustness: Path) -> None:
    result = same_budget.load_same_budget(robustness)
    assert result is not None
    protocol = result.episodes["protocol"]
    assert set(protocol["policy"]) == {"controller", "rddpg", "td3"}
    assert (protocol["policy"] == "controller").sum() == 8  # one file's controller, not two
    assert result.missing["protocol"] == ["td3_dr", "rarl", "prmdp", "nrmdp", "rdpg"]
    seeds = result.seeds.set_index(["algo", "trajectory"])
    assert seeds.loc[("rddpg", "traj1"), "mean_over_seeds"] == pytest.approx(110.0)
    assert seeds.loc[("td3", "traj2"), "mean_over_seeds"] == pytest.approx(220.0)
    per_seed = same_budget.protocol_per_seed(protocol)
    assert sorted(set(per_seed["seed"])) == [1, 2, 3]  # the files' model 0, 1, 2 are seeds 1, 2, 3


def test_the_claims_are_decided_on_these_models(robustness: Path) -> None:
    result = same_budget.load_same_budget(robustness)
    verdicts = {claim: verdict for claim, verdict, _ in result.claims}
    # RDDPG is below TD3 on both trajectories, but RARL, PR-MDP and NR-MDP are missing
    assert verdicts["lowest mean episode cost on both trajectories"] == "inconclusive"
    # 1 of 12 attacked episodes against 11 of 12, on 3 seeds each: every resample lies below zero
    claim = "the most robust learned policy under the worst force within its bound (0.1 N)"
    assert verdicts[claim] == "reproduced"
    table = result.tables["attack_0.1"]
    assert table.loc["RDDPG", "by seed"] == "0, 0, 25 %"
    assert table.loc["TD3", "failures under the attacker"] == "92 %"
    assert table.loc["RDDPG", "cost of the flown episodes"] == "300"  # the failed episodes' 900 left out


def test_the_section_names_what_is_not_measured(robustness: Path) -> None:
    text = "\n".join(same_budget.section(same_budget.load_same_budget(robustness)))
    missing = "Not measured yet, so not in the tables below: TD3: wind, attack_0.05, l2; TD3-DR: protocol,"
    assert missing in text
    assert "| RDDPG | 3 | 0 % | 110.0 [" in text
    assert "| controller |  | 0 % | 51.5 | 51.5 |" in text


def test_a_file_with_two_learned_policies_is_refused_by_name(robustness: Path) -> None:
    path = robustness / "levers" / same_budget.FOLDERS["td3"] / "protocol_episodes.csv"
    mixed = pd.concat([_protocol("td3"), _protocol("rddpg")])
    mixed.to_csv(path, index=False)
    with pytest.raises(ValueError, match=r"episodes.csv holds the policies \['td3_budget', 'rddpg_game'\]"):
        same_budget.load_same_budget(robustness)


def test_no_levers_no_section(tmp_path: Path) -> None:
    assert same_budget.load_same_budget(tmp_path) is None
    assert same_budget.load_same_budget(None) is None


def test_the_l2_gain_counts_crashed_runs_apart() -> None:
    summary = pd.DataFrame(
        {
            "policy": ["controller", "rddpg", "rddpg", "rddpg"],
            "attack_gain": [6.0, 8.0, 12.0, np.nan],
            "attack_crashed": [False, False, False, True],
        }
    )
    table = same_budget.l2_table(summary, eta=10.0)
    assert table.loc["RDDPG"].to_dict() == {
        "runs crashed": "1 of 3",
        "gain of the flown runs": "8.0, 12.0",
        "mean": "10.0",
        "flown runs within eta = 10": "1 of 2",
    }


def test_the_best_checkpoint_failed_no_episode_and_settling_is_within_ten_percent(tmp_path: Path) -> None:
    # the lowest checkpoint (150) failed 10 % of its episodes: the best is the lowest that failed none
    rows = [
        {"steps": steps, "bound": bound, "trajectory": t, "mean_cost": cost + 1000 * (bound == 0.0),
         "failure_rate": failed}
        for steps, cost, failed in ((100_000, 150.0, 0.1), (200_000, 200.0, 0.0), (300_000, 210.0, 0.0))
        for bound in (0.0, 0.2)
        for t in ("traj1", "traj2")
    ]  # fmt: skip
    for seed, last in ((1, 210.0), (2, 300.0)):
        run = tmp_path / "levers" / same_budget.LEVERS["rddpg"] / "rddpg" / f"QuadTrack-v0_{seed}"
        run.mkdir(parents=True)
        curve = pd.DataFrame(rows)
        curve.loc[curve["steps"] == 300_000, "mean_cost"] = last
        curve.to_csv(run / "evaluations.csv", index=False)
    best, ratio = same_budget.best_checkpoint(same_budget.protocol_curve(run / "evaluations.csv"))
    assert (best, ratio) == (200_000, pytest.approx(1.5))
    table = same_budget.settling_table(tmp_path / "levers")
    settling = {"final / best, by seed": "1.05, 1.50", "seeds that settle": "1 of 2"}
    assert table.loc["RDDPG"].to_dict() == settling


def test_the_wind_claim_counts_the_persistent_forces_and_leaves_the_iid_out(robustness: Path) -> None:
    # RDDPG fails every i.i.d. episode and none of the persistent ones, TD3 the reverse: the i.i.d. one is
    # not a persistent force, so RDDPG fails fewest
    for algo, iid_failed in (("rddpg", True), ("td3", False)):
        rows = [
            {"trajectory": "traj1", "condition": c, "bound": 0.1, "policy": LABELS[algo], "model": m,
             "episode": 0, "cost": 100.0, "failed": iid_failed == (c == "iid")}
            for c in ("iid", "constant", "sine 0.5 Hz")
            for m in range(3)
        ]  # fmt: skip
        folder = robustness / "levers" / same_budget.FOLDERS[algo]
        pd.DataFrame(rows).to_csv(folder / "wind_episodes.csv", index=False)
    result = same_budget.load_same_budget(robustness)
    verdicts = {claim: (verdict, numbers) for claim, verdict, numbers in result.claims}
    verdict, numbers = verdicts[next(c for c in verdicts if "forces that persist" in c)]
    assert verdict == "reproduced" and numbers.startswith("RDDPG 0 % vs TD3 100 % failed (3 / 3 seeds)")


def test_the_third_claim_pools_every_attacker_per_seed_on_the_policies_all_met(robustness: Path) -> None:
    # the held-out attacker's failures of 4 episodes per seed; PR-MDP met only the held-out one
    heldout = {"rddpg_game": [1, 0, 0], "td3_budget": [0, 4, 4], "prmdp_budget": [0, 0, 0]}
    rows = [
        {"trajectory": "traj1", "attack": "td3", "policy": label, "model": m, "episode": e, "cost": 300.0,
         "failed": e < n_failed}
        for label, failures in heldout.items()
        for m, n_failed in enumerate(failures)
        for e in range(4)
    ]  # fmt: skip
    file = robustness / same_budget.HELDOUT["heldout"][0]
    file.parent.mkdir()
    pd.DataFrame(rows).to_csv(file, index=False)
    result = same_budget.load_same_budget(robustness)
    verdicts = {claim: (verdict, numbers) for claim, verdict, numbers in result.claims}
    # alone, the held-out attacker decides nothing: TD3's seed 1 survives it, RDDPG's does not
    assert verdicts["the same, against a held-out attacker (another attacker seed)"][0] == "inconclusive"
    # pooled per seed over 8 episodes: RDDPG 1/8, 0, 1/8 against TD3 4/8, 7/8, 8/8; PR-MDP left out
    verdict, numbers = verdicts["the same, over both attackers (2 attacker seeds per model)"]
    assert verdict == "reproduced"
    assert numbers.startswith("RDDPG 8 % vs TD3 79 % failed (3 / 3 seeds): [")
    assert "PR-MDP" not in numbers
    # a third attacker: RDDPG fails none, TD3 4, 4, 0 of 4; per seed over 12 episodes 1, 0, 1 against 8, 11, 8
    third = pd.DataFrame(rows)
    third = third[third["policy"] != "prmdp_budget"]
    third["failed"] = [e < n for n in (0, 0, 0, 4, 4, 0) for e in range(4)]
    file = robustness / same_budget.HELDOUT["heldout_2"][0]
    file.parent.mkdir()
    third.to_csv(file, index=False)
    result = same_budget.load_same_budget(robustness)
    verdicts = {claim: (verdict, numbers) for claim, verdict, numbers in result.claims}
    assert "the same, against a third attacker (attacker seed 2)" in verdicts
    verdict, numbers = verdicts["the same, over all 3 attackers (3 attacker seeds per model)"]
    assert verdict == "reproduced" and numbers.startswith("RDDPG 6 % vs TD3 75 % failed (3 / 3 seeds)")
    assert result.tables["heldout_2"].loc["TD3", "by seed"] == "100, 100, 0 %"
