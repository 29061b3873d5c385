"""Atomic file writes: every output appears whole or not at all
(docs/design.md section 8); safe names for result folders; paths as they are
stored in committed results (relative to the repository)."""

from __future__ import annotations

import io
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from harness.errors import HarnessInputError, WriteError, folder_error, write_error

# Scene and study names become parts of folder names.
SAFE_NAME = re.compile(r"[A-Za-z0-9_-]+")


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call `write(tmp)` on a temporary file beside `path`, then rename it over `path`: the
    harness's one way to write a file, which leaves the whole file or nothing.

    The temporary file lives in the same folder so the rename stays on one file system and is
    atomic; it is removed if `write` fails. An OSError on the way (a full disk, a folder that
    is gone or read-only) becomes a WriteError naming `path`: one line, exit 1.
    Something other than a regular file at `path` (a folder, a FIFO, a device node, a symbolic
    link) is never replaced: a WriteError too.
    """
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise WriteError(f"cannot write {path}: it is not a regular file, and it is not replaced")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise write_error(path, exc) from exc
    tmp = Path(tmp_name)
    try:
        write(tmp)
        # mkstemp makes the file private (0600); give it the usual permissions.
        os.chmod(tmp, 0o666 & ~_current_umask())
        os.replace(tmp, path)
    except WriteError:
        tmp.unlink(missing_ok=True)
        raise
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise write_error(path, exc) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def written_together(folder: Path, beside: Mapping[Path, str] | None = None) -> Iterator[Path]:
    """A staging folder inside `folder`: what the block writes there is moved into `folder` when it
    ends, every file together, with the texts `beside` gives for files elsewhere (a README), or,
    when it raises (a full disk), removed with the staging folder. For files that refer to each
    other (a report, its plots and the README's summary of it): all new, or all as they were."""
    folder = Path(folder)
    try:
        stage = Path(tempfile.mkdtemp(prefix=".staging.", dir=folder))
    except OSError as exc:
        raise write_error(folder, exc) from exc
    others: list[tuple[Path, Path]] = []  # (temporary, final) of the files beside
    try:
        try:
            yield stage
        except WriteError as exc:
            raise WriteError(str(exc).replace(str(stage), str(folder)), exc) from exc
        for path, text in (beside or {}).items():
            others.append((_temporary_beside(Path(path)), Path(path)))
            try:
                others[-1][0].write_text(text, encoding="utf-8")
            except OSError as exc:
                raise write_error(path, exc) from exc
        moves = [(item, folder / item.name) for item in sorted(stage.iterdir())] + others
        for source, target in moves:
            try:
                os.replace(source, target)
            except OSError as exc:
                raise write_error(target, exc) from exc
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        for temporary, _ in others:
            temporary.unlink(missing_ok=True)


def _temporary_beside(path: Path) -> Path:
    """A new empty file beside `path`, with the usual permissions, for a rename over it."""
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        os.chmod(name, 0o666 & ~_current_umask())
    except OSError as exc:
        raise write_error(path, exc) from exc
    return Path(name)


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomically(path: Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` atomically."""
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_npy_atomically(path: Path, array: np.ndarray) -> None:
    """Write `array` as an NPY file (numpy's format, no pickles) to `path` atomically. Through
    Python's own file: numpy writes a real file with C stdio, whose error at close a full
    disk gives is lost, leaving a file cut short without a word."""
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=False)
    write_atomically(path, lambda tmp: tmp.write_bytes(buffer.getbuffer()))


def prepare_folder(path: Path) -> list[Path]:
    """Make `path` (and its missing parents) and prove a file can be written in it, before any
    long-running work starts; the folders it made, outermost first, for remove_empty should the
    work fail. A folder that cannot be made or written raises folder_error's error (a full disk:
    WriteError, exit 1; else HarnessInputError, exit 2) and leaves none of them."""
    path = Path(path)
    missing = []
    probe = path
    while not probe.exists() and not probe.is_symlink() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    made = list(reversed(missing))
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe.", delete=True):
            pass
    except OSError as exc:
        remove_empty(made)
        raise folder_error(path, exc) from exc
    return made


def check_folder(path: Path) -> None:
    """prepare_folder's check, making nothing: `path` can be written, or, where it does not
    exist yet, its nearest existing parent can take a new folder. The error as prepare_folder's."""
    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    try:
        if not existing.is_dir():
            raise NotADirectoryError(20, "Not a directory", str(existing))
        if existing == path:
            with tempfile.NamedTemporaryFile(dir=path, prefix=".probe.", delete=True):
                pass
        else:
            Path(tempfile.mkdtemp(prefix=".probe.", dir=existing)).rmdir()
    except OSError as exc:
        raise folder_error(path, exc) from exc


def remove_empty(folders: list[Path]) -> None:
    """Remove those of `folders` (outermost first, as prepare_folder made them) that are empty,
    innermost first: what a failed command made and left nothing in."""
    for folder in reversed(folders):
        if not folder.is_dir():
            continue  # never made: the failure came first
        try:
            folder.rmdir()
        except OSError:
            return


def check_output_file(path: Path, label: str) -> None:
    """HarnessInputError (one line, before any work) unless a file can be written at `path` by
    write_atomically: a file name, a folder that exists and takes a new file (made and removed:
    root passes every permission check, /proc's and a read-only mount's included), and nothing
    but a regular file there already (a FIFO, a device node, a symbolic link or a folder is never
    replaced)."""
    path = Path(path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        kind = "a symbolic link" if path.is_symlink() else "a folder" if path.is_dir() else "a device, FIFO or socket"
        raise HarnessInputError(f"{label} {path}: it is {kind}, not a regular file, and it is not replaced")
    folder = path.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise HarnessInputError(f"{label} {path}: folder {folder} {what}")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=f".{path.name}.", suffix=".probe", delete=True):
            pass
    except OSError as exc:
        raise HarnessInputError(f"{label} {path}: cannot write in {folder}: {exc.strerror or exc}") from exc


def is_safe_name(name: object) -> bool:
    """Letters, digits, '_' and '-' only, at least one: usable in a folder name."""
    return isinstance(name, str) and SAFE_NAME.fullmatch(name) is not None


def portable(value: Any, repo_root: Path) -> Any:
    """`value` with the repository's absolute path taken out, so that stored results
    name files relative to the repository (a clone elsewhere reads them the same);
    paths outside the repository, and anything not a path or string, unchanged; a
    tuple or list of them item by item."""
    if isinstance(value, (tuple, list)):
        return [portable(item, repo_root) for item in value]
    if isinstance(value, Path):
        value = str(value)
    if not isinstance(value, str):
        return value
    root = str(Path(repo_root).resolve())
    if value == root:
        return "."
    return value.replace(root + os.sep, "")
