"""``make results``: the results page's numbers, its sentences and its sections, on made-up stored results.

The numbers are checked against hand-computed values (a pooled std of five episodes, Welch's test where its
degrees of freedom are 2 and its p-value has a closed form); the sentences that state a comparison against
made-up studies whose comparison is reversed.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
import pytest

from sb3_robust import reproduce, results
from sb3_robust.results import compute, sections
from sb3_robust.zoo import study as zoo_study

#: per-seed mean episode cost under +-0.2 N (both trajectories alike); RDDPG lowest, clearly
MEANS = {
    "rddpg": [100.0, 102.0, 104.0],
    "td3": [200.0, 210.0, 220.0],
    "rarl": [150.0, 160.0, 170.0],
    "prmdp": [300.0, 310.0, 290.0],
    "nrmdp": [250.0, 260.0, 240.0],
}
STDS = {"rddpg": 10.0, "td3": 30.0, "rarl": 20.0, "prmdp": 40.0, "nrmdp": 35.0, "td3_dr": 25.0, "rdpg": 15.0}


def _per_seed(means: dict[str, list[float]], stds: dict[str, float]) -> pd.DataFrame:
    rows = [
        {
            "algo": algo,
            "seed": seed,
            "condition": condition,
            "trajectory": trajectory,
            "mean": mean,
            "std": stds[algo] + seed,
            "median": mean,
            "failure_rate": 0.0,
            "n_episodes": 500,
            "source": "study",
            "run": f"/nonexistent/{algo}_{seed}",
            "train_wall_s": 240.0,
        }
        for algo, values in means.items()
        for seed, mean in enumerate(values, start=1)
        for condition in ("uniform 0.2 N", "nominal")
        for trajectory in ("traj1", "traj2")
    ]
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------------------------------


def test_across_seeds_and_the_difference_over_seeds() -> None:
    per_seed = _per_seed(MEANS, STDS)
    summary = results.across_seeds(per_seed)
    row = summary[(summary["algo"] == "rddpg") & (summary["condition"] == "uniform 0.2 N")].iloc[0]
    assert row["mean_over_seeds"] == pytest.approx(102.0) and row["std_over_seeds"] == pytest.approx(2.0)
    assert 100.0 <= row["ci_low"] < 102.0 < row["ci_high"] <= 104.0  # a bootstrap over the 3 seeds' means

    diffs = results.differences(per_seed)
    td3 = diffs[(diffs["baseline"] == "td3") & (diffs["condition"] == "uniform 0.2 N")].iloc[0]
    assert td3["difference"] == pytest.approx(102.0 - 210.0)
    # every resample's difference lies between the extremes of the seeds: 100 - 220 and 104 - 200
    assert -120.0 <= td3["ci_low"] < td3["difference"] < td3["ci_high"] <= -96.0
    assert set(diffs["baseline"]) == {"td3", "rarl", "prmdp", "nrmdp"}


def test_one_seed_has_no_spread_and_no_interval() -> None:
    summary = results.across_seeds(_per_seed({"rddpg": [100.0]}, STDS))
    assert (summary["seeds"] == 1).all() and summary["mean_over_seeds"].eq(100.0).all()
    assert summary[["std_over_seeds", "ci_low", "ci_high"]].isna().all().all()


def test_welch_p_over_seeds_equals_its_closed_form() -> None:
    # two seeds each, equal variances (2): t = (1 - 5) / sqrt(2/2 + 2/2) = -2 sqrt(2) on 2 degrees of
    # freedom, where the t distribution's CDF is 1/2 + t / (2 sqrt(2 + t^2)): p = 1 - 2 sqrt(2)/sqrt(10)
    diffs = results.differences(_per_seed({"rddpg": [0.0, 2.0], "td3": [4.0, 6.0]}, STDS))
    row = diffs[diffs["condition"] == "nominal"].iloc[0]
    assert row["difference"] == pytest.approx(-4.0)
    assert row["welch_p"] == pytest.approx(1 - 2 / math.sqrt(5), rel=1e-9)
    # the bootstrap interval of the difference: each side's resampled mean is 0, 1 or 2 (4, 5 or 6), so
    # the difference lies in [-6, -2]; with 10 000 resamples both extremes (probability 1/16 each) are
    # beyond the 2.5 % and 97.5 % points
    assert (row["ci_low"], row["ci_high"]) == (-6.0, -2.0)


def test_pooled_mean_std_and_failures_are_those_of_all_episodes() -> None:
    # seed 1: 1, 2, 3 (the third failed); seed 2: 5, 9 (the second failed). Over the five: mean 4,
    # squared deviations 9 + 4 + 1 + 1 + 25 = 40, std sqrt(40 / 4), 2 failures of 5
    episodes = pd.DataFrame(
        {
            "algo": "td3",
            "seed": [1, 1, 1, 2, 2],
            "condition": "nominal",
            "trajectory": "traj1",
            "cost": [1.0, 2.0, 3.0, 5.0, 9.0],
            "failed": [False, False, True, False, True],
        }
    )
    row = results.pooled(episodes).iloc[0]
    assert (row["seeds"], row["episodes"], row["failed"]) == (2, 5, 2)
    assert row["mean"] == pytest.approx(4.0) and row["std"] == pytest.approx(math.sqrt(10.0))
    assert row["failure_rate"] == pytest.approx(0.4)


def test_claims_reproduced_not_reproduced_and_inconclusive() -> None:
    reproduced = results.claim_verdict(results.differences(_per_seed(MEANS, STDS), "mean"))
    assert reproduced[0] == "reproduced"
    assert "traj1: RDDPG 102.0 vs TD3 210.0, difference -108.0" in reproduced[1]
    assert results.claim_verdict(results.differences(_per_seed(MEANS, STDS), "std"))[0] == "reproduced"

    # one baseline clearly lower than RDDPG: refuted, whatever the others do
    lower = {**MEANS, "rarl": [60.0, 62.0, 64.0]}
    verdict, numbers = results.claim_verdict(results.differences(_per_seed(lower, STDS), "mean"))
    assert verdict == "not reproduced" and "vs RARL 62.0, difference +40.0" in numbers
    # overlapping seeds: the interval contains zero
    overlap = {**MEANS, "td3": [95.0, 105.0, 112.0]}
    assert results.claim_verdict(results.differences(_per_seed(overlap, STDS), "mean"))[0] == "inconclusive"
    # a paper baseline missing: not a confirmation
    missing = {k: v for k, v in MEANS.items() if k != "nrmdp"}
    verdict, numbers = results.claim_verdict(results.differences(_per_seed(missing, STDS), "mean"))
    assert verdict == "inconclusive" and numbers.endswith("missing: NR-MDP")
    # one seed each: no interval, no verdict
    single = {k: v[:1] for k, v in MEANS.items()}
    assert results.claim_verdict(results.differences(_per_seed(single, STDS), "mean"))[0] == "inconclusive"
    # extra algorithms (TD3-DR, RDPG) are compared but do not decide the paper's claims
    extra = {**MEANS, "td3_dr": [50.0, 51.0, 52.0]}
    assert results.claim_verdict(results.differences(_per_seed(extra, STDS), "mean"))[0] == "reproduced"
    # without RDDPG there is nothing to compare
    assert results.differences(_per_seed({"td3": MEANS["td3"]}, STDS)).empty


# ---------------------------------------------------------------------------------------------------
# The page from a stored study
# ---------------------------------------------------------------------------------------------------


def _stored_study(folder: Path, means: dict[str, list[float]]) -> str:
    """A journal study as ``make reproduce`` leaves it, with run folders holding the benchmark's files."""
    folder.mkdir(parents=True)
    path = str(folder / "study.log")
    stored = optuna.create_study(study_name=reproduce.STUDY_NAME, storage=zoo_study.make_storage(path))
    rng = np.random.default_rng(1)
    for algo, values in means.items():
        for seed, mean in enumerate(values, start=1):
            run = folder / f"{algo}_{seed}" / algo / "QuadTrack-v0_1"
            summary = []
            for sub, condition in reproduce.CONDITIONS.items():
                (run / "benchmark" / sub).mkdir(parents=True)
                episodes = []
                for trajectory in ("traj1", "traj2"):
                    cost = rng.normal(mean if sub == "protocol" else mean / 5, STDS[algo], 20)
                    episodes.append(pd.DataFrame({"trajectory": trajectory, "cost": cost, "failed": False}))
                    summary.append(
                        {
                            "condition": condition,
                            "trajectory": trajectory,
                            "mean": float(cost.mean()),
                            "std": float(cost.std(ddof=1)),
                            "median": float(np.median(cost)),
                            "failure_rate": 0.0,
                            "n_episodes": len(cost),
                        }
                    )
                pd.concat(episodes).to_csv(run / "benchmark" / sub / "episodes.csv", index=False)
            curve = [
                {
                    "steps": s,
                    "seconds": s / 1000,
                    "bound": b,
                    "trajectory": tr,
                    "mean_cost": mean * 3e5 / s,
                    "median_cost": mean,
                    "failure_rate": 0.0,
                }
                for s in (1e5, 2e5, 3e5)
                for b in (0.0, 0.2)
                for tr in ("traj1", "traj2")
            ]
            pd.DataFrame(curve).to_csv(run / "evaluations.csv", index=False)
            trial = optuna.trial.create_trial(
                params={"algo": algo, "seed": seed},
                distributions={
                    "algo": optuna.distributions.CategoricalDistribution(list(reproduce.ALGORITHMS)),
                    "seed": optuna.distributions.CategoricalDistribution(list(reproduce.SEEDS)),
                },
                value=mean,
                user_attrs={
                    "run": str(run),
                    "summary": summary,
                    "n_timesteps": None,
                    "episodes": 500,
                    "train_wall_s": 240.0,
                    "eval_wall_s": 60.0,
                    "model": "best_model.zip",
                },
            )
            stored.add_trial(trial)
    return path


