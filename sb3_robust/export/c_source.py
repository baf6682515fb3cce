"""The C target: a C99 header and source pair for the drone's firmware, and a ctypes handle to test it.

The source holds every weight as a ``static const float`` array (in flash on a microcontroller) and one
function, ``<name>_forward(observation, action)``, that runs the actor's own layers and activations on
two stack buffers as wide as its widest layer: no heap, no globals written, and from libm only what the
activations need (``tanhf``; ``expm1f`` for ELU). Floats are written with the fewest digits that read
back as the same float32 (numpy's shortest round-trip form), so the C weights are the model's weights.
"""

from __future__ import annotations

import ctypes
import re
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from torch import nn

from sb3_robust.export.actor import DeployedActor

__all__ = ["C_FLAGS", "CPolicy", "c_sources", "check_name", "compile_shared"]

#: the flags the tests compile the exported pair with (``-fPIC -shared`` are added for a library)
C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror")
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_PER_LINE = 6
_LIBM = (nn.Tanh, nn.ELU)  # the activations that call libm (tanhf, expm1f)


def check_name(name: str) -> str:
    """``name`` if it can prefix C identifiers and name files, else ``ValueError``."""
    if not _IDENTIFIER.match(name):
        raise ValueError(f"--name {name!r} is not a C identifier: use letters, digits and _ (such as policy)")
    return name


def _literal(value: float) -> str:
    return np.format_float_scientific(np.float32(value), unique=True, trim="0") + "f"


def _array(name: str, values: np.ndarray, comment: str) -> str:
    flat = np.asarray(values, dtype=np.float32).ravel()
    rows = [", ".join(_literal(v) for v in flat[i : i + _PER_LINE]) for i in range(0, len(flat), _PER_LINE)]
    body = ",\n    ".join(rows)
    return f"/* {comment} */\nstatic const float {name}[{len(flat)}] = {{\n    {body}\n}};\n"


def _activation(layer: nn.Module) -> tuple[str, str, str]:
    """``(function, its definition, the call's extra argument)`` of one activation, in place on ``x[n]``."""
    if type(layer) is nn.Tanh:
        return "tanh_layer", "x[i] = tanhf(x[i]);", ""
    if type(layer) is nn.ReLU:
        return "relu_layer", "x[i] = x[i] > 0.0f ? x[i] : 0.0f;", ""
    if type(layer) is nn.LeakyReLU:  # torch: x if x > 0 else slope * x
        return "leaky_relu_layer", "x[i] = x[i] > 0.0f ? x[i] : p * x[i];", _literal(layer.negative_slope)
    if type(layer) is nn.ELU:  # torch: x if x > 0 else alpha (exp(x) - 1)
        return "elu_layer", "x[i] = x[i] > 0.0f ? x[i] : p * expm1f(x[i]);", _literal(layer.alpha)
    raise AssertionError(f"deployed_actor admitted an unsupported layer {layer}")


def _helpers(actor: DeployedActor) -> tuple[list[str], dict[int, str]]:
    """The static functions the forward pass calls (only those: -Wunused-function) and each layer's call."""
    functions = [
        "static void dense(const float *w, const float *b, const float *x, float *y, int n_in, int n_out)\n"
        "{\n"
        "    for (int i = 0; i < n_out; ++i) {\n"
        "        float sum = b[i];\n"
        "        for (int j = 0; j < n_in; ++j) {\n"
        "            sum += w[i * n_in + j] * x[j];\n"
        "        }\n"
        "        y[i] = sum;\n"
        "    }\n"
        "}\n"
    ]
    calls: dict[int, str] = {}
    defined: set[str] = set()
    for index, layer in enumerate(actor.mu):
        if isinstance(layer, nn.Linear):
            continue
        function, statement, argument = _activation(layer)
        parameter = ", float p" if argument else ""
        if function not in defined:
            defined.add(function)
            functions.append(
                f"static void {function}(float *x, int n{parameter})\n"
                "{\n"
                f"    for (int i = 0; i < n; ++i) {{\n        {statement}\n    }}\n"
                "}\n"
            )
        calls[index] = f"{function}(%s, %d{', ' + argument if argument else ''});"
    return functions, calls


def _forward(actor: DeployedActor, name: str, calls: dict[int, str]) -> str:
    """The body of ``<name>_forward``: normalize, then each layer on alternating stack buffers."""
    upper = name.upper()
    widths = [layer.out_features for layer in actor.linear_layers]
    width = max([*widths, actor.obs_dim] if actor.normalize else widths)  # the normalized input too
    lines = [
        f"void {name}_forward(const float observation[{upper}_OBS_DIM], float action[{upper}_ACTION_DIM])",
        "{",
        f"    float a[{width}], b[{width}];",
    ]
    current = "observation"
    if actor.normalize:
        clip = _literal(actor.clip_obs)
        lines += [
            f"    for (int i = 0; i < {upper}_OBS_DIM; ++i) {{  /* VecNormalize: clip((o - mean) / std) */",
            "        const float v = (observation[i] - obs_mean[i]) / obs_std[i];",
            f"        a[i] = v < -{clip} ? -{clip} : (v > {clip} ? {clip} : v);",
            "    }",
        ]
        current = "a"
    width_now, k = actor.obs_dim, 0
    for index, layer in enumerate(actor.mu):
        if isinstance(layer, nn.Linear):
            target = "b" if current == "a" else "a"
            lines.append(
                f"    dense(w{k}, b{k}, {current}, {target}, {layer.in_features}, {layer.out_features});"
            )
            current, width_now, k = target, layer.out_features, k + 1
        else:
            lines.append("    " + calls[index] % (current, width_now))
    lines += [
        f"    for (int i = 0; i < {upper}_ACTION_DIM; ++i) {{  /* the tanh onto the action's box */",
        f"        action[i] = action_low[i] + 0.5f * ({current}[i] + 1.0f)"
        " * (action_high[i] - action_low[i]);",
        "    }",
        "}",
    ]
    return "\n".join(lines) + "\n"


