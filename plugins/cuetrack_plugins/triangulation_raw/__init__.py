"""cuetrack plugin: triangulation_raw."""
