"""`eomgen report`: a self-contained page with every section, and it renders in Chromium."""

from __future__ import annotations

import json
import os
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
    r = subprocess.run([sys.executable, "-m", "eomgen", "report", "planar2r", "-o", str(out), "-q"],
                       cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def test_sections_and_self_contained(page):
    text = page.read_text()
    for heading in ("DH table", "The arm", "Symbolic terms", "Operations per generated function",
                    "Check against independent references", "Timing"):
        assert f"<h2>{heading}</h2>" in text
    assert text.count('src="data:image/png;base64,') == 2
    for label in ("M₁₁", "M₁₂", "M₂₂", "g₁", "g₂", "C₁₁", "C₁₂", "C₂₁"):   # C₂₂ = 0
        assert f"<mi>{label}</mi><mo>=</mo>" in text
    assert "<mi>M₂₁</mi>" not in text and "<mi>C₂₂</mi>" not in text
    assert not re.search(r"(src|href)=\"(https?:)?//", text) and "<script" not in text
    assert "FAILED" not in text and text.count('class="ok"') >= 20
    ops = json.loads((GENERATED / "planar2r" / "manifest.json").read_text())["operations"]
    for name, o in ops.items():                      # the same counts as generation writes
        assert f"<td class=\"l\">{name}</td><td>{o['adds']}</td><td>{o['muls']}</td>" in text


def test_exact_numbers_lines_that_fit_and_the_plane(page):
    """The table's exact numbers read back (1/12, not 0.0833333; integers without .0),
    no formula line wider than the page's LINE_CHARS, and the planar arm drawn in its
    plane."""
    from eomgen.derive.present.report import LINE_CHARS
    text = page.read_text()
    assert "<td>0, 1/12, 1/12, 0, 0, 0</td>" in text and "<td>-0.5, 0, 0</td>" in text
    assert "0.0833" not in text and "1.0</td>" not in text
    # M11 = cos(q2) + 5/3 for 1 m, 1 kg rods: 1/3 + 1/12 + 1 + 1/4 + 1/12, by hand
    m11 = re.search(r"<mi>M₁₁</mi>(.*?)</math>", text).group(1)
    assert "<mi>cos</mi>" in m11 and "<mfrac><mn>5</mn><mn>3</mn></mfrac>" in m11
    assert "1.66666" not in text
    for row in re.findall(r"<mtr>(.*?)</mtr>", text):
        visible = re.sub(r"<[^>]+>", "", row)
        assert len(visible) <= 2 * LINE_CHARS, visible
    assert text.count("in the x0-y0 plane (revolute axes along z0)") == 2


def test_exact_dh_angles(tmp_path):
    out = tmp_path / "puma.html"
    r = subprocess.run([sys.executable, "-m", "eomgen", "report", "puma560", "-o", str(out), "-q",
                        "--no-pinocchio", "--states", "1"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "<td>π/2</td>" in text and "<td>-π/2</td>" in text and "1.5708" not in text
    assert "orange: the z axes of the frames" in text      # a spatial arm drawn in 3-D


def test_six_joints_skip_the_formulas(tmp_path):
    out = tmp_path / "puma.html"
    r = subprocess.run([sys.executable, "-m", "eomgen", "report", "puma560", "-o", str(out), "-q",
                        "--states", "2", "--no-pinocchio"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "<h2>Symbolic terms</h2>" not in text and "<h2>Timing</h2>" in text


# .ci/run installs Chromium and sets this: there the test must run, not skip
REQUIRED = os.environ.get("EOMGEN_REQUIRE_CHROMIUM") == "1"
# Injected into a copy of the page (the report itself has no script): what the browser
# laid out, written into the DOM that --dump-dom prints.
PROBE = """<pre id="probe"></pre><script>
window.addEventListener("load", () => {
  const box = e => e.getBoundingClientRect();
  document.getElementById("probe").textContent = JSON.stringify({
    images: [...document.images].map(i => [i.complete, i.naturalWidth, box(i).width]),
    fractions: [...document.querySelectorAll("mfrac")].map(f => box(f).height),
    identifiers: [...document.querySelectorAll("mi")].map(f => box(f).height),
    formulas: [...document.querySelectorAll("math")].map(m => [box(m).width, box(m).height]),
    scroll: document.documentElement.scrollWidth, inner: window.innerWidth});
});
</script>"""


def _chromium(tmp_path, *args):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-dev-shm-usage", "--disable-quic",
                           "--no-first-run", "--disable-background-networking",
                           "--disable-component-update", "--disable-sync", "--enable-logging=stderr",
                           "--v=0", f"--user-data-dir={tmp_path / 'profile'}",
                           "--window-size=1100,2000", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(CHROMIUM is None and not REQUIRED,
                    reason="no Chromium (Debian: apt install chromium)")
def test_renders_in_headless_chromium(page, tmp_path):
    """What a reader sees in a real browser: no console messages, a page that is not
    blank, both drawings decoded at full size, the MathML laid out as mathematics
    (fractions stacked: taller than the identifiers beside them) and nothing wider than
    the window (no sideways scrolling)."""
    assert CHROMIUM, "EOMGEN_REQUIRE_CHROMIUM=1 but no chromium on PATH"
    import matplotlib.image as mpimg
    shot = tmp_path / "shot.png"
    r = _chromium(tmp_path, f"--screenshot={shot}", page.as_uri())
    assert shot.is_file(), r.stderr[-2000:]
    console = [line for line in r.stderr.splitlines() if "CONSOLE" in line]
    assert console == []                              # no console errors or messages
    img = mpimg.imread(shot)
    assert img.shape[0] > 1000 and img.std() > 0.05   # not blank
    probed = tmp_path / "probed.html"
    probed.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    r = _chromium(tmp_path, "--dump-dom", probed.as_uri())
    found = re.search(r'<pre id="probe">([^<]+)</pre>', r.stdout)
    assert found, r.stderr[-2000:]
    seen = json.loads(found.group(1).replace("&quot;", '"'))
    assert len(seen["images"]) == 2 and all(done and width >= 400 and shown >= 400
                                            for done, width, shown in seen["images"])
    assert len(seen["formulas"]) >= 8 and all(w > 50 and h > 10 for w, h in seen["formulas"])
    fractions, identifiers = sorted(seen["fractions"]), sorted(seen["identifiers"])
    assert fractions and fractions[len(fractions) // 2] > 1.5 * identifiers[len(identifiers) // 2]
    assert seen["scroll"] <= seen["inner"]
