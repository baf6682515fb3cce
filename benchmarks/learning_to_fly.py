"""The learning-to-fly experiments: the recipe's seeds, its ablation, and their evaluation.

Every run is the zoo entry point itself, ``python -m sb3_robust.train --algo <algo> --env QuadTrack-v0
--seed <seed> -f <folder> [overrides]``, so each row of the docs' tables is one command. The runs go to
``runs/learning_to_fly/`` (git-ignored), two at a time (one per core), each in the background of this
script with its log beside it; a run whose final model exists is skipped, so the script resumes.

    python benchmarks/learning_to_fly.py train seeds      # TD3 and RDDPG, seeds 1 to 3
    python benchmarks/learning_to_fly.py train ablation   # one seed, each part of the recipe switched off
    python benchmarks/learning_to_fly.py evaluate seeds   # python -m sb3_robust.benchmark on each model
    python benchmarks/learning_to_fly.py evaluate ablation
    python benchmarks/learning_to_fly.py list             # every run's command
    python benchmarks/learning_to_fly.py report           # the docs' tables and figure from the above

``evaluate`` runs the paper's protocol (500 episodes per trajectory, +-0.2 N, and ``--studies nominal``)
on each run's recipe model (``best_model.zip``) and writes ``<run>/benchmark/``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "runs" / "learning_to_fly"
ENV = "QuadTrack-v0"
SEEDS = (1, 2, 3)

#: ablation rows: name -> (algorithm, extra flags); each switches one part of the recipe off (the recipe's
#: own rows are the seed-1 runs of ``seeds``)
ABLATION: dict[str, tuple[str, list[str]]] = {
    "td3_paper_reward": ("td3", ["-params", "env_wrapper:None"]),
    "td3_linear_reward": (
        "td3",
        ["-params", "env_wrapper:[{'gym_quad_adv.training.FlightReward': "
         "{'bonus': 2.0, 'cost_scale': 0.5, 'position_weight': 2.0, 'shape': 'linear'}}]"],
    ),
    "td3_fail_at_5m": ("td3", ["--env-kwargs", "max_position_error:5.0"]),
    "td3_constant_lr": ("td3", ["-params", "learning_rate:0.001"]),
    "td3_paper_noise": ("td3", ["-params", "noise_std:0.2"]),
    "td3_256_relu": ("td3", ["-params", "policy_kwargs:dict(net_arch=[256, 256])"]),
    "td3_update_every_step": ("td3", ["-params", "train_freq:1", "learning_starts:15000"]),
    "rddpg_paper_actor_lr": (
        "rddpg", ["-params", "learning_rate:'lin_1e-4'", "adversary_learning_rate:'lin_1e-4'"]
    ),
    "rddpg_no_freeze": (
        "rddpg",
        ["-params", "callback:[{'sb3_robust.evaluation.callbacks.PaperEvalCallback': "
         "{'eval_freq': 25000, 'n_episodes': 50}}]"],
    ),
    "rddpg_min_cost": ("rddpg", ["-params", "target_aggregation:'min_cost'"]),
}  # fmt: skip


def _reward(**kwargs: float) -> list[str]:
    """``-params`` flags that set ``FlightReward``'s arguments (the others at the recipe's values)."""
    arguments = {"bonus": 0.5, "cost_scale": 2.0, "position_weight": 0.0, "shape": "exp", **kwargs}
    return ["-params", f"env_wrapper:[{{'gym_quad_adv.training.FlightReward': {arguments!r}}}]"]


#: candidate changes to the recipe, each tried on the given seeds: name -> (algorithm, seeds, extra flags)
EXPLORE: dict[str, tuple[str, tuple[int, ...], list[str]]] = {
    "td3_cost2": ("td3", (2, 1, 3), _reward(cost_scale=2.0)),
    "td3_cost4": ("td3", (2,), _reward(cost_scale=4.0)),
    "td3_start2.5": ("td3", (2,), ["--env-kwargs", "max_position_error:1.0", "reset_noise_scale:2.5"]),
    "td3_start2.5_cost2": (
        "td3",
        (2,),
        ["--env-kwargs", "max_position_error:1.0", "reset_noise_scale:2.5", *_reward(cost_scale=2.0)],
    ),
    "rddpg_cost2": ("rddpg", (2,), _reward(cost_scale=2.0)),
    "rddpg_cost1": ("rddpg", (1, 2), _reward(cost_scale=1.0)),
    "rddpg_bound0.05": ("rddpg", (2,), ["--env-kwargs", "max_position_error:1.0", "disturbance_bound:0.05"]),
    "rddpg_eta10": ("rddpg", (1, 2, 3), ["-params", "eta:10.0"]),
    # run as explore/rddpg_eta5_s<seed> with [*_reward(cost_scale=2.0), "eta:5.0"], the recipe itself since:
    # its runs are the seeds group's RDDPG runs (runs/learning_to_fly/seeds/rddpg_<seed>)
    "rddpg_cost2_eta20": ("rddpg", (2,), [*_reward(cost_scale=2.0), "eta:20.0"]),
}  # fmt: skip


def runs(group: str) -> list[tuple[str, str, int, list[str]]]:
    """``(folder, algo, seed, flags)`` of every run in ``seeds``, ``ablation`` or ``explore``."""
    if group == "seeds":
        return [(f"seeds/{algo}_{seed}", algo, seed, []) for algo in ("td3", "rddpg") for seed in SEEDS]
    if group == "explore":
        return [
            (f"explore/{name}_s{seed}", algo, seed, flags)
            for name, (algo, seeds, flags) in EXPLORE.items()
            for seed in seeds
        ]
    return [(f"ablation/{name}", algo, 1, flags) for name, (algo, flags) in ABLATION.items()]


def run_folder(folder: str, algo: str) -> Path:
    return OUT / folder / algo / f"{ENV}_1"


def command(folder: str, algo: str, seed: int, flags: list[str]) -> list[str]:
    return [
        sys.executable, "-m", "sb3_robust.train", "--algo", algo, "--env", ENV, "--seed", str(seed),
        "-f", str(OUT / folder), "--num-threads", "1", "--save-freq", "50000", *flags,
    ]  # fmt: skip


def train(group: str, parallel: int, algos: list[str] | None = None, only: list[str] | None = None) -> None:
    pending = [
        r
        for r in runs(group)
        if not (run_folder(r[0], r[1]) / f"{ENV}.zip").is_file()
        and (algos is None or r[1] in algos)
        and (only is None or r[0].split("/")[1] in only)
    ]
    active: list[tuple[subprocess.Popen, str]] = []
    while pending or active:
        while pending and len(active) < parallel:
            folder, algo, seed, flags = pending.pop(0)
            if (OUT / folder).exists():  # an interrupted run: start it again from scratch
                subprocess.run(["rm", "-rf", str(OUT / folder)], check=True)
            (OUT / folder).mkdir(parents=True)
            log = (OUT / folder / "train.log").open("w")
            print(f"start {folder}: {' '.join(command(folder, algo, seed, flags)[1:])}", flush=True)
            active.append(
                (subprocess.Popen(command(folder, algo, seed, flags), stdout=log, stderr=log), folder)
            )
        time.sleep(5)
        for process, folder in list(active):
            if process.poll() is not None:
                print(f"done  {folder} (exit {process.returncode})", flush=True)
                active.remove((process, folder))


def evaluate(group: str, episodes: int) -> None:
    for folder, algo, _seed, _flags in runs(group):
        run = run_folder(folder, algo)
        model = run / "best_model.zip"
        if not (run / f"{ENV}.zip").is_file() or not model.is_file():
            print(f"skip {folder}: not finished")
            continue
        out = run / "benchmark"
        if (out / "nominal" / "summary.csv").is_file():
            continue
        subprocess.run(
            [sys.executable, "-m", "sb3_robust.benchmark", f"{algo}:{model}", "--episodes", str(episodes),
             "--studies", "nominal", "--out", str(out), "--no-progress"],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        print(f"evaluated {folder}", flush=True)


DOCS = ROOT / "docs" / "_static" / "learning_to_fly"
CONDITIONS = (("protocol", "+-0.2 N"), ("nominal", "nominal"))


def summary_row(run: Path) -> dict[str, float] | None:
    """One run's mean cost and failure rate per condition and trajectory, from its benchmark output."""
    row: dict[str, float] = {}
    for folder, condition in CONDITIONS:
        path = run / "benchmark" / folder / "summary.csv"
        if not path.is_file():
            return None
        for record in pd.read_csv(path).to_dict("records"):
            row[f"{condition} {record['trajectory']}"] = record["mean"]
            row[f"{condition} {record['trajectory']} failures"] = record["failure_rate"]
    curve = pd.read_csv(run / "evaluations.csv")
    row["env steps"] = float(curve["steps"].max())
    row["training min"] = float(curve["seconds"].max()) / 60
    monitor = pd.read_csv(run / "0.monitor.csv", skiprows=1)
    row["wall min"] = float(monitor["t"].max()) / 60  # training and the in-training evaluations
    return row


