"""Run the code blocks of the documentation's pages against the installed commands.

Conventions of the pages (docs/index.md repeats them for writers):

- A fenced block whose info string is ``bash`` is runnable: each command (a line, or lines joined
  by a trailing ``\\``; ``#`` starts a comment) runs in order and must exit with status 0.
- A ``console`` block holds ``$ command`` lines, each followed by its expected output. Every
  expected line must appear, in order, in the command's output (stdout and stderr together); ``...`` inside a line
  matches any text, a line that is just ``...`` any number of lines. If the expected output ends
  with a ``cuetrack: `` line (an error), the command must exit with status 2, else 0.
- ``<!-- file: PATH -->`` right before a block writes the block's text to PATH (relative to the
  working directory) before the blocks after it run.
- ``<!-- docs-test: skip REASON -->`` right before a block: not run (live cameras, a cluster,
  installing packages). ``<!-- docs-test: needs-shared-data -->``: run only where the real data
  (``../shared/data``) exists.
- Blocks without an info string, or with another language, are illustrations and are not run.

The commands run from a fresh clone of the repository (``git clone`` of this checkout) whose
``.venv`` is a link to the running environment (or ``.venv/bin`` to the interpreter's scripts
folder outside a venv), so
``.venv/bin/cuetrack-track`` is the installed command; ``../shared`` links to the real data where it exists. Commands of
cuetrack get extra overrides that make scenes tiny (``SMALL``), so that the pages' own defaults
(full scenes) stay what a user runs while the suite stays fast.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCS = REPO / "docs"
SHARED_DATA = Path(os.environ.get("CUETRACK_SHARED_DATA", REPO.parent / "shared" / "data"))
BIN = Path(sys.executable).parent

# The test modules import these helpers as ``docs_helpers`` (pytest runs with
# --import-mode=importlib, so a conftest is not importable by its own name).
sys.modules.setdefault("docs_helpers", sys.modules[__name__])

#: Extra arguments appended to a command of the pages when the tests run it (tiny scenes).
SMALL: dict[str, list[str]] = {
    "cuetrack-track": ["n_frames=8", "max_frames=8", "progress=false"],
    "cuetrack-simulate": ["n_frames=8", "progress=false"],
    "cuetrack-eval": [
        "n_frames=8",
        "max_frames=8",
        "scene.width=160",
        "scene.height=120",
        "progress=false",
        "report.plots=false",
    ],
    "cuetrack-import": ["max_frames=8"],
    "cuetrack-render-video": ["max_frames=8", "progress=false"],
}

#: How the install line of README.md and the tutorial starts (the tests do not re-install).
INSTALL_PREFIX = "python3 -m venv .venv && "

ENV_ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")
FENCE = re.compile(r"^```(?P<info>[^\n`]*)\n(?P<body>.*?)^```\s*$", re.S | re.M)
MARKER = re.compile(r"<!--\s*(?P<text>.*?)\s*-->\s*$", re.S)


@dataclass
class Block:
    """One fenced block of a page and the markers right before it."""

    page: str
    line: int
    info: str
    body: str
    markers: list[str] = field(default_factory=list)

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"

    def marker(self, prefix: str) -> str | None:
        return next((m[len(prefix) :].strip() for m in self.markers if m.startswith(prefix)), None)


def parse_blocks(path: Path) -> list[Block]:
    """Every fenced block of the page ``path``, with the HTML-comment markers above it."""
    text = path.read_text(encoding="utf-8")
    blocks = []
    for match in FENCE.finditer(text):
        before = text[: match.start()].rstrip().splitlines()
        markers = []
        while (
            before and before[-1].strip().startswith("<!--") and before[-1].strip().endswith("-->")
        ):
            marker = MARKER.search(before.pop().strip())
            markers.append(marker["text"] if marker else "")
        line = text.count("\n", 0, match.start()) + 1
        blocks.append(Block(path.name, line, match["info"].strip(), match["body"], markers))
    return blocks


def commands_of(block: Block) -> list[tuple[str, list[str]]]:
    """``(command, expected output lines)`` of a bash or console block."""
    lines = block.body.splitlines()
    out: list[tuple[str, list[str]]] = []
    if block.info == "bash":
        buffer = ""
        for line in lines:
            buffer += line.rstrip()
            if buffer.endswith("\\"):
                buffer = buffer[:-1] + " "
                continue
            command = _strip_comment(buffer).strip()
            if command:
                out.append((command, []))
            buffer = ""
        return out
    for line in lines:
        if line.startswith("$ "):
            out.append((line[2:].strip(), []))
        elif out:
            out[-1][1].append(line)
    return out


def _strip_comment(line: str) -> str:
    """``line`` without a trailing ``# comment`` (a ``#`` after a blank, outside quotes)."""
    quote = ""
    for i, char in enumerate(line):
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i]
    return line


