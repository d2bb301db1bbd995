"""Stores that say when they are broken (issue 22): the tuning study's
SQLite file and the sweep's results table (duplicate grid values:
tests/test_sweep.py)."""

import math
import random
import shutil

import optuna
import pandas as pd
import pytest

from avscctl.cli import main
from avscctl.sweep import load_sweep, run_sweep
from avscctl.sweep import run as sweep_run
from avscctl.sweep.table import TableDamageWarning
from avscctl.tune import load_tune, run_tune
from avscctl.tune import run as tune_run
from test_sweep import MONTE_CARLO

# a short CSTR DSC study (tests/test_tune.py): 8 trials in batches of 4
STUDY = """
scenario = "cstr-dsc"
horizon = 3.0
transient = 1.0
n_points = 301

[tune]
objectives = ["max_abs_error", "control_energy"]
trials = 8
seed = 3
population = 4

[tune.settings]
"design.k" = {low = 0.5, high = 8.0, log = true}
"design.delta[1]" = {low = 0.01, high = 0.5, log = true}
"""


def _file(tmp_path, text, name):
    path = tmp_path / name
    path.write_text(text)
    return path


def _told(db):
    """Trials told in the database file `db` opened on its own."""
    study = optuna.load_study(study_name="study", storage=f"sqlite:///{db}")
    return {t.number: t.values for t in study.trials
            if t.state.is_finished()}


# --- the tuning study's SQLite file -----------------------------------------

@pytest.mark.parametrize("seconds, copied", [
    (0.0, range(6)),              # trials slower than the checkpoints' rate
    (math.inf, range(4)),         # the batches' ends only
])
@pytest.mark.slow
def test_the_database_file_alone_holds_the_told_trials(
        tmp_path, monkeypatch, seconds, copied):
    # WAL mode keeps commits in study.db-wal; study.db alone (what a user
    # copies, or finds after a kill) must still hold the trials told
    monkeypatch.setattr(tune_run, "_CHECKPOINT_SECONDS", seconds)
    spec = load_tune(_file(tmp_path, STUDY, "study.toml"))
    out = tmp_path / "out"
    copies = tmp_path / "copies"
    copies.mkdir()
    real = tune_run.run_trial

    def copy_then_run(task):
        # trial 6 runs after 0..5 are told: batch 0 and half of batch 1
        if task["number"] == 6:
            shutil.copy(out / "study.db", copies / "study.db")
        return real(task)

    monkeypatch.setattr(tune_run, "run_trial", copy_then_run)
    result = run_tune(spec, out, workers=1, progress=False)
    final = {t.number: t.values for t in result.study.trials}
    assert (out / "study.db-wal").exists()      # the study is still open
    assert _told(copies / "study.db") == {n: final[n] for n in copied}
    # at the end, with the study still open in this process: every trial
    shutil.copy(out / "study.db", copies / "study.db")
    assert _told(copies / "study.db") == final and len(final) == 8


def _damaged(data, how):
    if how == "garbage page":
        page = random.Random(0).randbytes(4096)
        return data[:3 * 4096] + page + data[4 * 4096:]
    if how == "zeroed header":
        return bytes(100) + data[100:]
    return b"trial,value\n0,0.5\n"                  # a text file


@pytest.fixture(scope="module")
def study_db(tmp_path_factory):
    """The bytes of a small study's database, closed cleanly."""
    tmp = tmp_path_factory.mktemp("study")
    spec = load_tune(_file(tmp, STUDY.replace("trials = 8", "trials = 4"),
                           "study.toml"))
    run_tune(spec, tmp / "out", workers=1, progress=False)
    return tmp / "study.toml", (tmp / "out" / "study.db").read_bytes()


