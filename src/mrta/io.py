"""Reading input files under limits, and writing output files and folders atomically.

Reading (:func:`read_text`, :func:`read_json`): a file larger than its cap
(:func:`mrta.limits.max_file_bytes`) is refused before it is read (a device
like ``/dev/zero`` is read only up to the cap), JSON must be UTF-8, hold no
duplicate keys, nest at most :data:`mrta.limits.MAX_NESTING` levels and no
integer too large for a float. Every failure is one
:class:`~mrta.errors.InputError` line naming the file.

Writing follows one discipline for every file and folder mrta makes:

1. **Check first.** :func:`check_output_file` / :func:`check_output_folder`
   run before any work: the parent folder exists and is writable (a probe
   file is created and removed), the path is not a folder (for a file) or is
   an empty folder or one mrta made (for a folder; others need ``force``).
2. **Write beside, then rename.** :func:`atomic_file` and
   :func:`atomic_folder` write into a temporary name in the same folder and
   rename it into place only when complete (``os.replace``: atomic on POSIX).
3. **On failure** the temporary output is removed and what was at the path
   before is kept; the :class:`~mrta.errors.OutputError` names the path and
   the reason (e.g. "No space left on device").

Folders mrta makes hold a marker file, :data:`MARKER`, so that a later run
may replace them without ``force``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

from mrta.errors import InputError, OutputError
from mrta.limits import check_nesting, format_bytes, max_file_bytes

#: Marker file in every folder mrta writes (mission folders, bags, benchmark output).
MARKER = ".mrta-output"


# -- reading ----------------------------------------------------------------------
def read_bytes(path: str | Path, what: str) -> bytes:
    """The bytes of ``path``, refusing files above the cap for ``what``.

    Raises
    ------
    InputError
        If the file cannot be read, is a folder, or is larger than the cap.
    """
    path = Path(path)
    limit = max_file_bytes(what)
    env = "MRTA_MAX_MAP_MB" if what == "map" else "MRTA_MAX_FILE_MB"
    too_big = (
        f"{what} {str(path)!r} is larger than {format_bytes(limit)}, the limit for {what} "
        f"files (set {env} to raise it)"
    )
    try:
        with open(path, "rb") as fh:
            info = os.fstat(fh.fileno())
            if stat.S_ISDIR(info.st_mode):
                raise InputError(f"{what} {str(path)!r} is a folder, not a file")
            if stat.S_ISREG(info.st_mode) and info.st_size > limit:
                raise InputError(too_big)
            data = fh.read(limit + 1)  # a device or pipe: read no more than the cap
    except IsADirectoryError:
        raise InputError(f"{what} {str(path)!r} is a folder, not a file") from None
    except OSError as exc:
        raise InputError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise InputError(too_big)
    return data


def read_text(path: str | Path, what: str) -> str:
    """Read a UTF-8 text file under the size cap; failures are one-line InputErrors."""
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{what} {str(path)!r} is not UTF-8 text") from None


def no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``json.loads`` hook: an object with a repeated key is an :class:`InputError`."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise InputError(f"key {key!r} appears twice in one JSON object")
        out[key] = value
    return out


def parse_json(text: str, where: str) -> Any:
    """Parse JSON text with the checks of :func:`read_json`; ``where`` names it in errors."""
    try:
        data = json.loads(text, object_pairs_hook=no_duplicate_keys)
    except RecursionError:
        raise InputError(f"{where} is nested too deeply to be read") from None
    except InputError as exc:  # a duplicate key
        raise InputError(f"{where}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{where} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise InputError(f"{where} is not valid JSON: {exc}") from None
    check_nesting(data, where)
    return data


def read_json(path: str | Path, what: str) -> Any:
    """Read a JSON file, turning I/O, size, syntax and nesting errors into one-line InputErrors."""
    return parse_json(read_text(path, what), f"{what} {str(path)!r}")


# -- checking outputs before work -----------------------------------------------------
def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _probe(folder: Path, what: str, path: Path) -> None:
    """Create and remove a file in ``folder``: the one sure test that it is writable."""
    try:
        fd, name = tempfile.mkstemp(prefix=".mrta-probe-", dir=folder)
    except OSError as exc:
        raise OutputError(
            f"{what} {str(path)!r}: cannot write in folder {str(folder)!r}: {_reason(exc)}"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)


def check_output_file(path: str | Path | None, what: str) -> Path | None:
    """Fail now, before any work, if ``path`` cannot be written as a regular file.

    Returns the path (``None`` passes through).

    Raises
    ------
    OutputError
        If the folder is missing or not writable, or the path is a folder or
        something other than a regular file (``/dev/full``, a pipe).
    """
    if path is None:
        return None
    path = Path(path)
    parent = path.absolute().parent
    if not parent.is_dir():
        raise OutputError(f"{what} {str(path)!r}: folder {str(parent)!r} does not exist")
    if path.is_dir():
        raise OutputError(f"{what} {str(path)!r} is a folder; give a file name")
    if path.exists() and not path.is_file():
        raise OutputError(f"{what} {str(path)!r} is not a regular file")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputError(f"{what} {str(path)!r} is not writable")
    _probe(parent, what, path)
    return path


def check_picture_file(path: str | Path | None, what: str) -> Path | None:
    """:func:`check_output_file`, and a suffix matplotlib can write (``.png``, ``.svg``, ...)."""
    if path is None:
        return None
    from matplotlib.figure import Figure

    out = check_output_file(path, what)
    suffix = Path(path).suffix.lower().lstrip(".")
    formats = Figure().canvas.get_supported_filetypes()
    if suffix not in formats:
        raise InputError(
            f"{what} {str(path)!r}: unknown picture format {suffix or '(none)'!r}; use one of "
            f"{', '.join(sorted(formats))}"
        )
    return out


def check_writable_folder(path: str | Path, what: str) -> Path:
    """Fail now if files cannot be written into folder ``path`` (made if missing).

    For folders mrta adds files to (benchmark output) rather than replaces.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} {str(path)!r} exists and is not a folder")
    if path.is_dir():
        _probe(path, what, path)
        return path
    parent = path.absolute().parent
    while not parent.exists():  # made with its parents: the first existing one must be writable
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{what} {str(path)!r}: {str(parent)!r} is not a folder")
    _probe(parent, what, path)
    return path