def small(command: str) -> str:
    """``command`` with the tiny-scene overrides of its cuetrack command appended."""
    if any(op in command for op in ("|", "&&", ";", ">")):
        return command
    tokens = shlex.split(command)
    first = next((i for i, t in enumerate(tokens) if not ENV_ASSIGNMENT.match(t)), len(tokens))
    name = Path(tokens[first]).name if first < len(tokens) else ""
    if name not in SMALL or "--help" in tokens or any(t.startswith("--cfg") for t in tokens):
        return command
    extra = SMALL[name]
    if "source=cameras" in tokens:  # no scene to shrink: n_frames would be refused as unused
        extra = [e for e in extra if not e.startswith("n_frames=")]
    return shlex.join([*tokens, *extra])


def output_matches(expected: list[str], actual: str) -> str | None:
    """None if the expected lines appear in order in ``actual``; else the first missing line."""
    got = actual.splitlines()
    position = 0
    for want in [w for w in expected if w.strip()]:
        if want.strip() == "...":
            continue
        pattern = re.compile(".*".join(re.escape(part.strip()) for part in want.split("...")))
        while position < len(got) and not pattern.search(got[position]):
            position += 1
        if position == len(got):
            return want
        position += 1
    return None


class Workspace:
    """A fresh clone of the repository to run a page's commands in."""

    def __init__(self, root: Path, cache: Path) -> None:
        self.root = root
        self.clone = root / "cuetrack"
        if not (REPO / ".git").exists():
            pytest.skip(f"{REPO} is not a git checkout: the docs tests run from a clone of it")
        subprocess.run(
            ["git", "clone", "--quiet", "--no-hardlinks", str(REPO), str(self.clone)],
            check=True,
            capture_output=True,
        )
        # .venv/bin/<command> is the running environment's command: the venv itself (Python
        # finds its site-packages from the venv's pyvenv.cfg), else the interpreter's scripts.
        if sys.prefix != sys.base_prefix:
            (self.clone / ".venv").symlink_to(sys.prefix, target_is_directory=True)
        else:
            (self.clone / ".venv").mkdir()
            (self.clone / ".venv" / "bin").symlink_to(BIN, target_is_directory=True)
        if SHARED_DATA.is_dir():
            (root / "shared").symlink_to(SHARED_DATA.parent, target_is_directory=True)
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("CUETRACK_")}
        self.env.update(CUETRACK_CACHE=str(cache), PYTHONUNBUFFERED="1", COLUMNS="120")

    def run(self, command: str, timeout: float = 240) -> subprocess.CompletedProcess:
        return subprocess.run(
            ["bash", "-c", command],
            cwd=self.clone,
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,  # one stream, in the order a terminal shows it
            text=True,
            timeout=timeout,
        )

    def run_page(self, page: Path) -> list[str]:
        """Run every runnable block of ``page`` in order; returns the commands run."""
        ran: list[str] = []
        for block in parse_blocks(page):
            target = block.marker("file:")
            if target is not None:
                path = self.clone / target
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(block.body, encoding="utf-8")
                continue
            if block.info not in ("bash", "console") or block.marker("docs-test: skip") is not None:
                continue
            if "docs-test: needs-shared-data" in block.markers and not SHARED_DATA.is_dir():
                continue
            for command, expected in commands_of(block):
                ran.append(command)
                self.check(block, command, expected)
        return ran

    def check(self, block: Block, command: str, expected: list[str]) -> None:
        if command.startswith(INSTALL_PREFIX):
            # The install line: the environment exists already (CI made it with the README's
            # test command); run what follows the installation.
            command = command.rsplit("&& ", 1)[1]
        proc = self.run(small(command))
        output = proc.stdout
        shown = [w for w in expected if w.strip() and w.strip() != "..."]
        # An error ends the output: the command must fail when the expected output ends in one.
        want_code = 2 if shown and shown[-1].startswith("cuetrack: ") else 0
        where = f"{block.id}: `{command}`"
        assert proc.returncode == want_code, f"{where} exited {proc.returncode}:\n{output[-3000:]}"
        missing = output_matches(expected, output)
        assert missing is None, (
            f"{where}: expected line not in the output: {missing!r}\n{output[-3000:]}"
        )


@pytest.fixture(scope="session")
def scene_cache(tmp_path_factory) -> Path:
    """One simulator cache for the whole docs suite: each tiny scene renders once."""
    return tmp_path_factory.mktemp("scene-cache")


@pytest.fixture(scope="session")
def workspace(tmp_path_factory, scene_cache) -> Workspace:
    """A fresh clone shared by the how-to pages (each page cleans up after itself by name)."""
    return Workspace(tmp_path_factory.mktemp("docs-workspace"), scene_cache)
