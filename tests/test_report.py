"""`eomgen report`: a self-contained page with every section, and it renders in Chromium."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import pytest

from tests.conftest import GENERATED, REPO

pytest.importorskip("matplotlib")
CHROMIUM = next((c for c in ("chromium", "chromium-browser", "google-chrome") if shutil.which(c)), None)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "planar2r.html"
    r = subprocess.run([sys.executable, "-m", "derive", "report", "planar2r", "-o", str(out), "-q"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def test_sections_and_self_contained(page):
    text = page.read_text()
    for heading in ("DH table", "The arm", "Symbolic terms", "Operations per generated function",
                    "Check against independent references", "Timing"):
        assert f"<h2>{heading}</h2>" in text
    assert text.count('src="data:image/png;base64,') == 2 and text.count("<math") == 3
    assert not re.search(r"(src|href)=\"(https?:)?//", text) and "<script" not in text
    assert "FAILED" not in text and text.count('class="ok"') >= 20
    ops = json.loads((GENERATED / "planar2r" / "manifest.json").read_text())["operations"]
    for name, o in ops.items():                      # the same counts as generation writes
        assert f"<td class=\"l\">{name}</td><td>{o['adds']}</td><td>{o['muls']}</td>" in text


def test_six_joints_skip_the_formulas(tmp_path):
    out = tmp_path / "puma.html"
    r = subprocess.run([sys.executable, "-m", "derive", "report", "puma560", "-o", str(out), "-q",
                        "--states", "2", "--no-pinocchio"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "<h2>Symbolic terms</h2>" not in text and "<h2>Timing</h2>" in text


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium (Debian: apt install chromium)")
def test_renders_in_headless_chromium(page, tmp_path):
    import matplotlib.image as mpimg
    shot = tmp_path / "shot.png"
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                        "--no-first-run", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync", "--enable-logging=stderr",
                        "--v=0", f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1100,2000",
                        f"--screenshot={shot}", page.as_uri()],
                       capture_output=True, text=True, timeout=120)
    assert shot.is_file(), r.stderr[-2000:]
    console = [line for line in r.stderr.splitlines() if "CONSOLE" in line]
    assert console == []                              # no console errors or messages
    img = mpimg.imread(shot)
    assert img.shape[0] > 1000 and img.std() > 0.05   # not blank