def is_mrta_folder(path: Path) -> bool:
    """Whether ``path`` is a folder mrta wrote (it holds :data:`MARKER`)."""
    return (path / MARKER).is_file()


def check_output_folder(path: str | Path, what: str, *, force: bool = False) -> Path:
    """Fail now if folder ``path`` cannot be written (or replaced) by mrta.

    A folder that does not exist yet, an empty one and one mrta made may be
    written; a folder holding other files only with ``force`` (it is then
    replaced as a whole: nothing of the old content stays beside the new).

    Raises
    ------
    OutputError
        If the path is a file, its parent is missing or not writable, or the
        folder holds files mrta did not make and ``force`` is not set.
    """
    path = Path(path)
    parent = path.absolute().parent
    if not parent.is_dir():
        raise OutputError(f"{what} {str(path)!r}: folder {str(parent)!r} does not exist")
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} {str(path)!r} exists and is not a folder")
    if path.is_dir() and not force and not is_mrta_folder(path):
        try:
            foreign = sorted(p.name for p in path.iterdir())
        except OSError as exc:
            raise OutputError(f"{what} {str(path)!r}: cannot list it: {_reason(exc)}") from None
        if foreign:
            more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
            shown = ", ".join(foreign[:3]) + more
            raise OutputError(
                f"{what} {str(path)!r} holds files mrta did not write ({shown}); "
                "choose an empty or new folder, or pass --force to replace it"
            )
    _probe(parent, what, path)
    return path


# -- writing atomically ------------------------------------------------------------------
def _fail(path: Path, what: str, exc: OSError, kept: bool) -> OutputError:
    tail = "; the file there is unchanged" if kept else ""
    return OutputError(f"cannot write {what} {str(path)!r}: {_reason(exc)}{tail}")


