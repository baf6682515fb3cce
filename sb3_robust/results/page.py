"""The page in three steps: compute the numbers, draw the figures, render the Markdown."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from sb3_robust.results import compute as numbers
from sb3_robust.results import figures as drawing
from sb3_robust.results import sections

__all__ = ["TITLE", "robustness_section", "write_page"]

#: the page's heading, as :func:`~sb3_robust.results.sections.intro` writes it
TITLE = "Results: the paper's comparison"


def _links(drawn: dict[str, Path], figures: Path) -> dict[str, Path]:
    """The drawn figures as the page links them: relative to ``docs/guide/``."""
    rel = Path("..") / "_static" / figures.name
    return {key: rel / path.name for key, path in drawn.items()}


def write_page(
    per_seed: pd.DataFrame,
    trials: pd.DataFrame,
    page: Path,
    figures: Path,
    controller: dict[tuple[str, str], float] | None = None,
    robustness: Path | None = None,
    title: str = TITLE,
) -> Path:
    """Compute every number, draw the figures into ``figures`` and write the Markdown ``page``.

    ``robustness`` is the output of ``make robustness`` (:mod:`sb3_robust.robustness`), if any; ``title``
    the page's heading.
    """
    results = numbers.compute_results(per_seed, trials, controller, robustness)
    drawn = drawing.draw(results, figures)
    text = sections.render(results, _links(drawn, figures))
    page.write_text(text.replace(f"# {TITLE}\n", f"# {title}\n", 1))
    return page


def robustness_section(folder: Path | None, figures: Path, rel: Path) -> list[str]:
    """The robustness section alone: ``folder``'s studies, their figures copied into ``figures``."""
    studies = numbers.robustness(folder)
    copied = drawing.copy_robustness_figures(studies, figures) if studies is not None else {}
    return sections.robustness_lines(studies, {key: rel / path.name for key, path in copied.items()})
