"""Files that a crash cannot tear, readers that name a broken file, and paths anchored at the
project root.

Every file mmlang writes for a reader that comes later (results.json, analysis.json,
checkpoints, dataset metadata and cards, feature-cache indexes) is written to a temporary file beside it and renamed over it, so a
kill mid-write leaves the old file or the new one, never half of one. A reader that meets a
file it cannot parse raises ``BrokenFileError`` naming the file and what to do about it.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

#: The project's root (the folder holding ``conf/`` and ``train.py``): relative paths in the
#: configs are anchored here, so a command behaves the same from any working directory.
PROJECT_ROOT = Path(__file__).resolve().parents[1]


#: What a write that fails for lack of space sets as errno (EDQUOT: a quota; EFBIG: past a
#: file-size limit).
SPACE_ERRORS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})


class BrokenFileError(ValueError):
    """A file mmlang wrote earlier cannot be read: truncated, not JSON, or missing keys."""


class DiskFullError(OSError):
    """A write failed for lack of space: says where, and how much was needed when known."""


def _file_mode() -> int:
    """The mode a plain ``open`` gives new files under this process's umask (``mkstemp``'s
    files are 0600, which would keep results from the other users of a machine)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_FILE_MODE = _file_mode()


def write_atomic(path: str | Path, content: str | bytes) -> Path:
    """Write ``content`` (text or bytes) to ``path``
    through a temporary file in the same folder, on the same filesystem, and a rename: the file
    is either the old one or the whole new one, whatever happens mid-write. A disk that fills
    up raises ``DiskFullError`` naming the file, and leaves no partial file behind."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(content.encode() if isinstance(content, str) else content)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except OSError as error:
        Path(tmp).unlink(missing_ok=True)
        if error.errno in SPACE_ERRORS:
            free = human_bytes(shutil.disk_usage(path.parent).free)
            raise DiskFullError(error.errno, f"no space left to write {path} ({os.strerror(error.errno)}, {free} free "
                                "there); free space on that disk and rerun (finished work is kept)") from error
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json_atomic(path: str | Path, payload: Any, **dumps: Any) -> Path:
    """``payload`` as JSON at ``path``, atomically (see ``write_atomic``)."""
    return write_atomic(path, json.dumps(payload, **{"indent": 2, **dumps}))


def read_json(path: str | Path, fix: str, required: tuple[str, ...] = ()) -> Any:
    """The JSON at ``path``; a file that is not JSON, or an object without a ``required`` key,
    raises ``BrokenFileError`` naming the file and ``fix`` (what the reader should do)."""
    path = Path(path)
    try:
        payload = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise BrokenFileError(f"{path} is not valid JSON ({error}); it was probably cut off by a crash: {fix}") from None
    missing = [k for k in required if not isinstance(payload, dict) or k not in payload]
    if missing:
        raise BrokenFileError(f"{path} lacks {missing}; it is not a complete file of this kind: {fix}")
    return payload


def human_bytes(n: float) -> str:
    """A size as people read it: ``850 MB``, ``3.2 GB`` (MB under a GB, so nothing reads 0.0 GB)."""
    if n < 1e9:
        return f"{n / 1e6:.0f} MB" if n >= 1e6 else f"{max(n, 0) / 1e3:.0f} kB"
    return f"{n / 1e9:.1f} GB"


def minutes(seconds: float | None) -> str:
    """A duration as people read it: ``7 min 05 s`` (``–`` where none was measured)."""
    if seconds is None:
        return "–"
    whole_minutes, rest = divmod(round(seconds), 60)
    return f"{whole_minutes} min {rest:02d} s"


def anchored(path: str | Path) -> Path:
    """``path`` if absolute, else the same path under ``PROJECT_ROOT``."""
    path = Path(path).expanduser()
    return path if path.is_absolute() else PROJECT_ROOT / path
