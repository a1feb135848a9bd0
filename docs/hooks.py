"""MkDocs hooks: ``<!-- nonholo-help -->`` in a page becomes the ``--help`` of every command,
taken from the parser itself, so the command-line page never goes stale; ``<!-- readme -->``
becomes the README (the site's home page), its links made relative to the site."""

from __future__ import annotations

import contextlib
import io

MARK = "<!-- nonholo-help -->"
README = "<!-- readme -->"


def _help(argv: list[str]) -> str:
    from nonholo_envs.cli import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.suppress(SystemExit):
        main([*argv, "--help"])
    return buf.getvalue().rstrip()


def _readme() -> str:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    text = text.replace("](docs/", "](").replace("](CHANGELOG.md)", "](changelog.md)")
    return text.replace("[CITATION.cff](CITATION.cff)", "`CITATION.cff`")


def on_page_markdown(markdown: str, page, config, files) -> str:
    if README in markdown:
        markdown = markdown.replace(README, _readme())
    if MARK not in markdown:
        return markdown
    import os

    os.environ.setdefault("COLUMNS", "100")
    blocks = [f"```text\n$ nonholo --help\n{_help([])}\n```"]
    for command in ("demo", "reproduce", "bench", "train", "compare", "imitate", "ship",
                    "card", "benchmark run", "benchmark report"):
        argv = command.split()
        blocks.append(f"### `nonholo {command}`\n\n```text\n{_help(argv)}\n```")
    return markdown.replace(MARK, "\n\n".join(blocks))