def _argv(tmp_path: Path, storage: str) -> list[str]:
    none = str(tmp_path / "none")
    return [
        "--storage", storage, "--shipped", none, "--page", str(tmp_path / "docs" / "guide" / "results.md"),
        "--figures", str(tmp_path / "docs" / "_static" / "results"), "--no-controller",
        "--robustness", none,
    ]  # fmt: skip


def test_results_page_from_a_stored_study(tmp_path: Path) -> None:
    storage = _stored_study(tmp_path / "runs", MEANS)
    page, figures = tmp_path / "docs" / "guide" / "results.md", tmp_path / "docs" / "_static" / "results"
    page.parent.mkdir(parents=True)
    assert results.main(_argv(tmp_path, storage)) == 0
    text = page.read_text()
    # 5 of 7 algorithms, 3 of 5 seeds: the page says so plainly
    assert "**The full grid is not complete**: 15 of 35" in text and "TD3-DR: none" in text
    assert "RDDPG: study seeds 1, 2, 3" in text
    # the pooled table counts the episodes the files hold (20 per trajectory and seed)
    assert "(20 per trajectory and seed, common random numbers)" in text
    assert "| uniform 0.2 N | traj1 | RDDPG | 3 | 60 |" in text
    claims = {
        line.split("|")[1].strip(): line.split("|")[2].strip()
        for line in text.splitlines()
        if line.startswith("| lowest") or line.startswith("| smallest")
    }
    assert claims == {
        "lowest mean episode cost on both trajectories": "**reproduced**",
        "smallest std of the episode cost on both trajectories": "**reproduced**",
    }
    for name in ("costs.png", "seeds.png", "curves.png"):
        assert (figures / name).is_file() and f"(../_static/results/{name})" in text
    assert "Not run yet. `make robustness` runs the studies" in text  # no output: said, not hidden
    assert "| TD3 | 3 | 5.0 |" in text  # time to a policy: 300 000 steps at 1000 per second

    # the full grid: the warning goes
    full = {algo: [100.0 + 10 * k + s for s in range(5)] for k, algo in enumerate(reproduce.ALGORITHMS)}
    assert results.main(_argv(tmp_path, _stored_study(tmp_path / "full", full))) == 0
    assert "is not complete" not in page.read_text()


