"""The Python examples of the README and of the documentation site (docs/) run as written,
the site builds with warnings as errors, and the demo command works."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from nonholo_envs.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").rglob("*.md"))]
#: (page, index in the page, code) of every python block
BLOCKS = [(page.relative_to(ROOT).as_posix(), i, code) for page in PAGES
          for i, code in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(),
                                              flags=re.S))]


def test_readme_and_docs_have_examples():
    assert sum(page == "README.md" for page, _, _ in BLOCKS) >= 1
    assert len(BLOCKS) >= 10


@pytest.mark.parametrize("page,index,code", BLOCKS,
                         ids=[f"{page}[{i}]" for page, i, _ in BLOCKS])
def test_example_runs(page, index, code, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT if "agents/benchmark" in code else tmp_path)  # files it writes
    exec(compile(code, f"{page} block {index}", "exec"), {})


def test_docs_site_builds_strictly(tmp_path):
    """``mkdocs build --strict``: every page, link, API entry and the generated command-line
    reference, warnings as errors."""
    import subprocess
    import sys

    pytest.importorskip("mkdocs")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d",
                           str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                          timeout=600, env={**__import__("os").environ,
                                            "NO_MKDOCS_2_WARNING": "1"})
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    site = tmp_path / "site"
    for page in ("index.html", "envs/disk-track/index.html", "cli/index.html",
                 "api/index.html"):
        assert (site / page).is_file(), page
    track = (site / "envs/disk-track/index.html").read_text()
    assert "Action space" in track and "Version History" in track
    assert "nonholo train --help" in (site / "cli/index.html").read_text() or (
        "usage: nonholo train" in (site / "cli/index.html").read_text())


def test_demo_command_writes_figure_and_numbers(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--seconds", "2"]) == 0
    png = tmp_path / "demo.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    numbers = json.loads((tmp_path / "demo.json").read_text())
    assert numbers["disk_final_contact_gap_exact_vs_printed_m"] > 0.0
    assert 0.0 < numbers["crane_final_x_m"] < 20.0  # 2 s of a 10 s transport
    assert "wrote" in capsys.readouterr().out


def test_demo_rejects_bad_arguments():
    with pytest.raises(SystemExit):
        main(["demo", "--seconds", "-1"])
    with pytest.raises(SystemExit):
        main(["frobnicate"])


def test_license_citation_and_typing_markers_ship():
    """The LICENSE the metadata names, a valid CITATION.cff, and py.typed in each package
    (listed as package data, so a wheel carries them)."""
    import yaml

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    root = Path(__file__).resolve().parents[1]
    meta = tomllib.loads((root / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT"  # SPDX (PEP 639)
    assert meta["project"]["license-files"] == ["LICENSE"]
    assert (root / "LICENSE").read_text().startswith("MIT License")
    cff = yaml.safe_load((root / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["version"] == meta["project"]["version"]
    assert cff["references"][0]["title"] == "Control of the motion of nonholonomic systems"
    data = meta["tool"]["setuptools"]["package-data"]
    for package in ("nonholo_envs", "baselines", "agents"):
        assert (root / package / "py.typed").is_file() and "py.typed" in data[package]


def test_readme_headline_is_the_committed_benchmark_report():
    """The README's results tables are committed reports' headlines, copied verbatim (they
    cannot drift from `nonholo benchmark report DIR`): the default benchmark's, and any
    other block naming its report."""
    text = README.read_text()
    marker = "<!-- benchmark-headline: benchmarks/results/default/report/headline.md -->\n"
    assert marker in text
    blocks = text.split("<!-- benchmark-headline: ")[1:]
    for block in blocks:
        path, rest = block.split(" -->\n", 1)
        assert "<!-- /benchmark-headline -->" in rest, path
        table = rest.split("<!-- /benchmark-headline -->", 1)[0]
        assert table == (ROOT / path).read_text(), path
