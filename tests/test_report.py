"""The HTML run report (usv_formation/report.py), opened in headless Chromium.

Chromium is Debian's `chromium` package; scripts/test.sh installs it (as root, with
apt-get) when it is missing.  Each render's screenshot is kept in runs/test-artifacts/.
"""
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from usv_formation import headless, montecarlo

REPO = Path(__file__).resolve().parents[1]
ARTIFACTS = REPO / "runs" / "test-artifacts"


def chromium() -> str:
    exe = shutil.which("chromium")
    if exe is None:
        why = "no chromium on PATH (scripts/test.sh installs Debian's package as root)"
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)
    return exe


def render(page: Path, shot_name: str, tmp_path: Path) -> tuple[str, np.ndarray]:
    """(the DOM after the page's scripts ran, the screenshot's pixels (H, W, 3)); the
    screenshot is kept as ARTIFACTS/shot_name."""
    import matplotlib.image as mpimg
    args = [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
            "--virtual-time-budget=20000", f"--user-data-dir={tmp_path / 'chromium'}"]
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / shot_name
    shot.unlink(missing_ok=True)
    r = subprocess.run(args + ["--window-size=1280,2400", f"--screenshot={shot}", page.as_uri()],
                       capture_output=True, text=True, timeout=180)
    assert shot.exists(), r.stderr[-2000:]
    dom = subprocess.run(args + ["--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=180).stdout
    return dom, mpimg.imread(shot)[:, :, :3]


def html_attrs(dom: str) -> dict:
    tag = re.search(r"<html[^>]*>", dom).group(0)
    return dict(re.findall(r'data-([a-z]+)="([^"]*)"', tag))


def assert_drawn(dom: str, pixels: np.ndarray, figures: int, lines_at_least: int) -> None:
    attrs = html_attrs(dom)
    assert "errors" not in attrs, f"{attrs.get('errors')} script or console error(s) on the page"
    assert attrs.get("figures") == str(figures)
    assert dom.count('class="main-svg"') >= figures          # Plotly's plot layers, one or more per figure
    assert len(re.findall(r'class="js-line"', dom)) >= lines_at_least   # the drawn lines
    ink = (pixels.mean(axis=2) < 0.9).mean()
    assert pixels.std() > 0.05 and ink > 0.02, f"a blank screenshot? ({ink:.3%} of its pixels are not white)"


def test_a_headless_report_draws_every_figure_with_no_errors(tmp_path, circle_path):
    """simulate --html with RTK sensors and the EKF: the metrics table, the paper's figures
    and the estimate's, drawn in Chromium with no error, the screenshot not blank; the page
    loads nothing from elsewhere (no network needed)."""
    scen = tmp_path / "rtk.yaml"
    scen.write_text(f"base: {circle_path}\nduration: 6\nsensors: rtk\ncontroller: {{estimator: ekf}}\n")
    assert headless.main([str(scen), "--out", str(tmp_path / "out"), "--html", "--quiet"]) == 0
    page = tmp_path / "out" / "report.html"
    text = page.read_text()
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=", text)
    assert "scripts/simulate.sh" in text and "sensors: rtk" in text
    assert "follower_2 (follower)" in text and "formation steady RMS [m]" in text
    dom, pixels = render(page, "report_headless.png", tmp_path)
    # trajectories, formation error, position, observer, commands, the estimate
    assert_drawn(dom, pixels, figures=6, lines_at_least=3 * 2)


def test_an_error_on_the_page_is_seen(tmp_path, circle_path):
    """The page's own watch: a console error while it draws shows in data-errors, so the
    test above can fail."""
    scen = tmp_path / "short.yaml"
    scen.write_text(f"base: {circle_path}\nduration: 1\n")
    assert headless.main([str(scen), "--out", str(tmp_path / "out"), "--html", "--quiet"]) == 0
    page = tmp_path / "out" / "report.html"
    page.write_text(page.read_text().replace("</body>", "<script>console.error('boom')</script></body>"))
    dom, _ = render(page, "report_error.png", tmp_path)
    assert html_attrs(dom).get("errors") == "1"


def test_a_monte_carlo_report_draws_its_histograms(tmp_path, line_path):
    scen = tmp_path / "line.yaml"
    scen.write_text(f"base: {line_path}\nduration: 3\n")
    argv = [str(scen), "--runs", "6", "--workers", "1", "--out", str(tmp_path / "mc"), "--html"]
    assert montecarlo.main(argv) == 0
    page = tmp_path / "mc" / "report.html"
    assert "scripts/montecarlo.sh " + " ".join(argv) in page.read_text()
    assert "through most of the steady window</td><td>0 (leader 0, follower_1 0, follower_2 0)" in page.read_text()
    dom, pixels = render(page, "report_montecarlo.png", tmp_path)
    attrs = html_attrs(dom)
    assert "errors" not in attrs and attrs.get("figures") == "2"
    assert dom.count('class="main-svg"') >= 2 and dom.count("class=\"point\"") >= 2     # histogram bars
    assert pixels.std() > 0.05