def test_a_new_section_is_one_function_in_the_list(tmp_path: Path) -> None:
    per_seed = _per_seed(MEANS, STDS)
    numbers = results.compute_results(per_seed, pd.DataFrame())
    assert numbers.pooled.empty  # the runs' episode files do not exist: no pooled table, said on the page

    def rows_of_the_lead(numbers: results.Results, figures: dict) -> list[str]:
        return ["\n## New robustness rows\n", f"{len(numbers.seeds)} rows across seeds.\n"]

    text = results.render(numbers, {"seeds": Path("seeds.png")}, (*results.SECTIONS[:3], rows_of_the_lead))
    assert text.endswith("\n## New robustness rows\n\n20 rows across seeds.\n")
    assert (
        "Without their per-episode files, and so left out of this table: TD3 seed 1, TD3 seed 2, TD3" in text
    )
    assert "No per-episode file" in text


# ---------------------------------------------------------------------------------------------------
# Failure rates
# ---------------------------------------------------------------------------------------------------


def test_a_failure_rate_that_is_not_zero_never_reads_as_zero() -> None:
    from sb3_robust.evaluation.report import percent

    assert [percent(r) for r in (0.0, 1 / 2500, 0.002, 0.168, 2499 / 2500, 1.0)] == [
        "0.0%", "0.04%", "0.2%", "16.8%", "99.96%", "100.0%",
    ]  # fmt: skip
    # on the page: 1 failed episode of 2500 (TD3 under forces, seed 4 of 5)
    per_seed = _per_seed({"rddpg": [100.0, 102.0], "td3": [200.0, 210.0]}, STDS)
    episodes = pd.DataFrame(
        {"algo": "td3", "seed": np.repeat([1, 2, 3, 4, 5], 500), "condition": "uniform 0.2 N",
         "trajectory": "traj1", "cost": 200.0, "failed": np.arange(2500) == 1700}
    )  # fmt: skip
    numbers = dataclasses.replace(
        results.compute_results(per_seed, pd.DataFrame()), episodes=episodes, pooled=results.pooled(episodes)
    )
    table = "\n".join(sections.paper_figure(numbers, {}))
    assert "| uniform 0.2 N | traj1 | TD3 | 5 | 2500 | 200.0 ± 0.0 | 0.04% | n/a |" in table


