"""Following the tutorial literally on a fresh clone works.

The test clones this repository into a temporary folder and runs every runnable block of
docs/tutorial/first-tracker.md there, in order, with the installed commands (the clone's
``.venv`` links to the running environment: CI made it with the README's test command).
"""

from __future__ import annotations

import re

from docs_helpers import DOCS, INSTALL_PREFIX, REPO, Workspace, commands_of, parse_blocks

TUTORIAL = DOCS / "tutorial" / "first-tracker.md"


def readme_install_line() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    match = re.search(r"<!-- main-command -->\n```[a-z]*\n(.*?)\n```", text, re.S)
    assert match, "README.md has no <!-- main-command --> block"
    return match.group(1).strip()


def test_the_tutorial_installs_with_the_readmes_line():
    commands = [c for b in parse_blocks(TUTORIAL) if b.info == "bash" for c, _ in commands_of(b)]
    installs = [c for c in commands if c.startswith(INSTALL_PREFIX)]
    assert installs == [readme_install_line()]
    assert commands[0] == installs[0], "installing is the tutorial's first command"


def test_following_the_tutorial_on_a_fresh_clone_works(tmp_path, scene_cache):
    workspace = Workspace(tmp_path, scene_cache)
    ran = workspace.run_page(TUTORIAL)
    assert any("cuetrack-track" in c for c in ran) and any("cuetrack-simulate" in c for c in ran)
    assert (workspace.clone / "walk.csv").read_text().startswith("frame,t,x,y,z")
    assert (workspace.clone / "scene_tracks.csv").is_file()
