"""Files that are whole or absent: every write goes to a temporary name and is renamed into place.

A write that fails partway (a full disk, a quota, a filesystem gone read-only) must not leave a truncated
file under a final name: a truncated ``rl_model_<n>_steps.zip`` is the checkpoint a user resumes from, and
it does not load. So each writer here writes ``<folder>/.<name>.<random>.tmp`` in the file's own folder,
flushes and ``fsync``\\ s it, and renames it onto the final name with :func:`os.replace`, which the operating
system performs in one step within a filesystem: a reader sees the old file or the new one, never a part.
A failed write removes its temporary file and raises :class:`WriteFailed`, an ``OSError`` whose message is
one line naming the file, its folder and the cause; the command lines print that line and stop.

* :func:`atomic_write`: a file object on the temporary file, for ``write``, ``to_csv``, ``savefig``...;
* :func:`atomic_path`: the temporary path itself, for APIs that open the file themselves;
* :func:`write_text` and :func:`append_text` (the file rewritten whole with the new text at its end);
* :func:`save_model`: SB3's ``model.save`` into a temporary file, and :func:`atomic_model_saves`, which
  makes every SB3 ``save`` (rl-zoo3's checkpoints and final model, SB3's callbacks) go through it.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = [
    "WriteFailed",
    "append_text",
    "atomic_model_saves",
    "atomic_path",
    "atomic_write",
    "save_model",
    "write_text",
    "zip_path",
]


class WriteFailed(OSError):
    """A file could not be written whole; nothing was left under its final name.

    An ``OSError`` (so that code catching I/O errors still catches it) whose ``str`` is one line:
    ``could not write <name> to <folder>: <cause>``.

    :param path: the final name of the file.
    :param cause: the ``OSError`` the write raised.
    """

    def __init__(self, path: str | Path, cause: OSError) -> None:
        super().__init__(cause.errno, cause.strerror or str(cause), str(path))
        self.path = Path(path)
        self.folder = self.path.parent
        self.cause = cause

    def __str__(self) -> str:
        reason = self.cause.strerror or str(self.cause) or type(self.cause).__name__
        return f"could not write {self.path.name} to {self.folder}: {reason}"


def _temporary(path: Path) -> Path:
    """A new, empty file beside ``path`` (same folder, so that the rename never crosses filesystems).

    Created with mode ``0o666`` less the umask, as ``open(path, "w")`` would create ``path`` itself
    (``tempfile.mkstemp``'s ``0o600`` would make every saved model private to its owner).
    """
    while True:
        temporary = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(temporary, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:  # another writer's temporary file of the same name: draw again
            continue
        os.close(fd)
        return temporary


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (a crash right after it must not bring the old name back)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a platform without directory handles (Windows): the rename is all there is
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some filesystems refuse fsync on a directory; the data itself was synced
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``, else remove it.

    The caller writes the whole file at the yielded path (the file exists, empty). An ``OSError`` raised
    inside, or by the rename, becomes :class:`WriteFailed` naming ``path``; any other exception passes
    through, the temporary file removed either way.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = _temporary(path)
    except OSError as error:
        raise WriteFailed(path, error) from error
    try:
        yield temporary
        with temporary.open("rb+") as handle:  # the data on disk before the name points at it
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException as error:
        temporary.unlink(missing_ok=True)
        if isinstance(error, OSError) and not isinstance(error, WriteFailed):
            raise WriteFailed(path, error) from error
        raise
    _fsync_folder(path.parent)


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w", **open_kwargs: Any) -> Iterator[IO[Any]]:
    """Yield a file object (``open(..., mode, **open_kwargs)``) whose content replaces ``path`` whole.

    ``mode`` is ``"w"`` or ``"wb"``; see :func:`atomic_path` for what happens on failure.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write writes a whole file: mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as temporary, temporary.open(mode, **open_kwargs) as handle:
        yield handle
        handle.flush()  # a full disk shows here at the latest, inside the guard


def write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """``Path.write_text``, whole or not at all."""
    with atomic_write(path, "w", encoding=encoding, newline="") as handle:
        handle.write(text)
    return Path(path)


def append_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Append ``text`` to ``path`` by writing the old content and ``text`` to a new file, renamed in place.

    For the small tables that grow a row at a time (``evaluations.csv``): an append in place that fails
    partway leaves half a row at the end; this leaves the file as it was, or with the whole new rows.
    """
    path = Path(path)
    try:
        old = path.read_text(encoding=encoding) if path.exists() else ""
    except OSError as error:
        raise WriteFailed(path, error) from error
    with atomic_write(path, "w", encoding=encoding, newline="") as handle:
        handle.write(old + text)
    return path


def zip_path(path: str | Path) -> Path:
    """The file SB3's ``save(path)`` writes: ``path``, with ``.zip`` added when it has no suffix."""
    path = Path(path)
    return path.with_suffix(".zip") if path.suffix == "" else path


def save_model(model: Any, path: str | Path, **kwargs: Any) -> Path:
    """``model.save(path, **kwargs)`` (any SB3 model), whole or not at all; return the written path."""
    final = zip_path(path)
    with atomic_write(final, "wb") as handle:
        model.save(handle, **kwargs)
    return final


@contextlib.contextmanager
def atomic_model_saves() -> Iterator[None]:
    """Within the block, every SB3 ``save`` to a path writes a temporary file renamed into place.

    SB3's ``BaseAlgorithm.save`` hands its path to ``save_to_zip_file``; the zoo bridge's training wraps
    it here so that the saves rl-zoo3 and SB3 make (``CheckpointCallback``'s ``rl_model_<n>_steps.zip``,
    ``EvalCallback``'s ``best_model.zip``, the final model) are whole or absent too, for SB3's own
    algorithms as for this package's. A file object passed to ``save`` is written as it is.
    """
    from stable_baselines3.common import base_class

    original = base_class.save_to_zip_file

    def save_to_zip_file(save_path: Any, *args: Any, **kwargs: Any) -> None:
        if not isinstance(save_path, (str, pathlib.Path)):
            return original(save_path, *args, **kwargs)
        with atomic_write(zip_path(save_path), "wb") as handle:
            return original(handle, *args, **kwargs)

    base_class.save_to_zip_file = save_to_zip_file
    try:
        yield
    finally:
        base_class.save_to_zip_file = original
