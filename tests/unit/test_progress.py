"""Progress bars show on a terminal only (a log file must not fill with redraws)."""

from __future__ import annotations

import io
import sys

from cuetrack.progress import progress_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_is_drawn_on_a_terminal_only(monkeypatch):
    for stream, enabled, drawn in [
        (_Terminal(), True, True),
        (io.StringIO(), True, False),
        (_Terminal(), False, False),
    ]:
        monkeypatch.setattr(sys, "stderr", stream)
        with progress_bar(total=3, enabled=enabled, desc="frames", file=stream) as bar:
            for _ in range(3):
                bar.update()
        assert ("frames" in stream.getvalue()) == drawn, (enabled, type(stream).__name__)
