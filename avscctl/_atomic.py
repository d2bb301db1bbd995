"""Files written whole or not at all.

`replace_atomically` writes a file beside its destination and renames it
over it (``os.replace``, atomic on one file system): a reader, or the next
run after a kill, a full disk or a file-size limit, finds the old file or
the new one, never one cut short. `append_atomically` appends to a file
and, if the write fails, cuts the file back to its length before it, so a
row appended for resume is there whole or not at all.

Only the standard library: the command line imports it at no cost.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
from collections.abc import Iterator
from typing import IO, Any

__all__ = ["replace_atomically", "write_atomically", "append_atomically",
           "csv_atomically", "figure_atomically"]


@contextlib.contextmanager
def replace_atomically(path: str | os.PathLike, mode: str = "w",
                       **kwargs: Any) -> Iterator[IO]:
    """Open a temporary file beside `path`; on success, rename it over it.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write; its folder must exist.
    mode : {"w", "wb"}
        Text or bytes.
    **kwargs
        For `open` (``encoding``, ``newline``).

    Yields
    ------
    file object
        The temporary file (``.NAME.PID.tmp`` in the same folder, made with
        the permissions `open` gives a new file).

    Raises
    ------
    OSError
        Of the write or the rename; the temporary file is removed and
        `path` left as it was.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    path = pathlib.Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())        # the data on disk before the name
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError) and err.filename in (None, str(tmp)):
            err.filename = str(path)     # the file asked for, not ours
        raise


def write_atomically(path: str | os.PathLike, data: str | bytes,
                     encoding: str = "utf-8") -> pathlib.Path:
    """Write `data` to `path` whole or not at all (`replace_atomically`).

    Parameters
    ----------
    path : str or os.PathLike
    data : str or bytes
    encoding : str
        Of text.

    Returns
    -------
    pathlib.Path
    """
    if isinstance(data, bytes):
        with replace_atomically(path, "wb") as fh:
            fh.write(data)
    else:
        with replace_atomically(path, "w", encoding=encoding,
                                newline="") as fh:
            fh.write(data)
    return pathlib.Path(path)


def csv_atomically(frame: Any, path: str | os.PathLike,
                   **kwargs: Any) -> pathlib.Path:
    """``frame.to_csv(path, **kwargs)``, whole or not at all.

    Parameters
    ----------
    frame : pandas.DataFrame or pandas.Series
    path : str or os.PathLike
    **kwargs
        For ``to_csv`` (``index=False``).

    Returns
    -------
    pathlib.Path
    """
    with replace_atomically(path, "w", encoding="utf-8", newline="") as fh:
        frame.to_csv(fh, **kwargs)
    return pathlib.Path(path)


def figure_atomically(fig: Any, path: str | os.PathLike,
                      **kwargs: Any) -> pathlib.Path:
    """``fig.savefig(path, **kwargs)``, whole or not at all; the format
    from the file's suffix, as savefig takes it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
    **kwargs
        For ``savefig`` (``dpi``).

    Returns
    -------
    pathlib.Path
    """
    path = pathlib.Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".").lower() or "png")
    with replace_atomically(path, "wb") as fh:
        fig.savefig(fh, **kwargs)
    return path


def append_atomically(path: str | os.PathLike, data: bytes) -> None:
    """Append `data` to `path` whole or not at all, and flush it to disk.

    If the write fails (a full disk, a file-size limit: ``OSError``), the
    file is cut back to its length before it and the error raised: a part
    of `data` never stays. (A kill of the process in the middle of the
    write can still leave a part: readers of an appended file check its
    last line, as `avscctl.sweep.table` does.)

    Parameters
    ----------
    path : str or os.PathLike
        Created if missing.
    data : bytes

    Raises
    ------
    OSError
        Of the write, once the file is cut back.
    """
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        before = os.fstat(fd).st_size
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        except BaseException as err:
            # shrinking is allowed past a size limit, and frees a full disk
            os.ftruncate(fd, before)
            if isinstance(err, OSError) and err.filename is None:
                err.filename = str(path)       # os.write names no file
            raise
    finally:
        os.close(fd)
