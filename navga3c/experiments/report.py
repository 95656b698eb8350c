"""Keeps the generated tables of ``docs/results.md`` in step with the run folders: the text between
``<!-- generated: NAME -->`` and ``<!-- end: NAME -->`` is replaced by the file it names."""

from __future__ import annotations

import re
from functools import partial
from pathlib import Path


def _between_markers(body: str, match: re.Match[str]) -> str:
    return match.group(1) + body + match.group(2)


def embed_generated(document: Path, sections: dict[str, Path]) -> list[str]:
    """Replace each marked section of ``document`` by the text of its file; returns the names replaced."""
    if not document.is_file():
        return []
    text, replaced = document.read_text(), []
    for name, source in sections.items():
        pattern = re.compile(rf"(<!-- generated: {re.escape(name)} -->\n).*?(<!-- end: {re.escape(name)} -->)", re.S)
        if pattern.search(text):
            body = source.read_text()
            text = pattern.sub(partial(_between_markers, body), text)
            replaced.append(name)
    document.write_text(text)
    return replaced
