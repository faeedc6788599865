"""Small output helpers for the CLI: plain tables, JSON to stdout, atomic file writes.

Where output may go
-------------------
gearmj writes only where the user pointed it, and creates no folder the user did not name:

* A file option (``--csv FILE``, ``-o FILE``, and every file a command writes) needs its
  folder to exist already.  ``--csv /nonexistent/dir/x.csv`` is refused with
  ``cannot write /nonexistent/dir/x.csv: the folder /nonexistent/dir does not exist``,
  as ``cp`` or a shell redirection would; a typo in a folder name never leaves a stray
  tree of folders behind.  :func:`check_writable_file` says so before a long computation;
  :func:`atomic_write_bytes` refuses the same at the write.
* A folder option (``mc --out DIR``, ``report --out DIR``) names a folder of results: it
  is created when missing, as ``mkdir DIR`` would, but its parent must exist
  (:func:`check_writable_dir`); ``--out runs/today`` without ``runs/`` is refused.
* An existing file is replaced atomically and keeps its mode; a symlink is written
  through; anything that is not a regular file is refused.
"""

from __future__ import annotations

import json
import math
import os
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

__all__ = ["format_table", "table_lines", "dumps", "atomic_write_bytes", "atomic_write_text",
           "jsonable", "check_writable_dir", "check_writable_file", "OutputError", "dof_unit",
           "write_json_into"]


class OutputError(OSError):
    """A file or folder that gearmj was asked to write could not be written.

    ``target`` is the path the user named (never a temporary file); ``reason`` is the
    operating system's one-line explanation.  The CLI prints ``cannot write TARGET: REASON``.
    """

    def __init__(self, target: str | Path, reason: str) -> None:
        super().__init__(f"cannot write {target}: {reason}")
        self.target = str(target)
        self.reason = reason


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (recursively) into JSON-able Python objects."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj: Any) -> str:
    """JSON text of ``obj`` (numpy converted, NaN as null)."""
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def dof_unit(dof: str, *, derivative: int = 0) -> str:
    """SI unit of a DOF's value for display: ``rad`` for rotations (``theta*``), else ``m``.

    ``derivative`` 1 or 2 gives the velocity or acceleration unit (``m/s``, ``rad/s^2``).
    """
    base = "rad" if dof.lower().startswith(("theta", "phi", "rot")) else "m"
    return base + ("", "/s", "/s^2")[derivative]


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def table_lines(header: Sequence[str],
                rows: Callable[[], Iterable[Sequence[Any]]]) -> Iterator[str]:
    """Lines of a fixed-width table, one at a time (floats with 6 significant digits).

    ``rows`` is called twice (once for the column widths, once for the lines), so a table of
    millions of rows is never held in memory as text.
    """
    widths = [len(h) for h in header]
    for row in rows():
        widths = [max(w, len(_cell(v))) for w, v in zip(widths, row)]
    yield "  ".join(h.rjust(w) for h, w in zip(header, widths))
    yield "  ".join("-" * w for w in widths)
    for row in rows():
        yield "  ".join(_cell(v).rjust(w) for v, w in zip(row, widths))


def format_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """Fixed-width text table; floats shown with 6 significant digits."""
    return "\n".join(table_lines(header, lambda: rows))


def _umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # no other way: set and put back at once
    os.umask(mask)
    return mask


def _resolve_target(path: Path) -> tuple[Path, int]:
    """The file a write to ``path`` must land in, and the mode it gets.

    A symlink is followed to its target (so the link stays a link); an existing target
    keeps its permission bits; a new file gets ``0o666 & ~umask`` like any file the user
    creates.

    Raises
    ------
    OutputError
        The target exists and is not a regular file (a directory, device, FIFO, socket).
    """
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    try:
        st = target.stat()
    except FileNotFoundError:
        return target, 0o666 & ~_umask()
    except OSError as exc:
        raise OutputError(path, _reason(exc)) from None
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(path, "not a regular file; gearmj replaces only regular files")
    return target, stat.S_IMODE(st.st_mode)


def _require_folder(folder: Path, target: str | Path, what: str) -> None:
    """Refuse a write to ``target`` when ``folder`` (its folder, or its parent) is missing."""
    try:
        st = folder.stat()
    except FileNotFoundError:
        raise OutputError(target, f"{what} {folder} does not exist (gearmj creates no "
                                  "missing folders; make it first)") from None
    except OSError as exc:
        raise OutputError(target, _reason(exc)) from None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputError(target, f"{what} {folder} is not a folder")


def check_writable_file(path: str | Path) -> None:
    """Refuse, before any computation, a file that :func:`atomic_write_bytes` would refuse.

    Checks that the file's folder exists (it is never created), that a file can be made
    there, and that ``path`` is not something other than a regular file.  Nothing is left
    behind.

    Raises
    ------
    OutputError
        Naming ``path`` and the reason.
    """
    path = Path(path)
    target, _ = _resolve_target(path)
    _require_folder(target.parent, path, "the folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".gearmj-probe.")
        os.close(fd)
        Path(tmp).unlink()
    except OSError as exc:
        raise OutputError(path, _reason(exc)) from None


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename.

    A symlink at ``path`` is written through (its target is replaced, the link is kept);
    anything that is not a regular file is refused; a new file's mode follows the umask and
    an existing file keeps its mode.

    The folder of ``path`` must exist: it is not created (see the module docstring).

    Raises
    ------
    OutputError
        The write failed, or the folder is missing; it names ``path`` (never the
        temporary file) and the reason.
    """
    path = Path(path)
    target, mode = _resolve_target(path)
    _require_folder(target.parent, path, "the folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(path, _reason(exc)) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), mode)
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(path, _reason(exc)) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_writable_dir(path: str | Path) -> None:
    """Create the folder ``path`` if missing and prove a file can be written there.

    Only the folder itself is created, never a missing parent (``mkdir``, not
    ``mkdir -p``); call it before a long computation.

    Raises
    ------
    OutputError
        The parent is missing or not a folder, ``path`` is not a folder, or nothing can be
        written there.
    """
    d = Path(path)
    _require_folder(Path(os.path.abspath(d)).parent, d, "its parent folder")
    try:
        d.mkdir(exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".gearmj-probe.")
        os.close(fd)
        Path(tmp).unlink()
    except OSError as exc:
        raise OutputError(d, _reason(exc)) from None


def atomic_write_text(path: str | Path, text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_json_into(data: Any, out_dir: str | Path | None, name: str) -> None:
    """Write ``data`` as JSON to ``out_dir/name`` atomically (a command's ``--out``) and say
    so on stderr; nothing without ``out_dir``."""
    if out_dir:
        path = Path(out_dir) / name
        atomic_write_text(path, dumps(data))
        print(f"wrote {path}", file=sys.stderr)
