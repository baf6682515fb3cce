r"""The eta study's page: RDDPG's eta and exploration scales tuned by Optuna on top of the recipe.

Reads what ``eta_tuning.py --report`` wrote (``studies/eta_tuning/results/``: the trials, Optuna's plots,
the study's record and the protocol on its best trial beside eta = 10 and the recipe's eta = 5) and writes
``docs/studies/eta_tuning.md`` with its figures in ``docs/_static/eta_tuning/``:

    python studies/eta_tuning/eta_page.py
"""

from __future__ import annotations

import argparse
import json
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from optuna.distributions import json_to_distribution

from sb3_robust.evaluation.report import percent
from sb3_robust.reproduce import CONDITIONS
from sb3_robust.results.compute import TRAJECTORIES
from sb3_robust.results.sections import _count, _f, _table

REPO = Path(__file__).resolve().parents[2]
Figures = dict[str, Path]


def _steps(n: float) -> str:
    """``150 000``: thousands apart by a space, as the page writes them."""
    return f"{int(n):,}".replace(",", " ")


# ---------------------------------------------------------------------------------------------------
# The study's numbers
# ---------------------------------------------------------------------------------------------------

#: the groups of the study's protocol (eta_tuning.py --report), in the page's order
ETA_GROUPS = {
    "controller": "controller",
    "tuned": "RDDPG, the study's best trial",
    "eta10": "RDDPG, eta = 10 (the paper's)",
    "eta5": "RDDPG, eta = 5 (the recipe, shipped)",
}


@dataclass
class EtaStudy:
    """The eta study's folder, read: its trials, its record, and the protocol on its best trial."""

    folder: Path
    trials: pd.DataFrame
    best: str
    #: ``study.json``: the budget, evaluation and search space the study ran with ({} when absent)
    record: dict[str, Any]
    #: per benchmark folder (``protocol``, ``nominal``): the benchmark's summary, and its per-seed table
    summaries: dict[str, pd.DataFrame] = field(default_factory=dict)
    seeds: dict[str, pd.DataFrame] = field(default_factory=dict)
    #: Optuna's plots present in the folder (``history``, ``importances``)
    figures: list[str] = field(default_factory=list)


def eta_study(folder: Path | None) -> EtaStudy | None:
    """The eta study in ``folder``; None when ``eta_tuning.py --report`` has not written it."""
    if folder is None or not (folder / "trials.csv").is_file():
        return None
    best = folder / "best_trial.txt"
    record = folder / "study.json"
    study = EtaStudy(
        folder=folder,
        trials=pd.read_csv(folder / "trials.csv"),
        best=best.read_text().strip() if best.is_file() else "",
        record=json.loads(record.read_text()) if record.is_file() else {},
        figures=[n for n in ("history", "importances") if (folder / f"{n}.png").is_file()],
    )
    for condition in CONDITIONS:
        for table, target in (("summary", study.summaries), ("seeds", study.seeds)):
            path = folder / "benchmark" / condition / f"{table}.csv"
            if path.is_file():
                target[condition] = pd.read_csv(path)
    return study


def eta_comparison(study: EtaStudy, condition: str = "protocol") -> pd.DataFrame:
    """The best trial against each other RDDPG group: the difference, and whether it is a finding.

    ``difference`` is the group's mean cost minus the best trial's, over both trajectories (positive: the
    best trial is lower). It is a finding (``outside``) where the best trial's mean lies outside the
    group's 95 % bootstrap interval over its seeds on every trajectory; ``outside`` is None where the
    group has fewer than 2 seeds or no per-seed table.
    """
    summary = study.summaries.get(condition)
    columns = ["group", "difference", "outside"]
    if summary is None or "tuned" not in set(summary["policy"]):
        return pd.DataFrame(columns=columns)
    means = summary.groupby("policy")["mean"].mean()
    tuned = summary[summary["policy"] == "tuned"].set_index("trajectory")["mean"]
    seeds = study.seeds.get(condition)
    rows = []
    for group in [g for g in ("eta10", "eta5") if g in means.index]:
        outside = None
        if seeds is not None:
            mine = seeds[seeds["policy"] == group].set_index("trajectory")
            if len(mine) and (mine["n_seeds"] >= 2).all():
                low, high = mine["ci_low"], mine["ci_high"]
                outside = bool(((tuned[mine.index] < low) | (tuned[mine.index] > high)).all())
        rows.append({"group": group, "difference": means[group] - means["tuned"], "outside": outside})
    return pd.DataFrame(rows, columns=columns)


