"""Which algorithm a saved model zip holds, read from its plain-JSON ``data`` entry (nothing unpickled).

SB3 does not record the algorithm in its zip, but it records the policy class's module, and each of this
package's algorithm families has its own: so loading one algorithm's zip with another's ``load`` can be
named before SB3 fails deep inside (or, worse, succeeds and fails later in ``learn``).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

__all__ = ["POLICY_MODULES", "check_zip_algorithm", "zip_algorithms"]

#: the policy modules of known algorithm families, and the algorithms that save with them
POLICY_MODULES: dict[str, tuple[str, ...]] = {
    "sb3_robust.rddpg.policies": ("RDDPG", "RDPG"),
    "sb3_robust.rarl.policies": ("RARL",),
    "sb3_robust.ar_mdp.policies": ("PRMDP", "NRMDP"),
    "stable_baselines3.td3.policies": ("TD3",),
}


def zip_algorithms(path: str | Path) -> tuple[str, ...] | None:
    """The algorithms whose models have the policy class saved in ``path``; ``None`` when unknown."""
    path = Path(path)
    if path.suffix != ".zip":
        path = path.with_suffix(".zip")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None  # SB3's own load reports a missing or broken file
    module = (data.get("policy_class") or {}).get("__module__")
    return POLICY_MODULES.get(module)


def check_zip_algorithm(path: str | Path, algorithm: str) -> None:
    """Raise ``ValueError`` when ``path`` holds a known algorithm's model other than ``algorithm``."""
    held = zip_algorithms(path)
    if held is not None and algorithm not in held:
        raise ValueError(
            f"{path} holds a {' or '.join(held)} model, not a {algorithm} one: load it with "
            f"{held[0]}.load (or the benchmark's '{held[0].lower()}:' prefix)"
        )
