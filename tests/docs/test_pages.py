"""The pages hang together: every relative link resolves, and the model page numbers the paper's equations."""

from __future__ import annotations

import re

import pytest
from docs_helpers import DOCS, REPO

PAGES = sorted(DOCS.rglob("*.md")) + [REPO / "README.md"]
LINK = re.compile(r"\]\((?P<target>[^)#\s]+)(?:#[^)]*)?\)")


def _anchor(heading: str) -> str:
    return re.sub(r"[^a-z0-9 _-]", "", heading.strip().lower()).replace(" ", "-")


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(REPO)) for p in PAGES])
def test_relative_links_resolve(page):
    text = page.read_text(encoding="utf-8")
    for match in LINK.finditer(text):
        target = match["target"]
        if "://" in target or target.startswith("mailto:"):
            continue
        assert (page.parent / target).exists(), f"{page.name}: broken link {target}"
    for target, anchor in re.findall(r"\]\(([^)#\s]+\.md)#([^)]+)\)", text):
        headings = re.findall(
            r"^#+ (.+)$", (page.parent / target).read_text(encoding="utf-8"), re.M
        )
        assert anchor in {_anchor(h) for h in headings}, (
            f"{page.name}: no heading #{anchor} in {target}"
        )


def test_the_model_page_numbers_every_equation_of_the_paper():
    text = (DOCS / "explanation" / "probabilistic-model.md").read_text(encoding="utf-8")
    numbers = [int(n) for n in re.findall(r"\((\d+)\)\s*$", text, re.M)]
    assert numbers == list(range(1, 26)), numbers


def test_the_readme_links_the_documentation():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    for page in [
        "docs/index.md",
        "docs/tutorial/first-tracker.md",
        "docs/reference/hooks.md",
        "docs/explanation/probabilistic-model.md",
    ]:
        assert f"({page})" in readme, page