# ---------------------------------------------------------------------------------------------------
# The study's Markdown
# ---------------------------------------------------------------------------------------------------

#: how the comparison sentences name the eta study's groups
ETA_LABELS = {"eta10": "eta = 10", "eta5": "eta = 5"}
ETA_AGAINST = {"eta10": "eta = 10", "eta5": "the recipe's eta = 5"}


def _search_space(record: dict[str, Any], parameter: str) -> str:
    """``log-uniform on [1, 100]``, from the study's distribution of ``parameter``."""
    distribution = json_to_distribution(json.dumps(record["distributions"][parameter]))
    kind = "log-uniform" if getattr(distribution, "log", False) else "uniform"
    return f"{kind} on [{distribution.low:g}, {distribution.high:g}]"


def _eta_study_sentence(study: EtaStudy) -> str:
    trials, record = study.trials, study.record
    done, pruned = int((trials["state"] == "COMPLETE").sum()), int((trials["state"] == "PRUNED").sum())
    if record:
        space = f"eta ({_search_space(record, 'eta')})"
        how = (
            f"`python -m sb3_robust.train --algo rddpg -optimize --search-space exploration`, "
            f"{_steps(record['n_timesteps'])} steps a trial, scored by rl-zoo3 at its end on the mean paper "
            f"cost of {record['eval_episodes']} episodes under uniform +-{record['eval_bound']:g} N, which "
            "SB3's Monitor records below the training reward; `studies/eta_tuning/eta_tuning.py` holds the "
            "command"
        )
    else:
        space = "eta"
        how = (
            "`studies/eta_tuning/eta_tuning.py` holds the command; the folder has no `study.json` with its "
            "budget"
        )
    return (
        f"An Optuna study of {len(trials)} trials ({done} complete, {pruned} pruned) over {space} and both "
        f"players' exploration standard deviations, with the rest of the recipe fixed ({how}). A pruned "
        f"trial's cost is its last evaluation before it was stopped. Best: {study.best}.\n"
    )


def _join(parts: Sequence[str], word: str = "and") -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + f" {word} " + parts[-1]


def _budget(record: dict[str, Any]) -> str:
    """``one seed at half the recipe's budget``, from the study's record."""
    seeds = len(record.get("seeds", []))
    ratio = record["n_timesteps"] / record["recipe_n_timesteps"]
    share = {0.5: "half the recipe's budget", 1.0: "the recipe's budget"}.get(
        ratio, f"{ratio:.2g}x the recipe's budget"
    )
    return f"{'one seed' if seeds == 1 else f'{seeds} seeds'} at {share}"


def eta_verdict(study: EtaStudy, comparison: pd.DataFrame) -> str:
    """Which of the best trial's differences are findings, in one sentence built from ``comparison``."""
    findings, ranks, untested = [], [], []
    for r in comparison.itertuples():
        label = ETA_LABELS[r.group]
        if r.outside is None:
            untested.append(label)
        elif r.outside:
            findings.append(f"its edge over {label}" if r.difference > 0 else f"its deficit against {label}")
        else:
            ranks.append(label)
    record = study.record
    if record:
        caveat = (
            f"It is {_budget(record)}, chosen from {len(study.trials)} trials on {record['eval_episodes']} "
            "episodes"
        )
    else:
        caveat = f"It was chosen from {len(study.trials)} trials"
    if findings:
        verb = "is the finding" if len(findings) == 1 else "are the findings"
        sentence = f"{caveat}, so {_join(findings)} {verb}" + (
            f", not its rank against {_join(ranks, 'or')}." if ranks else "."
        )
    elif ranks:
        sentence = f"{caveat}, so its rank against {_join(ranks)} is no finding."
    else:
        sentence = f"{caveat}."
    if untested:
        sentence += f" Against {_join(untested)} it is not tested: fewer than 2 seeds or no per-seed table."
    return (
        sentence + " (A difference counts as a finding where the best trial's mean lies outside the other "
        "group's 95 % bootstrap interval over its seeds, on both trajectories.)"
    )


