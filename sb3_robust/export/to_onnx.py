"""The ONNX target: torch's own exporter (``torch.onnx.export``, the ``torch.export`` path) and an
onnxruntime handle with SB3's ``predict``.

Both need the ``export`` extra (``pip install sb3-robust[export]``: onnx, onnxruntime, and onnxscript,
which torch's exporter builds its graph with).
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from sb3_robust.export.actor import DeployedActor

__all__ = ["INPUT_NAME", "OUTPUT_NAME", "OnnxPolicy", "check_extra", "onnx_model"]

INPUT_NAME, OUTPUT_NAME = "observation", "action"
_EXTRA = "the ONNX export needs the export extra: pip install 'sb3-robust[export]'"


def _require(module: str) -> Any:
    try:
        return __import__(module)
    except ImportError:
        raise ImportError(f"{_EXTRA} (no module {module})") from None


def check_extra() -> None:
    """``ImportError`` naming the extra when the exporter's modules are missing (before any work)."""
    for module in ("onnx", "onnxscript"):  # torch's exporter imports onnxscript lazily, deep inside
        _require(module)


@contextlib.contextmanager
def _quiet_exporter() -> Iterator[None]:
    """Hide the exporter's notes that concern other models (torchvision's ops, torch's own deprecations)."""
    logger = logging.getLogger("torch.onnx")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield
    finally:
        logger.setLevel(level)


def onnx_model(actor: DeployedActor, metadata: Mapping[str, str] | None = None) -> Any:
    """``actor`` as a checked ``onnx.ModelProto``: input ``observation (batch, obs_dim)``, output ``action``.

    The batch dimension is dynamic; ``metadata`` goes into the model's ``metadata_props``.
    """
    check_extra()
    onnx = _require("onnx")
    example = th.zeros(1, actor.obs_dim)
    with _quiet_exporter():
        program = th.onnx.export(
            actor.eval(),
            (example,),
            dynamo=True,
            input_names=[INPUT_NAME],
            output_names=[OUTPUT_NAME],
            dynamic_shapes={"observation": {0: th.export.Dim("batch")}},
            verbose=False,
        )
    proto = program.model_proto
    onnx.helper.set_model_props(proto, dict(metadata or {}))
    onnx.checker.check_model(proto, full_check=True)
    return proto


class OnnxPolicy:
    """An exported ``.onnx`` policy on onnxruntime's CPU provider, with SB3's ``predict``.

    :param path: the ``.onnx`` file.
    :param threads: onnxruntime's intra-op threads (1: the forward pass of a small MLP gains nothing more).
    """

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        ort = _require("onnxruntime")
        options = ort.SessionOptions()
        options.intra_op_num_threads = int(threads)
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        self.obs_dim = int(self.session.get_inputs()[0].shape[1])

    def predict(self, observation: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """The action for one observation ``(obs_dim,)`` or for each row of ``(n, obs_dim)``."""
        obs = np.asarray(observation, dtype=np.float32)
        actions = self.session.run([OUTPUT_NAME], {INPUT_NAME: obs.reshape(-1, self.obs_dim)})[0]
        return (actions[0] if obs.ndim == 1 else actions), None