@contextlib.contextmanager
def atomic_file(path: str | Path, what: str, *, binary: bool = False) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; rename it onto ``path`` when the block ends.

    If the block raises, the temporary file is removed and ``path`` keeps its
    old content. An ``OSError`` (full disk, lost permission) becomes an
    :class:`~mrta.errors.OutputError` naming ``path``.
    """
    path = Path(path)
    kept = path.exists()
    try:
        folder = path.absolute().parent
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise _fail(path, what, exc, kept) from None
    try:
        encoding = None if binary else "utf-8"
        with os.fdopen(fd, "wb" if binary else "w", encoding=encoding) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if kept:
            with contextlib.suppress(OSError):
                os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode))
        else:
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        _remove(Path(tmp))
        raise _fail(path, what, exc, kept) from None
    except BaseException:
        _remove(Path(tmp))
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_file(path: str | Path, data: str | bytes, what: str) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_file`)."""
    binary = isinstance(data, bytes)
    with atomic_file(path, what, binary=binary) as fh:
        _write(fh, data)


def _write(fh: IO[Any], data: str | bytes) -> None:
    """The one place file content is written (tests replace it to simulate a full disk)."""
    fh.write(data)


def write_json(path: str | Path, data: Any, what: str) -> None:
    """Write ``data`` as indented JSON, atomically; NaN or infinity is refused.

    Raises
    ------
    OutputError
        If a value is not finite (it would not be valid JSON) or the file
        cannot be written.
    """
    try:
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    except ValueError:
        raise OutputError(
            f"cannot write {what} {str(path)!r}: a value is not finite (NaN or infinity), "
            "which JSON cannot hold"
        ) from None
    write_file(path, text, what)


def write_with(path: str | Path, what: str, writer: Callable[[Path], Any]) -> Any:
    """Let ``writer(tmp_path)`` (e.g. matplotlib's ``savefig``) write a temporary file
    beside ``path``; rename it onto ``path`` if it succeeds, remove it if not.

    The temporary name keeps ``path``'s suffix, so writers that pick a format
    by suffix still work.
    """
    path = Path(path)
    kept = path.exists()
    tmp = path.absolute().parent / f".{path.stem}.mrta-tmp{os.getpid()}{path.suffix}"
    try:
        out = writer(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        _remove(tmp)
        raise _fail(path, what, exc, kept) from None
    except BaseException:
        _remove(tmp)
        raise
    return out


@contextlib.contextmanager
def atomic_folder(
    path: str | Path, what: str, *, force: bool = False, create: bool = True
) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; put it in ``path``'s place when the block ends.

    The folder gets :data:`MARKER`. An old folder at ``path`` (checked as in
    :func:`check_output_folder`) is replaced as a whole only after the new one
    is complete; if the block raises, the temporary folder is removed and the
    old folder is left as it was.

    Parameters
    ----------
    create
        Create the temporary folder (``False``: only reserve its name, for
        writers such as rosbag2's that insist on creating the folder).
    """
    path = Path(path)
    check_output_folder(path, what, force=force)
    parent = path.absolute().parent
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent))
        if not create:
            tmp.rmdir()
    except OSError as exc:
        raise OutputError(f"cannot write {what} {str(path)!r}: {_reason(exc)}") from None
    old: Path | None = None
    try:
        yield tmp
        (tmp / MARKER).write_text(f"written by mrta: {what}\n", encoding="utf-8")
        if path.exists():
            old = parent / f".{path.name}.old-{os.getpid()}"
            _remove(old)
            os.replace(path, old)
        try:
            os.replace(tmp, path)
        except OSError:
            if old is not None:
                os.replace(old, path)
                old = None
            raise
    except OSError as exc:
        _remove(tmp)
        kept = "; the partial output was removed" + (
            ", the old folder is unchanged" if path.exists() else ""
        )
        raise OutputError(f"cannot write {what} {str(path)!r}: {_reason(exc)}{kept}") from None
    except BaseException:
        _remove(tmp)
        raise
    if old is not None:
        _remove(old)


def _remove(path: Path) -> None:
    """Remove a file or folder mrta made; what is already gone is fine."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


__all__ = [
    "MARKER",
    "atomic_file",
    "atomic_folder",
    "check_output_file",
    "check_output_folder",
    "check_picture_file",
    "check_writable_folder",
    "is_mrta_folder",
    "parse_json",
    "read_bytes",
    "read_json",
    "read_text",
    "write_file",
    "write_json",
    "write_with",
]
