"""Output directories: made safe to write into and, with ``--force``, to replace.

Rules (docs/reliability.md):

* A directory is emptied only when it carries this project's marker file
  (:data:`MARKER`, written into every output directory this project creates), is
  neither the working directory nor one of its parents, and only when the caller has
  made every input check (the callers open the directory after their checks).
* One process at a time writes into a directory: :func:`output_dir` holds an exclusive
  lock (:data:`LOCK`, through the ``filelock`` library) until the block ends; a second
  process gets a clear error at once instead of silently replacing the first's results.
* Every problem (empty path, a file in the way, a read-only place, a foreign directory)
  is a :class:`~orchestrator.errors.UserError` naming the path, before anything runs.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path

from orchestrator.errors import UserError

#: The marker file of an output directory made by this project (JSON: kind, version).
MARKER = ".awe-cosim"
#: The lock file of an output directory (held while a process writes into it).
LOCK = ".awe-cosim.lock"
_OURS = {MARKER, LOCK}


def read_marker(path: Path) -> dict | None:
    """The marker of the output directory ``path`` (``{"kind": ...}``), or None."""
    try:
        data = json.loads((Path(path) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _contents(path: Path) -> list[Path]:
    return [p for p in path.iterdir() if p.name != LOCK]


def check_out_path(out: str | Path, option: str = "--out") -> Path:
    """``out`` as a path that may become an output directory (raises UserError).

    Refused: an empty path, the working directory or one of its parents, an existing
    file that is not a directory.
    """
    if str(out).strip() == "":
        raise UserError(f"{option}: empty path (expected the name of an output directory)")
    path = Path(out)
    try:
        resolved = path.resolve()
        cwd = Path.cwd().resolve()
    except (OSError, RuntimeError) as exc:
        raise UserError(f"{path}: cannot resolve the path ({exc})") from None
    if resolved == cwd or resolved in cwd.parents:
        raise UserError(
            f"{option} {path}: is the working directory or one of its parents "
            "(expected a directory of its own for the results)"
        )
    if path.exists() and not path.is_dir():
        raise UserError(f"{path}: exists and is not a directory")
    return path


def _make_dir(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{path}: cannot create the output directory ({exc.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise UserError(f"{path}: output directory is not writable")


def _empty(path: Path) -> None:
    """Delete what ``path`` holds except its lock (the caller checked the marker)."""
    for p in _contents(path):
        try:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        except OSError as exc:
            raise UserError(f"{p}: cannot delete the old result ({exc.strerror})") from None


def _refuse_foreign(path: Path, kind: str, *, force: bool, resume: bool) -> bool:
    """Whether ``path``'s contents must be deleted; raise UserError when they may not be.

    ``resume``: a directory of the same ``kind`` is kept as it is (a sweep's cache).
    """
    if not path.is_dir() or not _contents(path):
        return False
    marker = read_marker(path)
    if marker is None:
        what = "not empty and not an awe-cosim output directory"
        if force:
            raise UserError(
                f"{path}: {what} (no {MARKER} marker file), so --force does not delete it; "
                "choose another --out or remove it yourself"
            )
        raise UserError(f"{path}: {what} (choose another --out)")
    if resume and marker.get("kind") == kind:
        return False
    if not force:
        if resume:
            raise UserError(
                f"{path}: not empty and not a {kind} directory (holds a "
                f"{marker.get('kind')!r} result; use --force to replace it)"
            )
        raise UserError(f"{path}: output directory is not empty (use --force to overwrite)")
    return True


def check_not_an_input(path: Path, inputs: Sequence[str | Path], option: str = "--out") -> None:
    """Refuse ``path`` as an output directory when it is one of the folders a command
    reads (``inputs``) or one of their parents: replacing it would delete them.

    Raises
    ------
    UserError
        Naming the option, the path and the input it holds.
    """
    try:
        resolved = path.resolve()
        held = [(Path(p), Path(p).resolve()) for p in inputs]
    except (OSError, RuntimeError) as exc:
        raise UserError(f"{path}: cannot resolve the path ({exc})") from None
    for given, p in held:
        if p == resolved or resolved in p.parents:
            what = "is" if p == resolved else "holds"
            raise UserError(
                f"{option} {path}: {what} the folder {given} that the command reads "
                "(expected a directory of its own for the results)"
            )


@contextlib.contextmanager
def locked_dir(path: Path, option: str = "--out") -> Iterator[Path]:
    """Hold the exclusive lock (:data:`LOCK`) of the existing directory ``path`` for the
    block.

    Raises
    ------
    UserError
        Another process holds it, or it cannot be created.
    """
    from filelock import FileLock, Timeout

    lock = FileLock(str(path / LOCK))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        raise UserError(
            f"{path}: another awe-cosim process is writing into this directory "
            f"(lock {path / LOCK}); wait for it or choose another {option}"
        ) from None
    except OSError as exc:
        raise UserError(f"{path}: cannot lock the output directory ({exc.strerror})") from None
    try:
        yield path
    finally:
        lock.release()


@contextlib.contextmanager
def output_dir(
    out: str | Path,
    *,
    kind: str,
    force: bool = False,
    resume: bool = False,
    inputs: Sequence[str | Path] = (),
) -> Iterator[Path]:
    """An output directory for a result of ``kind``, locked for the block.

    A missing directory is created; an empty one is used; a non-empty one is used as it
    is when ``resume`` and its marker has the same ``kind`` (a sweep resumes), emptied
    with ``force`` when it carries the marker, and refused otherwise. The marker is
    written at once, so the directory is recognised as a result even if the process is
    killed. ``inputs``: folders the command reads, which the directory may neither be
    nor hold (:func:`check_not_an_input`).

    Raises
    ------
    UserError
        The path is refused (see :func:`check_out_path`), not writable, not this
        project's, not empty without ``force``, one of ``inputs`` or a parent of one, or
        locked by another process.
    """
    from orchestrator import __version__
    from orchestrator.analysis.results import write_text

    path = check_out_path(out)
    check_not_an_input(path, inputs)
    _refuse_foreign(path, kind, force=force, resume=resume)  # before anything is created
    _make_dir(path)
    with locked_dir(path):
        if _refuse_foreign(path, kind, force=force, resume=resume):  # again, under the lock
            _empty(path)
        marker = read_marker(path)
        if marker is None or marker.get("kind") != kind:
            write_text(path / MARKER, json.dumps({"kind": kind, "version": __version__}) + "\n")
        yield path


_HELD: list[contextlib.ExitStack] = []  # the directories held by a command (one stack)


def hold_output_dir(
    out: str | Path,
    *,
    kind: str,
    force: bool = False,
    resume: bool = False,
    inputs: Sequence[str | Path] = (),
) -> Path:
    """:func:`output_dir` for a command: the lock is held until :func:`release_held`
    (called by the command line when the command ends)."""
    if not _HELD:
        _HELD.append(contextlib.ExitStack())
    held = output_dir(out, kind=kind, force=force, resume=resume, inputs=inputs)
    return _HELD[0].enter_context(held)


def release_held() -> None:
    """Release the directories of :func:`hold_output_dir`."""
    while _HELD:
        _HELD.pop().close()


__all__ = [
    "LOCK",
    "MARKER",
    "check_not_an_input",
    "check_out_path",
    "hold_output_dir",
    "locked_dir",
    "output_dir",
    "read_marker",
    "release_held",
]