def controller_row() -> dict[str, float]:
    out = OUT / "controller" / "benchmark"
    if not (out / "nominal" / "summary.csv").is_file():
        subprocess.run(
            [sys.executable, "-m", "sb3_robust.benchmark", "controller", "--studies", "nominal",
             "--out", str(out), "--no-progress"],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
    row: dict[str, float] = {}
    for folder, condition in CONDITIONS:
        for record in pd.read_csv(out / folder / "summary.csv").to_dict("records"):
            row[f"{condition} {record['trajectory']}"] = record["mean"]
    return row


def _run_line(name: str, row: dict[str, float], keys: list[str]) -> str:
    worst = max(row[f"{k} failures"] for k in keys)
    cells = " | ".join(_fmt(row[k]) for k in keys)
    times = f"{row['training min']:.1f} | {row['wall min']:.1f}"
    return f"| {name} | {cells} | {worst:.1%} | {row['env steps']:.0f} | {times} |\n"


def _fmt(value: float) -> str:
    return f"{value:.1f}" if abs(value) < 1000 else f"{value:.0f}"


def report() -> None:
    """Write the seeds, comparison and ablation tables (Markdown) and the learning-curve figure."""
    from scipy import stats as scipy_stats

    from sb3_robust.evaluation.curves import load_curves, plot_learning_curves

    DOCS.mkdir(parents=True, exist_ok=True)
    controller = controller_row()
    keys = [f"{c} {t}" for _, c in CONDITIONS for t in ("traj1", "traj2")]
    header = (
        "| run | " + " | ".join(keys) + " | failures (all four) | env steps | training min | wall min |\n"
    )
    header += "|---" * (len(keys) + 5) + "|\n"

    rows = {folder: summary_row(run_folder(folder, algo)) for folder, algo, _s, _f in runs("seeds")}
    table = header + "| controller | " + " | ".join(_fmt(controller[k]) for k in keys) + " | 0 % | | | |\n"
    per_algo: dict[str, list[dict[str, float]]] = {}
    for folder, row in rows.items():
        if row is None:
            continue
        per_algo.setdefault(folder.split("/")[1].rsplit("_", 1)[0], []).append(row)
        table += _run_line(folder.split("/")[1], row, keys)
    table += "\n**Median seed, as a multiple of the controller's cost:**\n\n"
    table += "| algorithm | " + " | ".join(keys) + " |\n" + "|---" * (len(keys) + 1) + "|\n"
    for algo, algo_rows in per_algo.items():
        ratios = [np.median([r[k] for r in algo_rows]) / controller[k] for k in keys]
        table += f"| {algo} ({len(algo_rows)} seeds) | " + " | ".join(f"{x:.2f}x" for x in ratios) + " |\n"
    (DOCS / "seeds.md").write_text(table)

    if {"td3", "rddpg"} <= set(per_algo):
        rng = np.random.default_rng(0)
        lines = "| condition | TD3, mean of seeds | RDDPG, mean of seeds | RDDPG - TD3 | "
        lines += "95 % bootstrap CI over seeds | Welch p |\n"
        lines += "|---|---|---|---|---|---|\n"
        for k in keys:
            td3 = np.array([r[k] for r in per_algo["td3"]])
            rddpg = np.array([r[k] for r in per_algo["rddpg"]])
            boot = [
                rng.choice(rddpg, len(rddpg)).mean() - rng.choice(td3, len(td3)).mean() for _ in range(10000)
            ]
            low, high = np.percentile(boot, [2.5, 97.5])
            p_value = scipy_stats.ttest_ind(rddpg, td3, equal_var=False).pvalue
            lines += (
                f"| {k} | {td3.mean():.1f} | {rddpg.mean():.1f} | {rddpg.mean() - td3.mean():+.1f} | "
                f"[{low:+.1f}, {high:+.1f}] | {p_value:.3f} |\n"
            )
        (DOCS / "comparison.md").write_text(lines)

    # the ablation switched parts off the earlier recipe (cost scale 1), whose seed-1 runs are seeds_v1/
    table = header
    earlier = [("seeds_v1/td3_1", "td3", 1, []), ("seeds_v1/rddpg_1", "rddpg", 1, [])]
    for folder, algo, _seed, _flags in [*earlier, *runs("ablation")]:
        row = summary_row(run_folder(folder, algo))
        if row is None:
            continue
        table += _run_line(folder.split("/")[1], row, keys)
    (DOCS / "ablation.md").write_text(table)

    table = header
    for folder, algo, _seed, _flags in runs("explore"):
        row = summary_row(run_folder(folder, algo))
        if row is not None:
            table += _run_line(folder.split("/")[1], row, keys)
    (DOCS / "explore_runs.md").write_text(table)

    curves = load_curves([ROOT / "trained_agents" / "recipe"])
    references = {0.0: np.mean([controller["nominal traj1"], controller["nominal traj2"]]),
                  0.2: np.mean([controller["+-0.2 N traj1"], controller["+-0.2 N traj2"]])}  # fmt: skip
    for path in plot_learning_curves(curves, DOCS / "curves", references=references):
        print(f"wrote {path}")
    print(f"wrote {DOCS}/seeds.md, comparison.md, ablation.md, explore_runs.md")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("action", choices=("train", "evaluate", "list", "report"))
    parser.add_argument("group", nargs="?", default="seeds", choices=("seeds", "ablation", "explore"))
    parser.add_argument("--parallel", type=int, default=2, help="runs at once (one per core)")
    parser.add_argument("--algos", nargs="+", default=None, help="train only these algorithms' runs")
    parser.add_argument("--only", nargs="+", default=None, help="train only these runs (folder names)")
    parser.add_argument("--episodes", type=int, default=500, help="evaluation episodes per trajectory")
    args = parser.parse_args()
    if args.action == "train":
        train(args.group, args.parallel, args.algos, args.only)
    elif args.action == "evaluate":
        evaluate(args.group, args.episodes)
    elif args.action == "report":
        report()
    else:
        for folder, algo, seed, flags in runs(args.group):
            print(" ".join(command(folder, algo, seed, flags)[1:]).replace(str(ROOT) + "/", ""))


if __name__ == "__main__":
    main()
