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
