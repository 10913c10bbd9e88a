"""Atomic file writes: a temporary file in the target's folder, then a rename.

A reader never sees a half-written file, and a failure leaves the old file
(or none) and no temporary behind. Files get the usual permissions of a new
file (0666 less the umask), not ``mkstemp``'s owner-only 0600.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_path", "write_text_atomic", "write_json_atomic"]


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: Path | str, suffix: str = ".tmp") -> Iterator[str]:
    """Yield a temporary path next to ``path`` (parents created) to write in the block; it
    replaces ``path`` when the block ends normally and is removed when the block raises.
    ``suffix`` ends the temporary name (some writers, like numpy's, key on it)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        os.chmod(tmp, _default_mode())
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: Path | str, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the path."""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


def write_json_atomic(path: Path | str, doc: Any, default: Callable[[Any], Any] | None = None) -> Path:
    """Write ``doc`` as indented, key-sorted JSON to ``path`` atomically; return the path."""
    return write_text_atomic(path, json.dumps(doc, indent=2, sort_keys=True, default=default) + "\n")
