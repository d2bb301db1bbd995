"""The main job, `avscctl.studies.reproduce`: figures under their thesis
numbers, metric tables and one ``report.html`` that shows them all, and
failures that show up in the report instead of getting lost."""

import html.parser
import re

import pandas as pd
import pytest

import avscctl.studies
from avscctl import SimulationError
from avscctl.scenarios import SCENARIOS, Scenario
from avscctl.studies import ReproduceError, chapter3, reproduce
from avscctl.studies.figures import figure_numbers

# the main job at a short horizon: a minute (CI runs it; the quick tier not)
pytestmark = pytest.mark.slow

HORIZON = 1.0       # a quick run: the whole job in about 40 s
METRIC_CSVS = ["chapter2_metrics.csv", "chapter3_metrics.csv",
               "chapter4_metrics.csv", "chapter5_metrics.csv",
               "design_comparison.csv", "chapter5_robustness.csv",
               "shaft_scaling.csv", "cstr_steady_states.csv",
               "cstr_dsc_saddle_linearisation.csv", "shafting_modes.csv",
               "noise_floor.csv"]
VOID = {"img", "meta", "br", "hr", "link", "input", "col", "wbr", "source"}


class _TagChecker(html.parser.HTMLParser):
    """Every element is closed, in order (void elements excepted)."""

    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.images = [], [], []

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs)["src"])
        if tag not in VOID:
            self.stack.append((tag, self.getpos()))

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1][0] != tag:
            self.errors.append(f"</{tag}> at {self.getpos()} closes "
                               f"{self.stack[-1] if self.stack else None}")
        else:
            self.stack.pop()


def _parse(text):
    checker = _TagChecker()
    checker.feed(text)
    checker.close()
    return checker


def _declared_numbers():
    return [n for sc in SCENARIOS.values() for n in figure_numbers(sc.figures)]


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    lines = []
    # the report's shape, not the studies' numbers (tests/test_sampled.py
    # and tests/test_noise_study.py hold those): two sample periods and
    # two noise levels of each study's seven and five
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(avscctl.studies.sampling, "PERIODS", (1e-3, 1e-2))
        mp.setattr(avscctl.studies.noise, "LEVELS", (0.0, 0.5))
        path = reproduce(out, horizon=HORIZON, progress=lines.append)
    return out, path, lines


@pytest.mark.slow
def test_report_is_written_beside_the_outputs(job):
    out, path, lines = job
    assert path == out / "report.html" and path.is_file()
    assert any("running cstr-dsc" in line for line in lines)
    text = path.read_text(encoding="utf-8")
    assert avscctl.__version__ in text
    assert re.search(r"Run on \d{4}-\d\d-\d\d", text)
    assert "Every study ran" in text and "Failed" not in text


def test_report_shows_every_figure_written_and_only_those(job):
    out, path, _ = job
    images = _parse(path.read_text(encoding="utf-8")).images
    assert all("/" not in src for src in images)      # relative, beside it
    for src in images:
        assert (out / src).is_file(), src
    written = {p.name for p in out.glob("*.png")}
    assert written == set(images)
    assert {p.name for p in out.glob("fig_*.png")} == {
        f"fig_{n.replace('.', '_')}.png" for n in _declared_numbers()}


def test_report_captions_every_declared_thesis_figure(job):
    _, path, _ = job
    text = path.read_text(encoding="utf-8")
    for name, sc in SCENARIOS.items():
        for number in figure_numbers(sc.figures):
            caption = re.search(rf"<figcaption>Figure {re.escape(number)} "
                                rf"\u2014 ([^<]*)</figcaption>", text)
            assert caption, number
            assert caption.group(1).endswith(f"({name})")
    assert len(_declared_numbers()) == 56        # 2.2-2.9 .. 5.1-5.12


def test_metric_tables_are_written_and_shown(job):
    out, path, _ = job
    text = path.read_text(encoding="utf-8")
    for name in METRIC_CSVS:
        table = pd.read_csv(out / name)
        assert len(table) > 0, name
        assert f'href="{name}"' in text
    comparison = pd.read_csv(out / "design_comparison.csv")
    assert len(comparison) == 6 and set(comparison["plant"]) == {
        "cstr", "third_order"}
    assert text.count("<table") >= len(METRIC_CSVS)
    # floats to 4 significant digits, not pandas' full repr
    for cell in re.findall(r"<td>-?([0-9.]+)(?:e[-+]\d+)?</td>", text):
        digits = cell.replace(".", "").lstrip("0")
        assert len(digits) <= 4 or "." not in cell, cell


def test_report_is_well_formed_html(job):
    _, path, _ = job
    checker = _parse(path.read_text(encoding="utf-8"))
    assert not checker.errors
    assert not checker.stack


@pytest.mark.slow
def test_a_failing_study_shows_in_the_report(tmp_path, monkeypatch):
    # only chapter 3 (quick), with its normal-gain CSTR run failing: the
    # large-gain study loses its comparison figure, nothing else
    monkeypatch.setattr(avscctl.studies, "STUDIES", [chapter3])
    run = Scenario.run

    def failing_run(self, **kwargs):
        if self.name == "cstr-coupled":
            raise SimulationError("solver <stopped> at t = 0.5", None, 0.5)
        return run(self, **kwargs)

    monkeypatch.setattr(Scenario, "run", failing_run)
    with pytest.raises(ReproduceError, match="run cstr-coupled") as info:
        reproduce(tmp_path, horizon=1.0, progress=None)
    err = info.value
    assert err.report == tmp_path / "report.html" and err.report.is_file()
    assert [f.what for f in err.failures] == ["run cstr-coupled"]
    text = err.report.read_text(encoding="utf-8")
    assert "1 step(s) failed" in text
    assert "SimulationError: solver &lt;stopped&gt; at t = 0.5" in text
    assert "<stopped>" not in text
    checker = _parse(text)
    assert not checker.errors and not checker.stack
    # its figures are missing under their numbers; the others are there
    for number in ["3.5", "3.6", "3.7", "3.8", "3.9", "3.15"]:
        assert f"Figure {number} \u2014" in text
        assert not (tmp_path / f"fig_3_{number[2:]}.png").exists()
    for number in ["3.1", "3.4", "3.10", "3.14", "3.16", "3.20"]:
        assert (tmp_path / f"fig_3_{number[2:]}.png").is_file()
    table = pd.read_csv(tmp_path / "chapter3_metrics.csv")
    assert "cstr-coupled" not in set(table["scenario"])
    assert len(table) == 3


@pytest.mark.parametrize("horizon", [0.0, -1.0, float("nan")])
def test_bad_horizon_is_refused_before_anything_is_written(tmp_path, horizon):
    out = tmp_path / "results"
    with pytest.raises(ValueError, match="horizon"):
        reproduce(out, horizon=horizon, progress=None)
    assert not out.exists()
