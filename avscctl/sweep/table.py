"""The results table of a sweep, written one row at a time.

One CSV row per finished run, appended and flushed as it arrives, so an
interrupted sweep keeps every run that finished. Reopening the table reads
the rows already there (a row cut short by a kill is dropped) and checks
they belong to the same sweep.
"""

import csv
import math
import os
import pathlib

import pandas as pd

from ..config import ConfigError

__all__ = ["ResultsTable", "STATUS"]

#: Values of the ``status`` column.
STATUS = ("ok", "diverged", "failed")

# pandas < 3 parses floats to the nearest value only when asked; pandas 3
# always does and deprecates the argument
_ROUND_TRIP = ({"float_precision": "round_trip"}
               if int(pd.__version__.split(".")[0]) < 3 else {})


class ResultsTable:
    """An append-only CSV table of sweep runs.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file; created with a header if missing.
    columns : list of str
        ``run``, the parameter columns, the metrics, ``status``, ``error``.

    Raises
    ------
    ConfigError
        If an existing file has other columns (another sweep wrote it).
    """

    def __init__(self, path, columns):
        self.path = pathlib.Path(path)
        self.columns = list(columns)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            self._repair()
        if self.path.exists() and self.path.stat().st_size:
            header = self.path.read_text().splitlines()[:1]
            found = next(csv.reader(header)) if header else []
            if found != self.columns:
                raise ConfigError(
                    f"{self.path} holds another sweep (columns {found}); "
                    f"expected {self.columns}: use another --out or remove "
                    f"it")
        else:
            with self.path.open("w", newline="") as fh:
                csv.writer(fh).writerow(self.columns)

    def _repair(self):
        # A kill can leave half a row: cut the file back to its last newline.
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)

    def read(self):
        """Rows so far, sorted by run.

        Returns
        -------
        pandas.DataFrame
        """
        frame = pd.read_csv(self.path, keep_default_na=False, na_values=[""],
                            dtype={"status": str, "error": str},
                            **_ROUND_TRIP)
        frame = frame[frame["status"].isin(STATUS)].copy()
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
        """Write one row and flush it to the operating system.

        Parameters
        ----------
        row : dict
            Values by column; missing columns are written empty.
        """
        with self.path.open("a", newline="") as fh:
            csv.writer(fh).writerow([_cell(row.get(c)) for c in self.columns])
            fh.flush()
            os.fsync(fh.fileno())

    def finish(self):
        """Rewrite the table sorted by run (atomically) and return it.

        Returns
        -------
        pandas.DataFrame
        """
        frame = self.read()
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        frame.to_csv(tmp, index=False)
        os.replace(tmp, self.path)
        return self.read()


def _cell(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return repr(value)                     # round-trips exactly
    return value
