"""The ``face`` cue: Viola-Jones faces found near the particle cloud, triangulated, as a 3D measurement."""
