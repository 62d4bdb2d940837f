"""Progress bars only where somebody watches them.

A bar on a terminal is useful; in a log file (a sweep's worker output, CI, ``2> log``) tqdm's
carriage-return redraws become megabytes of one line. Every command's ``progress`` option goes
through here: on by default, shown only when standard error is a terminal.
"""

from __future__ import annotations

import sys
from typing import Any


def progress_bar(iterable: Any = None, *, enabled: bool = True, **kwargs: Any) -> Any:
    """A ``tqdm`` bar (``kwargs`` as tqdm's), disabled unless ``enabled`` and stderr is a terminal."""
    from tqdm import tqdm

    return tqdm(iterable, disable=not (enabled and sys.stderr.isatty()), **kwargs)
