"""Why the game does not settle: how often each run's own training episodes fail, step by step.

rl-zoo3's Monitor file of a run (``0.monitor.csv``, one row per training episode of the 20 batched drones)
holds every episode's return and length. An episode shorter than QuadTrack-v0's 480 steps ended in a
failure: the drone left the training ball or hit the ground, pushed by the run's own adversary (RDDPG,
RDPG, RARL, PR-MDP and NR-MDP) or by its training forces (TD3, TD3-DR), with both players' exploration
noise on. Binned by the episodes' cumulative length (the run's steps, to within 20 x 480 of an episode's
end), each bin's failed fraction is a curve of the training game itself, not of a test.

``collect`` reads the Monitor files of ``studies/robust_game/game_lever.sh``'s runs into one small CSV
(the files themselves are not shipped); ``report`` tables and draws that CSV for the Robustness page:

    python studies/robust_game/game_cycles.py collect runs/levers \
        --out studies/robust_game/tables/training_failures.csv
    python studies/robust_game/game_cycles.py report studies/robust_game/tables/training_failures.csv \
        --table docs/_static/game_cycles.md --figure docs/_static/game_cycles.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from gym_quad_adv import DEFAULT_EPISODE_STEPS

#: the bins of the curve, in the run's steps (all 20 drones together, as SB3 counts them)
BIN_STEPS = 50_000
#: the game yml's FreezeAdversary: the adversary learns from here on (the relapse is measured after it)
ADVERSARY_START = 100_000
#: the settings the page shows, as (lever folder, algorithm, label); the first is the game yml
SETTINGS = (
    ("user_lr_3e-4_bound_0.15_budget_4.5e5", "rddpg", "RDDPG, the game yml"),
    ("force_estimate", "rddpg", "RDDPG, force_estimate"),
    ("adversary_fast", "rddpg", "RDDPG, adversary_fast"),
    ("user_lr_3e-4_bound_0.15_budget_4.5e5", "rdpg", "RDPG, the game yml's game"),
    ("user_lr_3e-4_bound_0.15_budget_4.5e5", "rarl", "RARL, the game yml's game"),
    ("recipe_budget_4.5e5", "td3", "TD3, the recipe on 450 000 steps"),
    ("recipe_budget_4.5e5", "prmdp", "PR-MDP, the recipe on 450 000 steps"),
    ("recipe_budget_4.5e5", "td3_dr", "TD3-DR, the recipe on 450 000 steps"),
    ("recipe_budget_4.5e5", "nrmdp", "NR-MDP, the recipe on 450 000 steps"),
)


def run_bins(monitor: Path) -> pd.DataFrame:
    """One row per bin of ``BIN_STEPS``: its end in steps, its episodes and their failed fraction.

    An episode belongs to the bin its end falls in: one that ends at step 50 000 is in the bin (0, 50 000].
    """
    episodes = pd.read_csv(monitor, skiprows=1)  # the first line is the Monitor's JSON header
    if episodes.empty:
        raise SystemExit(f"{monitor} holds no episode: give the Monitor file of a finished run")
    steps = episodes["l"].cumsum()
    bins = pd.DataFrame(
        {"steps": ((steps - 1) // BIN_STEPS + 1) * BIN_STEPS, "failed": episodes["l"] < DEFAULT_EPISODE_STEPS}
    )
    grouped = bins.groupby("steps")["failed"]
    return pd.DataFrame({"episodes": grouped.size(), "failure_rate": grouped.mean()}).reset_index()


def collect(levers: Path) -> pd.DataFrame:
    """Every run of ``levers/<lever>/<algo>_<seed>/`` (``game_lever.sh``'s layout) that has a Monitor file."""
    parts = []
    for monitor in sorted(levers.glob("*/*_[0-9]*/*/QuadTrack-v0_1/0.monitor.csv")):
        run = monitor.parents[2]
        algo, seed = run.name.rsplit("_", 1)
        bins = run_bins(monitor)
        parts.append(bins.assign(lever=run.parent.name, algo=algo, seed=int(seed)))
    if not parts:
        raise SystemExit(f"no <lever>/<algo>_<seed>/<algo>/QuadTrack-v0_1/0.monitor.csv under {levers}")
    columns = ["lever", "algo", "seed", "steps", "episodes", "failure_rate"]
    return pd.concat(parts)[columns].sort_values(columns[:4]).reset_index(drop=True)


def relapse(curve: pd.Series) -> float:
    """The largest rise of the failed fraction above its lowest earlier value, once the adversary learns.

    0 for a run whose failures only fall; 0.5 for one that fell to 5 % and came back to 55 %.
    """
    after = curve[curve.index > ADVERSARY_START]
    return float((after - after.cummin()).max()) if len(after) else float("nan")


def shown_settings(bins: pd.DataFrame) -> list[tuple[str, str, str, dict[int, pd.Series]]]:
    """Each setting of :data:`SETTINGS` that ``bins`` holds: its lever, algorithm, label and, per seed, its
    failed fraction indexed by the bins' steps."""
    shown = []
    for lever, algo, label in SETTINGS:
        runs = bins[(bins["lever"] == lever) & (bins["algo"] == algo)]
        curves = {int(seed): run.set_index("steps")["failure_rate"] for seed, run in runs.groupby("seed")}
        if curves:
            shown.append((lever, algo, label, curves))
    return shown


def summary(bins: pd.DataFrame) -> pd.DataFrame:
    """Per setting of :data:`SETTINGS` and seed: the relapse, the lowest bin and the last bin's fraction."""
    rows = []
    for _, _, label, curves in shown_settings(bins):
        for seed, curve in curves.items():
            rows.append(
                {
                    "setting": label,
                    "seed": seed,
                    "lowest after the start": curve[curve.index > ADVERSARY_START].min(),
                    "last 50 000 steps": curve.iloc[-1],
                    "relapse": relapse(curve),
                }
            )
    return pd.DataFrame(rows)


def table(bins: pd.DataFrame) -> str:
    """The page's table: each setting's seeds, the failed fraction of the training episodes by bin."""
    parts = []
    for lever, algo, label, curves in shown_settings(bins):
        wide = pd.DataFrame(curves).T.sort_index()  # a row per seed, a column per bin
        wide.columns = [f"{s // 1000}k" for s in wide.columns]
        wide["relapse"] = [relapse(curves[seed]) for seed in wide.index]
        cells = wide.map(lambda v: f"{100 * v:.0f} %")
        cells.index = [f"seed {s}" for s in cells.index]
        markdown = cells.rename_axis("").reset_index().to_markdown(index=False)
        parts.append(f"**{label}** (`{lever}`, {algo})\n\n{markdown}\n")
    return "\n".join(parts)


def figure(bins: pd.DataFrame, path: Path) -> None:
    shown = shown_settings(bins)
    columns = 2
    rows = -(-len(shown) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(10, 2.6 * rows), sharex=True, sharey=True, squeeze=False)
    for ax in axes.flat[len(shown) :]:
        ax.set_visible(False)
        above = axes.flat[list(axes.flat).index(ax) - columns]
        above.xaxis.set_tick_params(labelbottom=True)  # the panel above a blank one ends its column
        above.set_xlabel("training steps (thousands)")
    for ax, (_, _, label, curves) in zip(axes.flat, shown, strict=False):
        for seed, curve in curves.items():
            ax.plot(curve.index / 1000, 100 * curve, marker="o", markersize=3, label=f"seed {seed}")
        ax.axvline(ADVERSARY_START / 1000, color="grey", linestyle=":", linewidth=1)
        ax.set_title(label, fontsize=10)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("training steps (thousands)")
    for ax in axes[:, 0]:
        ax.set_ylabel("training episodes failed (%)")
    axes.flat[0].legend(fontsize=7, ncol=2)
    fig.suptitle("Failed training episodes per 50 000 steps (dotted: the adversary's freeze ends)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    gather = commands.add_parser("collect", help="the runs' Monitor files into one CSV")
    gather.add_argument("levers", type=Path, help="game_lever.sh's folder of levers (runs/levers)")
    gather.add_argument("--out", type=Path, required=True, help="the CSV to write")
    report = commands.add_parser("report", help="the table and figure of a collected CSV")
    report.add_argument("csv", type=Path)
    report.add_argument("--table", type=Path, help="also write the tables to this Markdown file")
    report.add_argument("--figure", type=Path, help="also draw the curves into this PNG")
    args = parser.parse_args()
    if args.command == "collect":
        bins = collect(args.levers)
        bins.to_csv(args.out, index=False, float_format="%.4f")
        print(f"wrote {args.out}: {bins.groupby(['lever', 'algo', 'seed']).ngroups} runs")
        return
    bins = pd.read_csv(args.csv)
    text = table(bins)
    print(text)
    print(summary(bins).to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    if args.table:
        args.table.write_text(text)
    if args.figure:
        figure(bins, args.figure)


if __name__ == "__main__":
    main()
