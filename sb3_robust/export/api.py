"""``export_policy``: one saved model's deterministic actor to ONNX or to a C99 pair, written atomically."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_robust.evaluation.study_table import check_writable
from sb3_robust.export.actor import DeployedActor, LoadedModel, deployed_actor, load_model
from sb3_robust.export.c_source import c_sources, check_name
from sb3_robust.version import __version__

__all__ = ["FORMATS", "export_policy"]

FORMATS = ("onnx", "c")


def export_policy(
    model: str | Path | BaseAlgorithm | LoadedModel | Any,
    format: str = "onnx",
    out: str | Path = ".",
    adversary: bool = False,
    name: str | None = None,
    env_id: str = "QuadTrack-v0",
) -> list[Path]:
    """Export the deterministic user actor (or the adversary) of ``model``; return the files written.

    :param model: ``[algo:]path.zip`` of any exportable algorithm (its rl-zoo3 run's observation
        statistics are included, as the benchmark applies them), a loaded model, or the benchmark's
        ``NormalizedPolicy``.
    :param format: ``"onnx"`` (``<name>.onnx``) or ``"c"`` (``<name>.h`` and ``<name>.c``).
    :param out: the folder to write to; checked before anything is loaded.
    :param adversary: export the adversary (``predict_disturbance``: newtons for RDDPG, RDPG and RARL,
        the action box for PR-MDP and NR-MDP) instead of the user.
    :param name: the files' stem and the C functions' prefix (default ``policy``, or ``adversary``).
    :param env_id: the env the model is loaded against (its spaces are checked, as in the benchmark).

    No file is left behind when anything fails: the files are written to a temporary folder in ``out``
    and moved into place only when all of them are complete.
    """
    if format not in FORMATS:
        raise ValueError(f"--format {format!r} is not an export format; choose one of {', '.join(FORMATS)}")
    stem = check_name(name or ("adversary" if adversary else "policy"))
    out = Path(out)
    created = not out.exists()
    check_writable(out)
    try:
        if format == "onnx":
            from sb3_robust.export.to_onnx import check_extra

            check_extra()  # before the model is loaded, not after
        loaded = _as_loaded(model, env_id)
        actor = deployed_actor(loaded, adversary=adversary)
        role = "adversary" if adversary else "user"
        contents = _contents(actor, format, stem, _metadata(loaded, role, actor))
        return _write_atomically(out, contents)
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # the folder this call made, left empty
        raise


def _as_loaded(model: Any, env_id: str) -> LoadedModel:
    if isinstance(model, LoadedModel):
        return model
    if isinstance(model, BaseAlgorithm):
        return LoadedModel(type(model).__name__.lower(), model)
    if hasattr(model, "vec_normalize") and isinstance(getattr(model, "model", None), BaseAlgorithm):
        return LoadedModel(type(model.model).__name__.lower(), model.model, model.vec_normalize)
    if isinstance(model, (str, Path)):
        return load_model(model, env_id)
    raise TypeError(
        f"cannot export a {type(model).__name__}: give a model zip path, an SB3 model or a LoadedModel"
    )


def _metadata(loaded: LoadedModel, role: str, actor: DeployedActor) -> dict[str, str]:
    return {
        "producer": f"sb3_robust.export {__version__}",
        "algorithm": loaded.algo,
        "actor": role,
        "source": loaded.source,
        "observation_normalization": "VecNormalize" if actor.normalize else "none",
        "action_low": " ".join(f"{v:.9g}" for v in actor.low.tolist()),
        "action_high": " ".join(f"{v:.9g}" for v in actor.high.tolist()),
    }


def _contents(actor: DeployedActor, format: str, stem: str, metadata: Mapping[str, str]) -> dict[str, bytes]:
    """``{file name: bytes}``, all made in memory before anything is written."""
    if format == "onnx":
        from sb3_robust.export.to_onnx import onnx_model

        return {f"{stem}.onnx": onnx_model(actor, metadata).SerializeToString()}
    source = metadata["source"] or "a model in memory"
    description = f"The {metadata['algorithm']} {metadata['actor']} actor of {source}."
    header, body = c_sources(actor, stem, description)
    return {f"{stem}.h": header.encode(), f"{stem}.c": body.encode()}


def _write_atomically(out: Path, contents: Mapping[str, bytes]) -> list[Path]:
    """Write every file to a staging folder in ``out``, then move them in; on failure remove them all."""
    staging = Path(tempfile.mkdtemp(dir=out, prefix=".export-"))
    written: list[Path] = []
    try:
        for file_name, data in contents.items():
            (staging / file_name).write_bytes(data)
        for file_name in contents:
            os.replace(staging / file_name, out / file_name)  # atomic within one file system
            written.append(out / file_name)
    except BaseException:
        for path in written:  # a header without its source is a partial export
            path.unlink(missing_ok=True)
        raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return written
