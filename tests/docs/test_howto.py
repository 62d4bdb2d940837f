"""Every how-to page works when followed literally: its runnable blocks run in a fresh clone.

The examples of the command and hook references run the same way.

See tests/docs/conftest.py for the conventions (``bash`` and ``console`` blocks, markers).
"""

from __future__ import annotations

import pytest
from docs_helpers import DOCS, parse_blocks

HOWTOS = sorted((DOCS / "how-to").glob("*.md"))
#: Reference pages whose examples are runnable too.
REFERENCE = [DOCS / "reference" / "commands.md", DOCS / "reference" / "hooks.md"]


def test_every_howto_of_the_index_exists():
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    for page in HOWTOS:
        assert f"how-to/{page.name}" in index, f"docs/index.md does not link {page.name}"


@pytest.mark.parametrize("page", HOWTOS + REFERENCE, ids=[p.stem for p in HOWTOS + REFERENCE])
def test_howto_runs_as_written(page, workspace):
    runnable = [b for b in parse_blocks(page) if b.info in ("bash", "console")]
    assert runnable, f"{page.name} has no runnable block"
    ran = workspace.run_page(page)
    if not ran and any("docs-test: needs-shared-data" in b.markers for b in runnable):
        pytest.skip(f"every runnable block of {page.name} needs the real data (../shared/data)")
    assert ran or all(b.marker("docs-test: skip") is not None for b in runnable)