def c_sources(actor: DeployedActor, name: str = "policy", description: str = "") -> tuple[str, str]:
    """``(header, source)`` of ``actor`` with the public function ``<name>_forward``."""
    check_name(name)
    upper = name.upper()
    layers = str(actor.obs_dim) + "".join(
        f" -> {layer.out_features}" if isinstance(layer, nn.Linear) else f" {type(layer).__name__.lower()}"
        for layer in actor.mu
    )
    summary = (
        f" * {description}\n"
        f" * Layers: {'VecNormalize -> ' if actor.normalize else ''}{layers}; {actor.multiply_adds()} "
        f"multiply-adds, {4 * actor.parameter_count()} bytes of weights.\n"
        " * Generated by python -m sb3_robust.export; the contract: docs/guide/deploy.md."
    )
    header = (
        f"/*\n{summary}\n */\n#ifndef {upper}_H\n#define {upper}_H\n\n"
        f"#define {upper}_OBS_DIM {actor.obs_dim}\n#define {upper}_ACTION_DIM {actor.action_dim}\n\n"
        '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        f"/* action = policy(observation); reads {actor.obs_dim} floats, writes {actor.action_dim}. */\n"
        f"void {name}_forward(const float observation[{upper}_OBS_DIM], float action[{upper}_ACTION_DIM]);\n"
        "\n#ifdef __cplusplus\n}\n#endif\n\n#endif\n"
    )
    arrays = []
    if actor.normalize:
        arrays += [
            _array("obs_mean", actor.obs_mean.numpy(), "the observation's running mean"),
            _array("obs_std", actor.obs_std.numpy(), "sqrt(running variance + epsilon)"),
        ]
    for k, layer in enumerate(actor.linear_layers):
        shape = f"{layer.out_features} x {layer.in_features}"
        arrays += [
            _array(f"w{k}", layer.weight.detach().numpy(), f"layer {k}: weight, {shape}, row-major"),
            _array(f"b{k}", layer.bias.detach().numpy(), f"layer {k}: bias"),
        ]
    arrays += [
        _array("action_low", actor.low.numpy(), "the action box's lower bound"),
        _array("action_high", actor.high.numpy(), "its upper bound"),
    ]
    functions, calls = _helpers(actor)
    libm = sorted(
        {"tanhf" if type(layer) is nn.Tanh else "expm1f" for layer in actor.mu if type(layer) in _LIBM}
    )
    includes = f'#include "{name}.h"\n' + (f"\n#include <math.h>  /* {', '.join(libm)} */\n" if libm else "")
    source = "\n".join([f"/*\n{summary}\n */\n{includes}", *arrays, *functions, _forward(actor, name, calls)])
    return header, source


def compile_shared(
    sources: Sequence[Path], output: Path, cc: str = "cc", flags: Sequence[str] = C_FLAGS
) -> Path:
    """Compile C ``sources`` into the shared library ``output`` (for :class:`CPolicy`).

    ``RuntimeError`` with the compiler's messages when it fails.
    """
    command = [cc, *flags, "-fPIC", "-shared", "-o", str(output), *map(str, sources), "-lm"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, check=False)
    except FileNotFoundError:
        raise RuntimeError(f"no C compiler {cc!r} on PATH: install one (gcc or clang) or pass cc=") from None
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr.strip()}")
    return output


class CPolicy:
    """An exported C policy, compiled into a shared library, with SB3's ``predict`` (through ctypes).

    :param library: the shared library (:func:`compile_shared` of the exported source).
    :param obs_dim: the observation's length (``<NAME>_OBS_DIM``).
    :param action_dim: the action's length (``<NAME>_ACTION_DIM``).
    :param name: the prefix given to the exporter (the function is ``<name>_forward``).
    """

    def __init__(self, library: str | Path, obs_dim: int, action_dim: int, name: str = "policy") -> None:
        self.library = ctypes.CDLL(str(Path(library).resolve()))
        self.obs_dim, self.action_dim = int(obs_dim), int(action_dim)
        self._forward = getattr(self.library, f"{check_name(name)}_forward")
        vector = np.ctypeslib.ndpointer(dtype=np.float32, ndim=1, flags="C_CONTIGUOUS")
        self._forward.argtypes = [vector, vector]
        self._forward.restype = None

    def predict(self, observation: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """The action for one observation ``(obs_dim,)`` or for each row of ``(n, obs_dim)``."""
        obs = np.ascontiguousarray(observation, dtype=np.float32)
        rows = obs.reshape(-1, self.obs_dim)
        actions = np.empty((len(rows), self.action_dim), dtype=np.float32)
        for row, action in zip(rows, actions, strict=True):
            self._forward(row, action)
        return (actions[0] if obs.ndim == 1 else actions), None
