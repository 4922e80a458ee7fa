"""report.html rendered in headless Chromium (apt `chromium`, tools/setup.sh): the page's script
ran without error and drew its figures, and the screenshot holds the title, the trace colours in
their panels and the Sankey image. A blank page or one whose script fails is caught (the last
test breaks the page on purpose and checks that these checks fail)."""
import json
import re
import shutil
import subprocess
import sys
from html import unescape
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

sys.path.insert(0, str(Path(__file__).parent))
from test_report import make_run  # noqa: E402

from evsim import report_html, report_plots  # noqa: E402
from evsim.report import write_report  # noqa: E402

WIDTH = 1280
BUDGET_MS = 30000  # virtual time for the scripts; plotly needs about one second of it


def chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is not installed (tools/setup.sh installs the apt package)")
    return exe


def browse(html, *args, height=1000, fragment=""):
    """Run headless Chromium on the file (URL #fragment) with `args`; its stdout."""
    cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           "--mute-audio", "--no-first-run", f"--window-size={WIDTH},{height}",
           "--host-resolver-rules=MAP * ~NOTFOUND",  # no network: the page must not need it
           f"--virtual-time-budget={BUDGET_MS}", *args, html.resolve().as_uri() + fragment]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def rendered(html, fragment=""):
    """What the page's script reported after it ran: the figure count, each part's box and
    the points each trace's actual speed has on screen."""
    dom = browse(html, "--dump-dom", fragment=fragment)
    error = re.search(r'data-error="([^"]*)"', dom)
    assert error is None, unescape(error.group(1))
    state = re.search(r'data-rendered="([^"]*)"', dom)
    assert state is not None, "the page's script never finished drawing"
    return json.loads(unescape(state.group(1)))


def screenshot(html, height, path):
    """A screenshot of the page's top `height` pixels as an RGB float array."""
    browse(html, f"--screenshot={path}", height=height)
    return imread(path)[:, :, :3]


def hex_rgb(colour):
    return np.array([int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])


def share_of(img, box, colour, tol=0.12):
    """Share of the pixels in box (x, y, w, h) within tol of colour (each channel)."""
    x, y, w, h = (int(round(v)) for v in box)
    region = img[y:y + h, x:x + w]
    return float(np.all(np.abs(region - hex_rgb(colour)) <= tol, axis=2).mean())


def panel(box, k, n=len(report_html.PANELS), top=40, bottom=50, gap=0.035):
    """The box of panel k (0 = top) of the interactive trace (the layout's margins, domains)."""
    x, y, w, h = box
    plot_h = h - top - bottom
    ph = (1 - gap * (n - 1)) / n
    y0 = y + top + k * (ph + gap) * plot_h
    return (x + 70, y0, w - 90, ph * plot_h)


def check_page(html, shot, state=None):
    """The checks on a rendered report of one run named `run`; raises AssertionError."""
    state = state or rendered(html)
    rects = state["rects"]
    assert state["figures"] == 2, state  # the trace and the energy per cycle
    height = int(max(rects["run-sankey"][1] + rects["run-sankey"][3], rects["run0-trace"][1] +
                     rects["run0-trace"][3])) + 20
    img = screenshot(html, height, shot)
    # the title: dark text on white
    assert share_of(img, rects["title"], "#000000", tol=0.35) > 0.01
    trace = rects["run0-trace"]
    speed, soc, volts = panel(trace, 0), panel(trace, 1), panel(trace, 2)
    style = {key: line["color"] for key, _, _, _, line in report_html.SERIES}
    # the actual speed and, drawn on top, its reference, both in the speed panel and only there
    assert share_of(img, speed, style["v"]) > 0.02
    assert share_of(img, speed, style["v_ref"]) > 0.003
    assert share_of(img, soc, style["v_ref"]) < 0.001
    assert share_of(img, soc, style["soc"]) > 0.002
    # the terminal voltage (wide) and the bus voltage (thin, dotted, black) on it
    assert share_of(img, volts, style["v_terminal"]) > 0.005
    assert share_of(img, volts, style["v_bus"], tol=0.3) > 0.001
    # the Sankey image: its source node and at least one band's colour
    sankey = rects["run-sankey"]
    assert sankey[3] > 200
    assert share_of(img, sankey, report_plots.SOURCE_COLOUR) > 0.002
    assert share_of(img, sankey, report_plots.LOSS_COLOURS[0]) > 0.002
    # the table of flows too small to draw sits right under it
    table = rects["run-sankey-table"]
    assert 0 <= table[1] - (sankey[1] + sankey[3]) < 60
    return img


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("html")
    run = make_run(tmp / "run", duration_s=8000)
    _, html = write_report(tmp / "report", [run], title="Rendered report")
    return html


@pytest.fixture(scope="module")
def state(report):
    return rendered(report)


def test_report_html_renders(report, state, tmp_path):
    text = report.read_text()
    assert text.count(report_html.plotly_js()) == 1  # inlined, once
    text = text.replace(report_html.plotly_js(), "")  # its own modebar links to plotly.com
    # self-contained: nothing to fetch (and browse() runs Chromium with every host unresolvable)
    assert re.search(r"""(src|href)=["']?(https?:|//)""", text) is None
    img = check_page(report, tmp_path / "shot.png", state)
    assert img.shape[1] == WIDTH


def test_zoom_shows_every_row(report, state):
    """The overview of the 8000-row trace draws at most 2 * BUCKETS points a series (each
    bucket's minimum and maximum); zoomed to 3 minutes it draws every one of its rows."""
    assert state["points"] == {"run0": 2 * report_html.BUCKETS}
    state = rendered(report, fragment="#zoom=1,1.05")  # 3600-3780 s
    assert 181 <= state["points"]["run0"] <= 183  # rows 3600..3780 (and one beyond each end)


def test_broken_page_fails_the_checks(report, tmp_path):
    """The checks are not vacuous: a page whose script throws, and one without plotly.js."""
    text = report.read_text()
    for what, broken in (("script error", text.replace("Plotly.newPlot(div, data(",
                                                       "Plotly.nope(div, data(")),
                         ("no plotly", text.replace("typeof Plotly === 'undefined'", "true")),
                         ("no lines", text.replace("mode: 'lines'", "mode: 'none'"))):
        assert broken != text, what
        page = tmp_path / f"{what.replace(' ', '_')}.html"
        page.write_text(broken)
        with pytest.raises(AssertionError):
            check_page(page, tmp_path / "broken.png")
