"""The eta study's page (``studies/eta_tuning/eta_page.py``): its sentences follow its numbers."""

from __future__ import annotations

import json
from pathlib import Path

import eta_page  # this folder's study module (pytest puts a test's folder on sys.path)
import optuna
import pandas as pd

RECORD = {
    "n_timesteps": 75_000,
    "recipe_n_timesteps": 300_000,
    "eval_episodes": 12,
    "eval_bound": 0.25,
    "seeds": [3],
    "distributions": {
        "eta": json.loads(
            optuna.distributions.distribution_to_json(
                optuna.distributions.FloatDistribution(0.5, 50.0, log=True)
            )
        )
    },
}


def _eta_study(folder: Path, tuned: float, eta10: float, eta5: float) -> Path:
    """A made-up eta study: 3 trials, the protocol's means per group (both trajectories alike)."""
    folder.mkdir(parents=True)
    pd.DataFrame(
        {"number": [0, 1, 2], "eval_cost": [300.0, 250.0, 900.0], "state": ["COMPLETE", "COMPLETE", "PRUNED"],
         "params_eta": [2.0, 3.0, 40.0]}
    ).to_csv(folder / "trials.csv", index=False)  # fmt: skip
    (folder / "best_trial.txt").write_text("trial 1 (eta = 3)\n")
    (folder / "study.json").write_text(json.dumps(RECORD))
    (folder / "benchmark" / "protocol").mkdir(parents=True)
    groups = {"controller": (1, tuned / 2), "tuned": (1, tuned), "eta10": (3, eta10), "eta5": (3, eta5)}
    summary, seeds = [], []
    for trajectory in ("traj1", "traj2"):
        for policy, (models, mean) in groups.items():
            summary.append([trajectory, policy, models, 500 * models, mean, 10.0, 0.0])
            seeds.append(
                [trajectory, policy, models, mean, 0.0 if models == 1 else 20.0, mean - 30, mean + 30]
            )
    pd.DataFrame(
        summary, columns=["trajectory", "policy", "n_models", "n_episodes", "mean", "std", "failure_rate"]
    ).to_csv(folder / "benchmark" / "protocol" / "summary.csv", index=False)
    pd.DataFrame(
        seeds,
        columns=["trajectory", "policy", "n_seeds", "mean_over_seeds", "std_over_seeds", "ci_low", "ci_high"],
    ).to_csv(folder / "benchmark" / "protocol" / "seeds.csv", index=False)
    return folder


def _eta_text(folder: Path) -> str:
    return "\n".join(eta_page.eta_lines(eta_page.eta_study(folder), {}))


def test_the_eta_sentences_are_read_from_the_study_and_follow_the_sign(tmp_path: Path) -> None:
    # the best trial 200 below eta = 10 (outside its interval over seeds), 10 above eta = 5 (inside)
    text = _eta_text(_eta_study(tmp_path / "edge", tuned=200.0, eta10=400.0, eta5=190.0))
    assert "3 trials (2 complete, 1 pruned) over eta (log-uniform on [0.5, 50])" in text
    assert "75 000 steps a trial" in text and "of 12 episodes under uniform +-0.25 N" in text
    assert "(500 episodes per trajectory, common random numbers)" in text
    assert "is 200: +200 against eta = 10 and -10 against the recipe's eta = 5" in text
    assert (
        "It is one seed at 0.25x the recipe's budget, chosen from 3 trials on 12 episodes, so its edge over "
        "eta = 10 is the finding, not its rank against eta = 5." in text
    )

    # reversed: the best trial 200 above eta = 10, and 10 below eta = 5
    text = _eta_text(_eta_study(tmp_path / "deficit", tuned=600.0, eta10=400.0, eta5=610.0))
    assert "is 600: -200 against eta = 10 and +10 against the recipe's eta = 5" in text
    assert "so its deficit against eta = 10 is the finding, not its rank against eta = 5." in text
    assert "its edge over" not in text

    # both far: both are findings, each with its own sign
    text = _eta_text(_eta_study(tmp_path / "both", tuned=300.0, eta10=500.0, eta5=100.0))
    assert "so its edge over eta = 10 and its deficit against eta = 5 are the findings." in text
    # both near: neither is
    text = _eta_text(_eta_study(tmp_path / "near", tuned=300.0, eta10=310.0, eta5=290.0))
    assert "so its rank against eta = 10 and eta = 5 is no finding." in text


def test_the_eta_comparison_is_untested_without_seeds_to_bound_it(tmp_path: Path) -> None:
    folder = _eta_study(tmp_path / "eta", tuned=200.0, eta10=400.0, eta5=190.0)
    (folder / "benchmark" / "protocol" / "seeds.csv").unlink()
    study = eta_page.eta_study(folder)
    comparison = eta_page.eta_comparison(study)
    assert comparison["outside"].isna().all() and list(comparison["difference"]) == [200.0, -10.0]
    assert "Against eta = 10 and eta = 5 it is not tested" in eta_page.eta_verdict(study, comparison)


def test_eta_section_lists_the_trials_and_the_protocol_per_group(tmp_path: Path) -> None:
    pd.DataFrame(
        {
            "number": [0, 1],
            "eval_cost": [254.2, 610.0],
            "state": ["COMPLETE", "PRUNED"],
            "params_eta": [6.82, 40.0],
            "params_noise_std": [0.374, 0.1],
        }
    ).to_csv(tmp_path / "trials.csv", index=False)
    (tmp_path / "benchmark" / "protocol").mkdir(parents=True)
    rows = [
        (t, p, n, m, 0.0 if p != "eta10" else 0.02)
        for t in ("traj1", "traj2")
        for p, n, m in (("controller", 1, 108.0), ("tuned", 1, 150.0), ("eta10", 3, 400.0))
    ]
    frame = pd.DataFrame(rows, columns=["trajectory", "policy", "n_models", "mean", "failure_rate"])
    frame.assign(std=10.0).to_csv(tmp_path / "benchmark" / "protocol" / "summary.csv", index=False)

    section = "\n".join(eta_page.eta_lines(eta_page.eta_study(tmp_path), {}))
    assert "2 trials (1 complete, 1 pruned)" in section
    assert "| 0 | COMPLETE | 6.820 | 0.374 | 254.2 |" in section
    assert "| RDDPG, eta = 10 (the paper's) | 3 | 400.0 ± 10.0 (2.0 %) | 400.0 ± 10.0 (2.0 %) |" in section
    assert "nominal" not in section.split("On the protocol")[-1]  # no nominal table without its file