def _eta_protocol(study: EtaStudy, condition: str, title: str) -> list[str]:
    summary = study.summaries[condition]
    episodes = ""
    if {"n_episodes", "n_models"} <= set(summary.columns):
        episodes = f"{_count(summary['n_episodes'] // summary['n_models'])} episodes per trajectory, "
    out = [f"\n**On the protocol, {title}** ({episodes}common random numbers):\n\n"]
    rows = []
    for group, label in ETA_GROUPS.items():
        mine = summary[summary["policy"] == group]
        if mine.empty:
            continue
        by_trajectory = mine.set_index("trajectory")
        cells = [
            f"{r['mean']:.1f} ± {r['std']:.1f} ({percent(r['failure_rate'], unit=' %')})"
            for r in (by_trajectory.loc[trajectory] for trajectory in TRAJECTORIES)
        ]
        rows.append([label, int(mine["n_models"].iloc[0]), *cells])
    out.append(_table("policy | models | Traj (1): mean ± std (failures) | Traj (2)", rows))
    comparison = eta_comparison(study, condition)
    if condition == "protocol" and len(comparison):
        means = summary.groupby("policy")["mean"].mean()
        against = [f"{r.difference:+.0f} against {ETA_AGAINST[r.group]}" for r in comparison.itertuples()]
        out.append(
            f"\nOver both trajectories the best trial's mean cost under forces is {means['tuned']:.0f}: "
            f"{_join(against)} (positive: the best trial is lower). {eta_verdict(study, comparison)}\n"
        )
    return out


def eta_lines(study: EtaStudy | None, figures: Figures) -> list[str]:
    """The eta study: its trials, Optuna's plots, and the protocol on its best trial beside eta = 10 and 5."""
    if study is None:
        return []
    out = [_eta_study_sentence(study)]
    trials = study.trials
    params = [c for c in trials.columns if c.startswith("params_")]
    header = " | ".join(["trial", "state", *(c[len("params_") :] for c in params), "evaluation cost"])
    rows = [
        [r["number"], r["state"], *(_f(r[c], 3) for c in params), _f(r["eval_cost"], 1)]
        for _, r in trials.iterrows()
    ]
    out.append(_table(header, rows))
    for n in study.figures:
        if f"eta/{n}" in figures:
            out.append(f"\n![The eta study's {n}]({figures[f'eta/{n}']})\n")
    for condition, title in (("protocol", "under uniform +-0.2 N"), ("nominal", "nominal")):
        if condition in study.summaries:
            out.extend(_eta_protocol(study, condition, title))
    return out


def copy_eta_figures(study: EtaStudy | None, folder: Path) -> dict[str, Path]:
    """Optuna's plots of the eta study, copied as ``eta_<name>.png``; keyed ``eta/<name>``."""
    names = study.figures if study is not None else []
    return {
        f"eta/{n}": Path(shutil.copyfile(study.folder / f"{n}.png", folder / f"eta_{n}.png")) for n in names
    }


def page(study: EtaStudy, figures: Path) -> str:
    """The page's Markdown, its plots copied into ``figures`` (a folder of ``docs/_static/``)."""
    figures.mkdir(parents=True, exist_ok=True)
    copied = copy_eta_figures(study, figures)
    links = {key: Path("..") / "_static" / figures.name / path.name for key, path in copied.items()}
    intro = [
        "# Eta tuned: an Optuna study on the recipe\n",
        "Generated by `python studies/eta_tuning/eta_page.py` from `studies/eta_tuning/results/` "
        "(`python studies/eta_tuning/eta_tuning.py --run --report` runs the study); do not edit it by hand. "
        "The recipe is RDDPG's learning-to-fly recipe of {doc}`recipe_comparison`.\n",
    ]
    return "\n".join(intro + eta_lines(study, links)) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--study", type=Path, default=REPO / "studies" / "eta_tuning" / "results")
    parser.add_argument("--page", type=Path, default=REPO / "docs" / "studies" / "eta_tuning.md")
    parser.add_argument("--figures", type=Path, default=REPO / "docs" / "_static" / "eta_tuning")
    args = parser.parse_args()
    study = eta_study(args.study)
    if study is None:
        raise SystemExit(f"no trials.csv in {args.study}: run studies/eta_tuning/eta_tuning.py --report")
    args.page.write_text(page(study, args.figures))
    print(f"wrote {args.page} and {args.figures}/")


if __name__ == "__main__":
    main()
