"""Code that a page quotes from a file (``<!-- excerpt: PATH -->``) is quoted verbatim."""

from __future__ import annotations

import pytest
from docs_helpers import DOCS, REPO, parse_blocks

PAGES = sorted(DOCS.rglob("*.md"))
EXCERPTS = [
    (page, block, block.marker("excerpt:"))
    for page in PAGES
    for block in parse_blocks(page)
    if block.marker("excerpt:") is not None
]


def test_the_howto_pages_quote_their_examples():
    quoted = {path for _, _, path in EXCERPTS}
    assert "tests/example_plugin/src/cuetrack_edge_cue/random_walk.py" in quoted
    assert "tests/example_plugin/src/cuetrack_edge_cue/cue.py" in quoted


@pytest.mark.parametrize("page, block, path", EXCERPTS, ids=[b.id for _, b, _ in EXCERPTS])
def test_excerpt_is_verbatim(page, block, path):
    source = REPO / path
    assert source.is_file(), f"{block.id}: {path} does not exist"
    assert block.body.strip() and block.body in source.read_text(encoding="utf-8"), (
        f"{block.id} misquotes {path}"
    )
