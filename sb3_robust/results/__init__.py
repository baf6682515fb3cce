r"""``python -m sb3_robust.results`` (``make results``): the results page from the stored runs, no training.

It reads what exists and writes ``docs/guide/results.md`` and its figures under ``docs/_static/results/``:

* the shipped models, ``trained_agents/<algo>/QuadTrack-v0_<seed>/benchmark/{protocol,nominal}/`` (the
  models a user has, so they come first);
* the trials of the ``make reproduce`` study (:mod:`sb3_robust.reproduce`), for the (algorithm, seed) pairs
  not shipped: each complete trial's user attributes hold its benchmark numbers, per condition and
  trajectory, and its run folder;
* the robustness studies (``make robustness``).

Per algorithm, condition and trajectory it reports the pooled mean and std of the episode cost, the
failure rate and the distribution over episodes (the paper's figure); across seeds, the mean of the
per-seed means with a 95 % percentile-bootstrap interval over seeds (seeds are the unit of replication);
RDDPG minus each baseline, with the bootstrap interval of the difference and Welch's t-test over seeds;
the paper's two claims as verdicts; the learning curves against training wall time; and the robustness
studies.

The page is made in three steps, one module each: :mod:`~sb3_robust.results.data` reads the inputs,
:mod:`~sb3_robust.results.compute` turns them into DataFrames (:class:`~sb3_robust.results.compute.Results`),
:mod:`~sb3_robust.results.figures` draws the figures and :mod:`~sb3_robust.results.sections` writes the
Markdown, one function per section in :data:`~sb3_robust.results.sections.SECTIONS`. A new section is one
function ``(results, figures) -> list[str]`` added there (and, if it needs new numbers, a field of
``Results`` that ``compute_results`` fills).
"""

from sb3_robust.results.cli import main
from sb3_robust.results.compute import (
    PAPER_BASELINES,
    Results,
    across_seeds,
    claim_verdict,
    compute_results,
    differences,
    pooled,
    robustness_tables,
)
from sb3_robust.results.data import full_budget, kept_trials, load_episodes, load_per_seed
from sb3_robust.results.page import robustness_section, write_page
from sb3_robust.results.sections import SECTIONS, render

__all__ = [
    "PAPER_BASELINES",
    "SECTIONS",
    "Results",
    "across_seeds",
    "claim_verdict",
    "compute_results",
    "differences",
    "full_budget",
    "kept_trials",
    "load_episodes",
    "load_per_seed",
    "main",
    "pooled",
    "render",
    "robustness_section",
    "robustness_tables",
    "write_page",
]
