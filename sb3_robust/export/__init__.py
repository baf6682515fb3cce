"""Deploy a policy: a trained user actor (or adversary) to ONNX and to a dependency-free C99 pair.

``python -m sb3_robust.export MODEL --format onnx|c [--out DIR] [--adversary]`` is the command line;
:func:`export_policy` the same in Python. :class:`OnnxPolicy` and :class:`CPolicy` fly the exported files
with SB3's ``predict`` (the tests compare them with the model's own). The firmware's side of the contract
(the observation frame, the frame stack, the action-to-RPM map) is ``docs/guide/deploy.md``, with the
control step in ``firmware_example.c`` beside this file.
"""

from sb3_robust.export.actor import (
    ADVERSARY_ALGORITHMS,
    EXPORTABLE_ALGORITHMS,
    SUPPORTED_ACTIVATIONS,
    DeployedActor,
    LoadedModel,
    deployed_actor,
    load_model,
)
from sb3_robust.export.api import FORMATS, export_policy
from sb3_robust.export.c_source import C_FLAGS, CPolicy, c_sources, compile_shared
from sb3_robust.export.to_onnx import OnnxPolicy, onnx_model

__all__ = [
    "ADVERSARY_ALGORITHMS",
    "C_FLAGS",
    "EXPORTABLE_ALGORITHMS",
    "FORMATS",
    "SUPPORTED_ACTIVATIONS",
    "CPolicy",
    "DeployedActor",
    "LoadedModel",
    "OnnxPolicy",
    "c_sources",
    "compile_shared",
    "deployed_actor",
    "export_policy",
    "load_model",
    "onnx_model",
]
