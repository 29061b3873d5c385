"""Atomic file writes: every output appears whole or not at all
(docs/design.md section 8); safe names for result folders; paths as they are
stored in committed results (relative to the repository)."""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

# Scene and study names become parts of folder names.
SAFE_NAME = re.compile(r"[A-Za-z0-9_-]+")


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Call `write(tmp)` on a temporary file beside `path`, then rename it over `path`.

    The temporary file lives in the same folder so the rename stays on one file
    system and is atomic; it is removed if `write` fails.
    """
    path = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        # mkstemp makes the file private (0600); give it the usual permissions.
        os.chmod(tmp, 0o666 & ~_current_umask())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomically(path: Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` atomically."""
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def check_writable_dir(path: Path) -> None:
    """Create `path` if needed and prove a file can be written in it.

    Raises OSError with the folder named, before any long-running work starts.
    """
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=path, prefix=".probe.", delete=True):
        pass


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
