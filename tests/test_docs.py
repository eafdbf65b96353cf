"""The README is a front page whose commands are CI's (its example is run from the built
wheel: test_wheel.py), and the manual (docs/) builds from its own pages, the docstrings
and the argparse parser without a single Sphinx warning (-W), carrying what it promises."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from tests.conftest import REPO

README = REPO / "README.md"
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _blocks(text: str, language: str) -> list[str]:
    """The fenced code blocks of `language` in Markdown `text`, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```", text, flags=re.M | re.S)


def _ci_commands() -> list[str]:
    """The command lines .ci/run runs, as a user would type them (without `|| exit 1`)."""
    lines = (REPO / ".ci" / "run").read_text().splitlines()
    return [re.sub(r"\s*\|\|\s*exit 1\s*$", "", line) for line in lines
            if line.startswith("python3 -m venv")]


def test_readme_is_a_front_page():
    assert len(README.read_text().splitlines()) <= 250


def test_no_page_includes_the_readme():
    for page in sorted((REPO / "docs").glob("*.md")):
        text = page.read_text()
        assert not re.search(r"```\{include\}\s*\S*README", text), page.name
        assert "../README.md" not in text, page.name


def test_readme_gives_the_two_commands_ci_runs():
    ci = _ci_commands()
    assert len(ci) == 2, ci
    assert ci[0].endswith(".venv/bin/eomgen check puma560"), ci[0]
    assert ci[1].endswith(".venv/bin/python -m pytest"), ci[1]
    given = [line for line in README.read_text().splitlines() if line.startswith("python3 -m venv")]
    assert given == ci


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path):
    for module in ("sphinx", "myst_parser", "sphinxarg"):
        pytest.importorskip(module)
    out = tmp_path / "html"
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                        "-d", str(tmp_path / "doctrees"), str(REPO / "docs"), str(out)],
                       capture_output=True, text=True, cwd=tmp_path,
                       env=dict(os.environ, PYTHONDONTWRITEBYTECODE="1"))
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    cli = (out / "cli.html").read_text()
    for option in ("--twist-rate", "--symbolic-inertia", "--scheduler", "--lock"):  # from argparse
        assert option in cli, option
    api = (out / "api.html").read_text()
    for name in ("load_robot", "derive_model", "Rayleigh", "DecoupledArm", "inverse_dynamics"):
        assert name in api, name
    tutorial = (out / "tutorial.html").read_text()
    assert "pendulum" in tutorial and "<img" in tutorial
    assert (out / "_images").is_dir() and any((out / "_images").iterdir())
    conventions = (out / "conventions.html").read_text()
    for name in ("computeRNEADerivatives", "jacob0", "LOCAL_WORLD_ALIGNED", "gravload"):
        assert name in conventions, name
    for page in ("start", "inputs", "generated", "backends", "derivatives", "identification",
                 "analysis", "derivation", "speed", "verification", "security",
                 "contributing", "changes"):
        assert (out / f"{page}.html").is_file(), page
