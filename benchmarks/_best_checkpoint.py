"""Print the checkpoint (rl_model_<steps>_steps.zip, every 50 000 steps, or the final model) with the
lowest PaperEvalCallback selection score in a run's evaluations.csv."""

import sys
from pathlib import Path

import pandas as pd

from sb3_robust.evaluation.callbacks import selection_score

run = Path(sys.argv[1])
curve = pd.read_csv(run / "evaluations.csv")
last = int(curve["steps"].max())
scores = {int(s): selection_score(g.to_dict("records")) for s, g in curve.groupby("steps")}
candidates = {s: v for s, v in scores.items() if (run / f"rl_model_{s}_steps.zip").is_file() or s == last}
step = min(candidates, key=candidates.get)
path = run / f"rl_model_{step}_steps.zip"
print(path if path.is_file() else run / "QuadTrack-v0.zip", step, round(candidates[step], 1))
