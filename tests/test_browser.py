"""The report as a reader's browser shows it: a small results folder (two engines, two scenarios,
a sweep) reported and opened in the machine's headless Chromium. Nothing may go wrong on the page,
and the check must see it when something does."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from PIL import Image

from commands.cli import main
from reports import report
from reports.browser import BROWSER_VARIABLE, INSTALL, PageCheck, check_page, check_pages

PUSH = ["--set", "push.time=1", "--set", "push.recovery_window=1.5", "--set", "push.baseline_window=0.5"]


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("browser") / "out"
    assert (
        main(
            [
                "run",
                "--no-progress",
                "--engine",
                "mujoco,pybullet",
                "--scenario",
                "flat,push",
                "--duration",
                "2.5",
                *PUSH,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    # a name past 64 characters, cut and hashed: no place to break it (make bench's previous defaults have such names)
    assert (
        main(
            [
                "run",
                "--no-progress",
                "--engine",
                "pybullet",
                "--scenario",
                "swing_high",
                "--duration",
                "2.5",
                "--out",
                str(out),
                "--set",
                "controller.com_gains.kp=400",
                "--set",
                "controller.com_gains.kd=40",
                "--set",
                "controller.swing.step_delay=0",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "sweep",
                "dt",
                "--no-progress",
                "--engine",
                "mujoco",
                "--set",
                "duration=0.5",
                "--set",
                "settle_time=0",
                "--set",
                "sweep.steps=0.001,0.002",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert main(["report", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def checked(out: Path) -> PageCheck:
    return check_page(out / "report" / "index.html", out / "report" / "screenshots")


def test_the_report_opens_in_chromium_without_a_problem(out: Path, checked: PageCheck) -> None:
    assert checked.problems == []
    assert checked.images >= 6  # figs. 3-6 of flat, fig. 8 of push, the dt sweep's
    assert checked.tables >= 5
    assert checked.file_links == 3 * 5 + 2  # each run's recording, summary and time series; results.csv and the sweep's table
    for shot, width in zip(checked.screenshots, (1280, 760)):
        assert shot.parent == out / "report" / "screenshots"
        with Image.open(shot) as image:
            assert image.size[0] == width and image.size[1] > 3000  # the whole page, not the window


def broken(out: Path, name: str, change: tuple[str, str]) -> Path:
    """A copy of the report beside it (its links still lead into the folder) with one change."""
    page = out / f"report-{name}" / "index.html"
    page.parent.mkdir(exist_ok=True)
    text = (out / "report" / "index.html").read_text()
    assert change[0] in text
    page.write_text(text.replace(change[0], change[1], 1))
    return page


BREAKAGES = {  # name -> (text of the page, what replaces it, the problem the check must name)
    "image": ("data:image/png;base64,", "data:image/png;base64,AAAA", "image 1 (Fig. 3: CoM phase portraits"),
    "script": ("</body>", "<script>document.title = figure.caption;</script></body>", "script error: figure is not defined"),
    "console": ("</body>", "<script>console.error('no data')</script></body>", "console error: no data"),
    "link": ("/summary.json'>", "/summary.jsn'>", "link to a file that does not exist: "),
    "request": ("</body>", "<img src='missing.png' alt='x'></body>", "request failed: file://"),
    "table": ("<tbody>", "<tbody></tbody></table><table><tbody>", "has no rows"),
    "overflow": ("white-space: pre-wrap; overflow-wrap: anywhere; }", "}", "a pre box overflows by"),
    "long name": ("p, li { overflow-wrap: anywhere; }", "", "a li box overflows by"),  # a run name past 64 characters
}


def test_the_check_sees_what_a_reader_would_meet(out: Path, checked: PageCheck) -> None:
    pages = {name: broken(out, name, (text, replacement)) for name, (text, replacement, _) in BREAKAGES.items()}
    for name, check in zip(pages, check_pages(list(pages.values()))):
        problem = BREAKAGES[name][2]
        assert any(problem in line for line in check.problems), (name, check.problems)
        assert all(line.endswith((" at 1280 px", " at 760 px")) for line in check.problems)
        assert len(check.problems) <= 2 * 3, (name, check.problems)  # that breakage alone (a missing image: 3 ways), at each width


def test_a_figure_cut_short_is_seen_though_the_browser_shows_it_blank_at_its_full_size(out: Path, checked: PageCheck) -> None:
    text = (out / "report" / "index.html").read_text()
    figure = re.search(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    assert figure is not None
    page = broken(out, "truncated", (figure.group(1), figure.group(1)[:2000]))
    (check,) = check_pages([page])
    assert [line for line in check.problems if "is cut short" in line] == [
        f"image 1 (data:image/png;base64,{figure.group(1)[:38]}) is cut short: OSError: image file is truncated at 1280 px"
    ], check.problems


def test_a_machine_without_a_browser_is_told_how_to_get_one(out: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("PATH", str(out))  # no browser there
    monkeypatch.delenv(BROWSER_VARIABLE, raising=False)
    assert main(["report", "--check", "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "no Chromium or Chrome on this machine" in error and INSTALL in error
    assert shutil.which("chromium") is None


def test_report_check_exits_non_zero_on_a_problem(out: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    assert main(["report", "--check", "--out", str(out)]) == 0
    assert "0 problem(s)" in capsys.readouterr().out
    copy = shutil.copytree(out, tmp_path / "out")
    written = report.to_html
    monkeypatch.setattr(
        report, "to_html", lambda title, blocks: written(title, blocks).replace("</body>", "<script>figure.draw()</script></body>")
    )
    assert main(["report", "--check", "--out", str(copy)]) == 1
    printed = capsys.readouterr()
    assert "2 problem(s)" in printed.out and "script error: figure is not defined at 1280 px" in printed.err  # at each width
    assert (copy / "report" / "screenshots" / "index-760.png").is_file()
