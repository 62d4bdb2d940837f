"""The configuration reference is generated from the schemas and conf/: the checked-in page matches.

Regenerate with ``python docs/gen_reference.py``.
"""

from __future__ import annotations

import importlib.util

from docs_helpers import DOCS


def load_generator():
    spec = importlib.util.spec_from_file_location("gen_reference", DOCS / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_checked_in_config_reference_is_the_generated_one():
    generator = load_generator()
    expected = generator.generate()
    actual = (DOCS / "reference" / "config.md").read_text(encoding="utf-8")
    assert actual == expected, (
        "docs/reference/config.md is out of date: run python docs/gen_reference.py"
    )


def test_the_page_names_every_key_of_the_particle_filter_and_its_components():
    from dataclasses import fields, is_dataclass

    from cuetrack.filtering.motion import ConstantVelocityParams
    from cuetrack.filtering.settings import ParticleFilterParams

    def keys(schema, prefix=""):
        for f in fields(schema):
            default = getattr(schema(), f.name)
            if is_dataclass(default):  # a settings group: tracker.loss.time_s, ...
                yield from keys(type(default), f"{prefix}{f.name}.")
            elif f.name != "_name" and not f.name.endswith("_params"):
                yield f"{prefix}{f.name}"

    text = (DOCS / "reference" / "config.md").read_text(encoding="utf-8")
    names = list(keys(ParticleFilterParams))
    assert "refine.cues" in names and "loss.time_s" in names
    for name in names:
        assert f"| `{name}` |" in text, name
    for f in fields(ConstantVelocityParams):
        assert f"| `motion_params.constant_velocity.{f.name}` |" in text, f.name


def test_every_key_has_its_description_from_the_schema():
    """Each row of every key table has a meaning, and it comes from the schema, not the page."""
    text = (DOCS / "reference" / "config.md").read_text(encoding="utf-8")
    rows = [ln for ln in text.splitlines() if ln.startswith("| `") and ln.count(" | ") >= 3]
    assert len(rows) > 100
    blank = [
        ln.split(" | ")[0] for ln in rows if not ln.rstrip().rstrip("|").strip().split("|")[-1]
    ]
    assert blank == [], f"keys without a description in their schema: {blank}"


def test_only_the_filters_pending_descriptions_are_outside_their_schemas():
    """The generator holds no descriptions of its own but the particle filter's, whose schemas
    are being restructured (#20, core-filter); they move into the schemas there."""
    generator = load_generator()
    owners = {cls for cls, _ in generator.PENDING_IN_SCHEMA}
    assert owners <= {"ParticleFilterParams", "ConstantVelocityParams"}, owners
    assert not hasattr(generator, "FALLBACK")
