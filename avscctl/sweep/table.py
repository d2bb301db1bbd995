"""The results table of a sweep, written one row at a time.

One CSV row per finished run, appended and flushed as it arrives, so an
interrupted sweep keeps every run that finished. Each row ends with the
CRC-32 of the rest of its line (column ``crc32``, eight hex digits), so a
row that does not read back exactly as it was written is known, whatever
happened to it.

Reopening the table checks its header (the same sweep; anything else, a
binary file included, is refused and left as it is), then every row. A row
cut short by a kill at the end of the file is dropped silently, as before;
a damaged row anywhere else -- a cell cut short, two rows glued into one
line, zeroed or garbled bytes, a checksum, status, number or run number
that does not read -- is dropped with a `TableDamageWarning` naming the
file and its lines, and copied to ``TABLE.damaged``. Its run is then made
again: it is a run not done. A table written before the checksum column
existed is read with the same checks, bar the checksum, and rewritten with
one.
"""

import csv
import io
import math
import pathlib
import re
import warnings
import zlib

import pandas as pd

from .._atomic import append_atomically, replace_atomically
from .._checks import one_line
from ..config import ConfigError

__all__ = ["ResultsTable", "STATUS", "TableDamageWarning", "CHECKSUM"]

#: Values of the ``status`` column.
STATUS = ("ok", "diverged", "failed")

#: The last column: CRC-32 of the rest of the row's line.
CHECKSUM = "crc32"

# pandas < 3 parses floats to the nearest value only when asked; pandas 3
# always does and deprecates the argument
_ROUND_TRIP = ({"float_precision": "round_trip"}
               if int(pd.__version__.split(".")[0]) < 3 else {})
_RUN = re.compile(r"[0-9]+")
_CRC = re.compile(r"[0-9a-f]{8}")


class TableDamageWarning(UserWarning):
    """Damaged rows of a sweep table were dropped; their runs are made
    again."""


class _Bad(Exception):
    """A line that is not a row as written."""


