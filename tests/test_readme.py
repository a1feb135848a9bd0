"""The README's Python examples run as written, and the demo command works."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from nonholo_envs.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_has_examples():
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, capsys):
    exec(compile(BLOCKS[index], f"README.md block {index}", "exec"), {})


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
