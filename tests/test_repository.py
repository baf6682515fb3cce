"""What a clone downloads: the files tracked under ``trained_agents/`` fit the budget.

``trained_agents/`` holds the models a user runs (rl-zoo3's layout) with their benchmark tables; a study
keeps its tables and the command that retrains its models, not the models (``.gitignore``).
"""

from __future__ import annotations

import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: the most bytes tracked under trained_agents/
BUDGET = 40 * 2**20


def _tracked(folder: str) -> list[Path]:
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    listed = subprocess.run(
        ["git", "-C", str(REPO), "ls-files", "-z", folder], capture_output=True, check=False
    )
    inside = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=False
    )
    if listed.returncode != 0 or inside.returncode != 0 or Path(inside.stdout.strip()) != REPO:
        pytest.skip("not a git checkout of the repository")
    return [REPO / name for name in listed.stdout.decode().split("\0") if name]


def test_the_tracked_models_and_tables_fit_the_budget() -> None:
    files = [path for path in _tracked("trained_agents") if path.is_file()]
    sizes = Counter()
    for path in files:
        parts = path.relative_to(REPO / "trained_agents").parts
        sizes["/".join(parts[:2]) if len(parts) > 2 else parts[0]] += path.stat().st_size
    total = sum(sizes.values())
    largest = ", ".join(f"{name} {size / 2**20:.1f} MiB" for name, size in sizes.most_common(5))
    assert total <= BUDGET, (
        f"trained_agents/ tracks {total / 2**20:.1f} MiB, over the {BUDGET / 2**20:.0f} MiB budget; "
        f"the largest folders: {largest}. Commit a study's tables, not its models"
    )