class ResultsTable:
    """An append-only CSV table of sweep runs.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file; created with a header if missing.
    columns : list of str
        ``run``, the parameter columns, the metrics, ``status``, ``error``
        (the file adds `CHECKSUM`).
    numbers : list of str, optional
        Columns whose cells must be numbers (or empty: NaN).

    Raises
    ------
    ConfigError
        If an existing file is not a table of these columns (another sweep
        wrote it, or it is no table at all); the file is left as it is.

    Warns
    -----
    TableDamageWarning
        If rows are damaged (they are dropped and kept in
        ``TABLE.damaged``).
    """

    def __init__(self, path, columns, numbers=()):
        self.path = pathlib.Path(path)
        self.columns = list(columns)
        self.numbers = [c for c in self.columns if c in set(numbers)]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._header = _line(self.columns + [CHECKSUM])
        data = self.path.read_bytes() if self.path.exists() else b""
        head, newline, _ = data.partition(b"\n")
        if not newline:
            if not any(h.encode().startswith(data) for h in (
                    self._header, _line(self.columns))):
                raise self._not_a_table(head)
            # nothing yet, or a header cut short by a kill: start afresh
            self._write([])
            return
        header = head.removesuffix(b"\r")
        if header == self._header.encode():
            checked = True
        elif header == _line(self.columns).encode():
            checked = False              # written before the checksums
        else:
            raise self._not_a_table(head)
        rows, bad, cut = self._scan(data, checked)
        if bad:
            self._keep_damaged(bad)
        if bad or cut or not checked:
            self._write(rows)

    def _not_a_table(self, head):
        try:
            found = next(csv.reader([head.decode()]))
        except (UnicodeDecodeError, csv.Error):
            return ConfigError(
                f"{self.path} is not a sweep table (its first line is not "
                f"text): use another --out or remove it")
        shown = one_line(found)
        if len(shown) > 200:
            shown = shown[:200] + " ..."
        return ConfigError(
            f"{self.path} holds another sweep (columns {shown}); expected "
            f"{self.columns}: use another --out or remove it")

    def _scan(self, data, checked=True):
        """The rows of the file's bytes: ``(rows, bad, cut)``, rows as
        ``(run, text without the checksum, cells)``, bad lines as ``(line
        number, reason, bytes)``, and whether a last line without newline
        (a kill) was dropped."""
        lines = data.split(b"\n")
        cut = lines.pop() != b""
        rows, bad = [], []
        for number, raw in enumerate(lines[1:], start=2):
            if not raw.strip():
                continue                 # an empty line holds no run
            try:
                rows.append(self._row(raw.removesuffix(b"\r"), checked))
            except _Bad as err:
                bad.append((number, str(err), raw))
        return rows, bad, cut

    def _row(self, raw, checked):
        try:
            text = raw.decode()
        except UnicodeDecodeError:
            raise _Bad("not text") from None
        body, crc = text.rpartition(",")[::2] if checked else (text, None)
        try:
            cells = next(csv.reader([body], strict=True), [])
        except csv.Error as err:
            raise _Bad(f"not CSV ({err})") from None
        if len(cells) != len(self.columns):
            found = len(cells) + checked
            raise _Bad(f"{found} cell{'s' * (found != 1)} where the table "
                       f"has {len(self.columns) + checked} columns")
        row = dict(zip(self.columns, cells))
        if not _RUN.fullmatch(row["run"]):
            raise _Bad(f"run {row['run']!r} is not a run number")
        if row["status"] not in STATUS:
            raise _Bad(f"status {row['status']!r} is none of {STATUS}")
        for column in self.numbers:
            try:
                if row[column]:
                    float(row[column])
            except ValueError:
                raise _Bad(f"{column} {row[column]!r} is not a number") \
                    from None
        if checked and not (_CRC.fullmatch(crc) and int(crc, 16) ==
                            zlib.crc32(body.encode())):
            raise _Bad("a cell is not as written (its checksum does not "
                       "match)")
        return int(row["run"]), body, cells

    def _keep_damaged(self, bad):
        damaged = self.path.with_name(self.path.name + ".damaged")
        append_atomically(damaged, b"".join(raw + b"\n" for _, _, raw in bad))
        shown = "; ".join(f"line {n}: {why}" for n, why, _ in bad[:3])
        more = f"; and {len(bad) - 3} more" if len(bad) > 3 else ""
        warnings.warn(
            f"{self.path}: {len(bad)} damaged row(s) dropped ({shown}{more}); "
            f"their runs are made again, the lines are kept in {damaged}",
            TableDamageWarning, stacklevel=3)

    def _write(self, rows):
        # the whole table at once: written beside it, then renamed over it
        # (on a failed write the old table stays, and no temporary file)
        with replace_atomically(self.path, "w", newline="",
                                encoding="utf-8") as fh:
            fh.write(self._header + "\n")
            fh.writelines(_checked(line) for _, line, _ in rows)

    def read(self):
        """Rows so far, sorted by run.

        A damaged row (`TableDamageWarning`) is left out.

        Returns
        -------
        pandas.DataFrame
        """
        rows, bad, _ = self._scan(self.path.read_bytes())
        if bad:
            self._keep_damaged(bad)
            self._write(rows)
        # the rows that read back as written, parsed as pandas parses a CSV
        text = "\n".join([_line(self.columns)] + [line for _, line, _ in
                                                   rows]) + "\n"
        frame = pd.read_csv(io.StringIO(text), keep_default_na=False,
                            na_values=[""],
                            dtype={"status": str, "error": str},
                            **_ROUND_TRIP)
        frame["error"] = frame["error"].fillna("")
        return frame.sort_values("run", kind="stable").reset_index(drop=True)

    def done(self):
        """Run numbers already in the table.

        Returns
        -------
        set of int
        """
        return set(int(r) for r in self.read()["run"])

    def append(self, row):
        """Write one row, with its checksum, and flush it to disk: whole
        or not at all.

        Parameters
        ----------
        row : dict
            Values by column; missing columns are written empty.

        Raises
        ------
        OSError
            If the write fails (a full disk, a file-size limit): the table
            is cut back to its rows before this one
            (`avscctl._atomic.append_atomically`), so a resume finds no row
            cut short.
        """
        line = _checked(_line([_cell(row.get(c)) for c in self.columns]))
        append_atomically(self.path, line.encode("utf-8"))

    def finish(self):
        """Rewrite the table sorted by run (atomically) and return it.

        Returns
        -------
        pandas.DataFrame
        """
        rows, bad, _ = self._scan(self.path.read_bytes())
        if bad:
            self._keep_damaged(bad)
        # the lines as they were written: their checksums still hold
        self._write(sorted(rows, key=lambda r: r[0]))
        return self.read()


def _line(cells):
    """`cells` as one CSV line, without its end."""
    out = io.StringIO()
    csv.writer(out, lineterminator="").writerow(cells)
    return out.getvalue()


def _checked(line):
    return f"{line},{zlib.crc32(line.encode()):08x}\n"


def _cell(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return repr(float(value))              # round-trips exactly
    if isinstance(value, str):
        return one_line(value)                 # one row, one line
    return value