def test_the_mismatch_table_gives_its_worst_failure_rate_in_percent(tmp_path: Path) -> None:
    (tmp_path / "mismatch").mkdir()
    pd.DataFrame(
        {"trajectory": ["traj1", "traj1"], "policy": ["td3", "td3_dr"], "mean_over_grid": [170.0, 81.0],
         "worst_mean": [2400.0, 428.5], "worst_at": ["mass_scale=1.3, kf_scale=0.7"] * 2,
         "worst_failure_rate": [0.224, 0.004]}
    ).to_csv(tmp_path / "mismatch" / "worst_case.csv", index=False)  # fmt: skip
    table = results.robustness_tables(tmp_path)["mismatch"]
    assert list(table["worst_failure_rate"]) == ["22.4 %", "0.4 %"]


def test_the_trials_listing_is_kept_beside_the_shipped_models(tmp_path: Path) -> None:
    # the study's journal lives in the git-ignored runs/: a page made without it lists the kept trials
    storage = _stored_study(tmp_path / "runs", MEANS)
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    _, trials = results.load_per_seed(results.data.study_trials(storage, reproduce.STUDY_NAME), shipped)
    kept = results.kept_trials(trials, shipped)
    assert (shipped / "reproduce_trials.csv").is_file() and len(kept) == 15
    read_back = results.kept_trials(pd.DataFrame(), shipped)
    pd.testing.assert_frame_equal(read_back, kept, check_dtype=False)
    # a record without the evaluation's time says so, rather than reading 0 min
    numbers = results.compute_results(_per_seed(MEANS, STDS), read_back.assign(eval_min=np.nan))
    text = "\n".join(sections.study_trials(numbers, {}))
    assert "took 1.0 h of training (the evaluation time is not in `reproduce_trials.csv`)" in text


def test_precision_beside_robustness_divides_by_the_controller_and_names_the_worst_seed(
    tmp_path: Path,
) -> None:
    """The ratios are the mean over trajectories of cost / the controller's; the failures pool the seeds."""
    forces, nominal = compute.FORCES, compute.NOMINAL
    rows = [
        ("rddpg", forces, "traj1", 200.0), ("rddpg", forces, "traj2", 330.0),
        ("rddpg", nominal, "traj1", 30.0), ("rddpg", nominal, "traj2", 60.0),
    ]  # fmt: skip
    pooled = pd.DataFrame(rows, columns=["algo", "condition", "trajectory", "mean"])
    controller = {(forces, "traj1"): 100.0, (forces, "traj2"): 110.0, (nominal, "traj1"): 10.0,
                  (nominal, "traj2"): 20.0}  # fmt: skip
    (tmp_path / "attack_0.1").mkdir()
    attack = [("td3", "rddpg", m, e, m == 1 and e == 0) for m in (0, 1) for e in range(4)]
    attack += [("uniform", "rddpg", 0, 0, True)]  # i.i.d. episodes are not the attacker's
    pd.DataFrame(attack, columns=["attack", "policy", "model", "episode", "failed"]).assign(cost=1.0).to_csv(
        tmp_path / "attack_0.1" / "episodes.csv", index=False
    )
    (tmp_path / "wind").mkdir()
    wind = [("steady", "rddpg", 0, False, 300.0), ("gust", "rddpg", 0, True, 900.0)]
    wind += [("steady", "controller", 0, False, 100.0)]
    pd.DataFrame(wind, columns=["condition", "policy", "model", "failed", "cost"]).to_csv(
        tmp_path / "wind" / "episodes.csv", index=False
    )
    table = compute.precision_and_robustness(pooled, controller, tmp_path)
    assert table.loc["RDDPG", "+-0.2 N: cost / controller's"] == "2.50x"  # (2 + 3) / 2
    assert table.loc["RDDPG", "nominal: cost / controller's"] == "3.00x"  # (3 + 3) / 2
    assert table.loc["RDDPG", "attacker at 0.1 N: failed"] == "12 % (worst seed 25 %)"  # 1 of 8, 1 of 4
    assert table.loc["RDDPG", "wind at 0.1 N: failed"] == "50 %"  # one model: no worst seed
    assert table.loc["RDDPG", "wind: flown cost"] == "300"  # the failed episode's 900 left out
    assert table.loc["controller", "+-0.2 N: cost / controller's"] == "1.00x"
    assert table.loc["controller", "attacker at 0.1 N: failed"] == "not run"