@pytest.mark.parametrize("how", ["garbage page", "zeroed header", "text"])
@pytest.mark.slow
def test_a_damaged_database_is_one_line_exit_2_and_left_as_it_is(
        tmp_path, capsys, study_db, how):
    path, data = study_db
    assert len(data) >= 5 * 4096
    out = tmp_path / "out"
    out.mkdir()
    db = out / "study.db"
    db.write_bytes(_damaged(data, how))
    before = db.read_bytes()
    assert main(["tune", str(path), "--workers", "1", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"avscctl: error: {db}: damaged or not an SQLite "
                          f"database ("), err
    assert "--storage" in err and "remove it" in err
    assert db.read_bytes() == before                  # nothing written
    assert sorted(p.name for p in out.iterdir()) == ["study.db"]
    # the same through --storage
    storage = f"sqlite:///{db}"
    assert main(["tune", str(path), "--storage", storage, "--out",
                 str(tmp_path / "other")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(db) in err, err


def test_a_storage_url_that_is_no_url_is_one_line_exit_2(tmp_path, capsys,
                                                         study_db):
    path, _ = study_db
    assert main(["tune", str(path), "--storage", "study.db", "--out",
                 str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("avscctl: error: storage 'study.db' is not a database URL "
                   "(sqlite:///path.db, any SQLAlchemy URL): check --storage")


# --- the sweep's results table ----------------------------------------------

# the sweep of tests/test_sweep.py: a 6-run shaft Monte Carlo
SWEEP = MONTE_CARLO


@pytest.fixture(scope="module")
def full_sweep(tmp_path_factory):
    """The sweep file and its uninterrupted table (frame, bytes)."""
    tmp = tmp_path_factory.mktemp("sweep")
    path = _file(tmp, SWEEP, "s.toml")
    frame = run_sweep(load_sweep(path), tmp / "full.csv", workers=1,
                      progress=False)
    return path, frame, tmp / "full.csv"


def _cut_metric(lines):
    # run 2's max_abs_error 0.0123.. cut to 0.01, every other cell intact
    cells = lines[3].split(",")
    assert "." in cells[4] and len(cells[4]) > 6
    cells[4] = cells[4][:4]
    return lines[:3] + [",".join(cells)] + lines[4:], [2], [4]


def _partial_then_newline(lines):
    # a kill inside run 2's row, then a newline before the next row
    return lines[:3] + [lines[3][:30]] + lines[4:], [2], [4]


def _glued(lines):
    # a kill inside run 2's row, then run 3's row on the same line
    return lines[:3] + [lines[3][:30] + lines[4]] + lines[5:], [2, 3], [4]


def _glued_in_the_run_number(lines):
    # the row of run 2 cut after "2", run 3 glued on: a row of run 23
    return lines[:3] + [lines[3][:1] + lines[4]] + lines[5:], [2, 3], [4]


def _zeroed(lines):
    # a block lost in a crash reads back as zeros
    return lines[:3] + ["\0" * len(lines[3])] + lines[4:], [2], [4]


def _garbage(lines):
    return lines[:3] + [lines[3]] + [b"\xff\xfe\x80garbage"] + lines[5:], \
        [3], [5]


@pytest.mark.parametrize("corrupt", [
    _cut_metric, _partial_then_newline, _glued, _glued_in_the_run_number,
    _zeroed, _garbage])
def test_a_damaged_table_resumes_to_the_uninterrupted_result(
        tmp_path, monkeypatch, full_sweep, corrupt):
    path, full, full_table = full_sweep
    lines = full_table.read_text().splitlines()
    assert lines[0].endswith(",status,error,crc32") and len(lines) == 7
    damaged, rerun, numbers = corrupt(lines)
    table = tmp_path / "t.csv"
    table.write_bytes(b"".join(
        (line if isinstance(line, bytes) else line.encode()) + b"\n"
        for line in damaged))
    settings = full_table.with_name("full.csv.settings.json")
    shutil.copy(settings, tmp_path / "t.csv.settings.json")
    calls = []
    real = sweep_run.run_task
    monkeypatch.setattr(sweep_run, "run_task",
                        lambda task: calls.append(task["run"]) or real(task))
    spec = load_sweep(path)
    with pytest.warns(TableDamageWarning) as caught:
        resumed = run_sweep(spec, table, workers=1, progress=False)
    damage = [w for w in caught if w.category is TableDamageWarning]
    assert len(damage) == 1
    message = str(damage[0].message)
    assert message.startswith(f"{table}: 1 damaged row(s) dropped (line "
                              f"{numbers[0]}: "), message
    assert sorted(calls) == rerun
    pd.testing.assert_frame_equal(resumed, full)
    # byte for byte the uninterrupted table; the damaged line is kept aside
    assert table.read_bytes() == full_table.read_bytes()
    kept = table.with_name("t.csv.damaged").read_bytes()
    assert kept == b"".join(
        (line if isinstance(line, bytes) else line.encode()) + b"\n"
        for line in damaged[numbers[0] - 1:numbers[0]])
    calls.clear()
    again = run_sweep(spec, table, workers=1, progress=False)
    assert calls == []
    pd.testing.assert_frame_equal(again, full)


def test_a_table_written_without_checksums_resumes(tmp_path, monkeypatch,
                                                   full_sweep):
    # the format before the crc32 column: read with the same checks
    path, full, full_table = full_sweep
    lines = [line.rpartition(",")[0]
             for line in full_table.read_text().splitlines()]
    table = tmp_path / "t.csv"
    table.write_text("\r\n".join(lines[:4]) + "\r\n" + lines[4][:9])
    shutil.copy(full_table.with_name("full.csv.settings.json"),
                tmp_path / "t.csv.settings.json")
    resumed = run_sweep(load_sweep(path), table, workers=1, progress=False)
    pd.testing.assert_frame_equal(resumed, full)
    assert table.read_bytes() == full_table.read_bytes()


@pytest.mark.parametrize("content", [
    random.Random(1).randbytes(3000),                   # binary garbage
    b"\x89PNG\r\n\x1a\n" + random.Random(2).randbytes(500),
    b"time,speed\n0.0,1.0\n0.1,1.1\n",                  # another CSV
    b"no newline at all",
])
def test_a_file_that_is_no_table_is_one_line_exit_2_and_left_as_it_is(
        tmp_path, capsys, full_sweep, content):
    path, _, _ = full_sweep
    out = tmp_path / "out"
    out.mkdir()
    table = out / "s.csv"
    table.write_bytes(content)
    assert main(["sweep", str(path), "--workers", "1", "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"avscctl: error: {table} ") and \
        "use another --out or remove it" in err, err
    assert table.read_bytes() == content
    assert sorted(p.name for p in out.iterdir()) == ["s.csv"]


def test_a_table_cut_inside_its_header_starts_afresh(tmp_path, full_sweep):
    path, full, full_table = full_sweep
    table = tmp_path / "t.csv"
    table.write_bytes(full_table.read_bytes()[:17])
    frame = run_sweep(load_sweep(path), table, workers=1, progress=False)
    pd.testing.assert_frame_equal(frame, full)
