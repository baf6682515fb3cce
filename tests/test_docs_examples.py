"""The code in the README and the docs' guides runs as written, and the README's numbers are the models'.

Each page's Python blocks run top to bottom in one fresh interpreter, as a reader pastes them, in a
scratch folder that holds the shipped models (``trained_agents``). The README's commands run the same way
in bash. Only budgets are shortened (:data:`SHORTER`, each entry checked to be on its page): nothing is
added that the page leaves undefined.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from markdown_it import MarkdownIt

REPO = Path(__file__).resolve().parents[1]
#: the README, the guides and the studies' pages: the studies' code runs as written too
PAGES = ["README.md"] + [
    f"docs/{part}/{page.name}"
    for part in ("guide", "studies")
    for page in sorted((REPO / "docs" / part).glob("*.md"))
]

#: the benchmark at one episode of Traj (1)
FEWER = " --episodes 1 --trajectories traj1 --no-progress"
#: per page, (as written, as the test runs it): fewer episodes, steps and trials, nothing else
SHORTER: dict[str, list[tuple[str, str]]] = {
    "README.md": [
        ("rddpg:trained_agents/rddpg\n", f"rddpg:trained_agents/rddpg{FEWER}\n"),
        # one seed's model, one episode per condition and trajectory (the controller and one RDDPG)
        (
            "rddpg:trained_agents/rddpg --episodes 20 --out runs/wind",
            "rddpg:trained_agents/rddpg/QuadTrack-v0_1/QuadTrack-v0.zip --episodes 1 --out runs/wind",
        ),
        ("--exp-id 1 --no-render\n", "--exp-id 1 --no-render -n 20\n"),
        ("--env QuadTrack-v0          #", "--env QuadTrack-v0 -n 300 #"),
        ("-optimize --n-trials 20\n", "-optimize --n-trials 1 -n 200\n"),
        ("QuadTrack-v0_1/QuadTrack-v0.zip\n", f"QuadTrack-v0_1/QuadTrack-v0.zip{FEWER}\n"),
        # the Python path's training: 300 steps of the default yml instead of its 450 000
        (
            'experiment("rddpg", "QuadTrack-v0", seed=1)',
            'experiment("rddpg", "QuadTrack-v0", "-n", "300", seed=1)',
        ),
    ],
    "docs/guide/evaluation.md": [
        (
            'episodes=500, studies_to_run=("sweep", "nominal"))',
            'episodes=2, studies_to_run=("sweep", "nominal"), study_episodes=2, sweep_bounds=(0, 0.2), '
            "horizon=48)",
        ),
        ("sweep_bounds=[0, 0.2])", "sweep_bounds=[0, 0.2], episodes=2, study_episodes=2, horizon=48)"),
    ],
}
#: pages whose code fails today, with the error it fails with (in a file this change does not own): the
#: test holds each to that error, so that the fix is noticed and its entry removed
KNOWN_BROKEN: dict[str, str] = {}  # page -> the error it is known to fail with, until it is fixed


def fences(page: str, language: str) -> list[str]:
    """The page's fenced code blocks of ``language``, in order."""
    tokens = MarkdownIt("commonmark").parse((REPO / page).read_text())
    return [t.content for t in tokens if t.type == "fence" and t.info.split()[:1] == [language]]


def shortened(page: str, code: str) -> str:
    for written, run in SHORTER.get(page, []):
        code = code.replace(written, run)
    return code


