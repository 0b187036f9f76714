"""Atomic file output: a temporary file in the target's folder, then a rename.

Output paths are checked before any analysis runs (:func:`check_outputs`), several files are
written as one unit (:func:`write_all_atomic`: every temporary file is complete before the first
rename), and a temporary file never outlives the process: it is removed when the write fails or is
interrupted (``KeyboardInterrupt``, or ``SIGTERM`` once ``reports.cli`` turns it into an exception),
and at interpreter exit for any that a lower-level failure left behind.
"""

from __future__ import annotations

import atexit
import os
import tempfile
from pathlib import Path


class OutputPathError(OSError):
    """An output path that cannot be written (bad input: exit status 2). The message names the
    user's path, never the temporary file."""


#: temporary files being written by this process; removed at exit if still there
_LIVE_TEMPS: set[str] = set()


def _remove(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass
    _LIVE_TEMPS.discard(tmp)


@atexit.register
def _remove_live_temps() -> None:
    for tmp in list(_LIVE_TEMPS):
        _remove(tmp)


def check_output(path: str | Path) -> None:
    """Refuse an output path that cannot be written, before any work is done.

    Raises
    ------
    OutputPathError
        When ``path`` is a directory, its folder does not exist or is not a folder, or the folder is
        not writable.
    """
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputPathError(f"{path}: is a directory; expected a file name")
    if not parent.exists():
        raise OutputPathError(f"{path}: folder {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise OutputPathError(f"{path}: {str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{path}: folder {str(parent)!r} is not writable")


def check_outputs(paths: dict) -> None:
    """:func:`check_output` for every given path of ``{option: path}`` (None skipped), and refuse two
    options naming the same file (one would silently overwrite the other).

    Raises
    ------
    OutputPathError
    """
    seen: dict = {}
    for option, path in paths.items():
        if not path:
            continue
        try:
            check_output(path)
        except OutputPathError as exc:  # say which option named the path
            raise OutputPathError(f"{option} {exc}") from None
        key = os.path.realpath(path)
        if key in seen:
            raise OutputPathError(f"{path}: given to both {seen[key]} and {option}; expected different files")
        seen[key] = option


def _temp_for(path: Path, data) -> str:
    """A complete temporary file next to ``path`` holding ``data``; its name is returned."""
    mode = "wb" if isinstance(data, bytes) else "w"
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                                   dir=path.parent if str(path.parent) else ".")
    except OSError as exc:
        raise OutputPathError(f"{path}: cannot write: {exc.strerror}") from None
    _LIVE_TEMPS.add(tmp)
    try:
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes the file 0600; give it the permissions a plain open() would (umask respected),
        # so result files shared with other users stay readable
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
    except OSError as exc:
        _remove(tmp)
        raise OutputPathError(f"{path}: cannot write: {exc.strerror}") from None
    except BaseException:
        _remove(tmp)
        raise
    return tmp


def write_all_atomic(files: dict) -> None:
    """Write ``{path: data}`` so that either every file is replaced by its whole new version or, when
    writing any of them fails, none is touched (all temporary files are complete before the first
    rename; the renames are within each target's folder)."""
    temps: list = []
    try:
        for path, data in files.items():
            temps.append((_temp_for(Path(path), data), Path(path)))
        for tmp, path in temps:
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise OutputPathError(f"{path}: cannot write: {exc.strerror}") from None
            _LIVE_TEMPS.discard(tmp)
    finally:
        for tmp, _ in temps:
            if tmp in _LIVE_TEMPS:
                _remove(tmp)


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one, never a part.

    Raises
    ------
    OutputPathError
        When the file cannot be written; the message names ``path``.
    """
    write_all_atomic({path: data})
