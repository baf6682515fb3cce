"""The lever average_user: the default's last iterate against the average of its late iterates, per seed.

Both are the same five training runs (the average trains bit for bit as adversary_fast; only the saved
final model differs), flown on common random numbers with the commands of ``robust_game.sh``: the paper's
protocol (+-0.2 N, 100 episodes per trajectory), the wind at 0.1 N (20 episodes per condition and
trajectory) and the fresh attacker at 0.1 N (Traj (1), 20 episodes, 10 000 attacker steps). The last
iterates' episodes are ``studies/robust_game/tables/levers/adversary_fast/``, the averages'
``trained_agents/rddpg/`` (the default yml's shipped models).

    python studies/robust_game/average_user.py     # prints the table, writes average_user.md here
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
SETTINGS = {
    "last iterate": (REPO / "studies" / "robust_game" / "tables" / "levers" / "adversary_fast", "rddpg_game"),
    "average of the second half": (REPO / "trained_agents" / "rddpg", "rddpg_default"),
}


def per_seed(folder: Path, policy: str) -> pd.DataFrame:
    """Per seed: the protocol's mean cost per trajectory and failures, the wind's failures and flown cost."""
    protocol = pd.read_csv(folder / "protocol_episodes.csv").query("policy == @policy")
    wind = pd.read_csv(folder / "wind_episodes.csv").query("policy == @policy")
    attack = pd.read_csv(folder / "attack_episodes.csv").query("policy == @policy and attack == 'td3'")
    costs = protocol.pivot_table(index="model", columns="trajectory", values="cost", aggfunc="mean")
    table = pd.DataFrame(
        {
            "protocol Traj (1)": costs["traj1"],
            "protocol Traj (2)": costs["traj2"],
            "protocol failed": protocol.groupby("model")["failed"].sum(),
            "wind failed": wind.groupby("model")["failed"].sum(),
            "wind flown cost": wind[~wind["failed"]].groupby("model")["cost"].mean(),
            "attacked failed": attack.groupby("model")["failed"].sum(),
            "attacked cost": attack.groupby("model")["cost"].mean(),
        }
    )
    table.index = table.index + 1
    return table.rename_axis("seed")


def main() -> None:
    tables = {name: per_seed(folder, policy) for name, (folder, policy) in SETTINGS.items()}
    lines = []
    for name, table in tables.items():
        spread = ", ".join(
            f"{column} {table[column].max() / table[column].median():.2f}"
            for column in ("protocol Traj (1)", "protocol Traj (2)", "wind flown cost", "attacked cost")
        )
        lines += [
            f"**{name}**",
            "",
            table.round(0).astype(int).to_markdown(),
            "",
            f"worst / median seed: {spread}",
            "",
        ]
    text = "\n".join(lines)
    print(text)
    (Path(__file__).parent / "average_user.md").write_text(text)


if __name__ == "__main__":
    main()