def _run(command: list[str], folder: Path) -> subprocess.CompletedProcess:
    """``command`` in ``folder`` (beside a link to the shipped models), on one thread, no display."""
    (folder / "trained_agents").symlink_to(REPO / "trained_agents")
    path = os.environ.get("PYTHONPATH", "")
    env = {**os.environ, "PYTHONPATH": f"{REPO}{os.pathsep}{path}" if path else str(REPO),
           "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}  # fmt: skip
    return subprocess.run(command, cwd=folder, env=env, capture_output=True, text=True, check=False)


def test_every_shortened_budget_is_still_on_its_page() -> None:
    for page, pairs in SHORTER.items():
        text = "".join(fences(page, "python") + fences(page, "bash"))
        missing = [written for written, _ in pairs if written not in text]
        assert not missing, f"{page} no longer holds {missing}: update SHORTER in {Path(__file__).name}"


@pytest.mark.parametrize("page", [p for p in PAGES if fences(p, "python")])
def test_the_python_blocks_of_each_page_run_as_written(page: str, tmp_path: Path) -> None:
    script = tmp_path / "page.py"
    script.write_text("\n".join(shortened(page, block) for block in fences(page, "python")))
    result = _run([sys.executable, str(script)], tmp_path)
    if page in KNOWN_BROKEN:
        assert result.returncode != 0 and KNOWN_BROKEN[page] in result.stderr, (
            f"{page} fails no longer as KNOWN_BROKEN says (remove its entry once it runs):\n"
            f"{result.stderr[-2000:]}"
        )
        return
    assert result.returncode == 0, f"{page}'s Python blocks fail:\n{result.stderr[-3000:]}"


def test_the_readme_gives_a_new_user_exactly_two_commands() -> None:
    first = fences("README.md", "bash")[0]
    commands = [line.split("#")[0].strip() for line in first.splitlines() if line.split("#")[0].strip()]
    assert commands == ["make quickstart", "make test"]
    makefile = (REPO / "Makefile").read_text()
    assert re.search(r"^quickstart:", makefile, re.M) and re.search(r"^test:", makefile, re.M)


def test_the_readme_commands_run_as_written(tmp_path: Path) -> None:
    """Every other bash block of the README, in order: evaluate and watch the shipped models, then train,
    tune and evaluate what was trained, at shortened budgets."""
    lines = [
        line
        for block in fences("README.md", "bash")[1:]
        for line in shortened("README.md", block).splitlines()
    ]
    python = shlex.quote(sys.executable)
    script = "set -e\n" + "\n".join(re.sub(r"^python ", f"{python} ", line) for line in lines if line.strip())
    result = _run(["bash", "-c", script], tmp_path)
    assert result.returncode == 0, (
        f"a README command fails:\n{result.stdout[-1500:]}\n{result.stderr[-3000:]}"
    )
    assert (tmp_path / "logs" / "rddpg" / "QuadTrack-v0_1" / "QuadTrack-v0.zip").is_file()


def test_the_readme_table_is_the_shipped_models_own() -> None:
    from sb3_robust.evaluation.report import percent
    from sb3_robust.results import load_episodes, load_per_seed
    from sb3_robust.results.compute import name

    episodes = load_episodes(load_per_seed([], REPO / "trained_agents")[0])
    table = episodes.groupby(["algo", "condition"]).agg(
        cost=("cost", "mean"), failed=("failed", "sum"), episodes=("cost", "size")
    )

    def failed(algo: str, condition: str) -> str:
        row = table.loc[(algo, condition)]
        counted = f"{int(row['failed'])} of {int(row['episodes'])}"
        return counted + (
            f" ({percent(row['failed'] / row['episodes'], unit=' %')})" if row["failed"] else ""
        )

    forces, nominal = "uniform 0.2 N", "nominal"
    expected = {
        f"| {name(algo)} | {table.loc[(algo, forces), 'cost']:.0f} | {failed(algo, forces)} "
        f"| {table.loc[(algo, nominal), 'cost']:.0f} | {failed(algo, nominal)} |"
        for algo in table.index.get_level_values("algo").unique()
    }
    readme = (REPO / "README.md").read_text()
    names = {name(algo) for algo in table.index.get_level_values("algo").unique()}
    written = {
        line
        for line in readme.splitlines()
        if line.startswith("| ") and " of " in line and line.split("|")[1].strip() in names
    }
    assert written == expected
    assert len(expected) == 7 and (table["episodes"] == 5000).all()  # 7 algorithms x 5 seeds x 2 x 500
    assert "7 algorithms x 5 seeds" in readme
