"""Files and sequences, in the formats of ``docs``/``formats.md`` (import the submodules).

- :mod:`cuetrack.io.calibration` ``calibration.yml`` (OpenCV YAML): ``read_calibration``,
  ``write_calibration``, ``validate_rig``,
  ``OpenCVYamlLoader``.
- :mod:`cuetrack.io.sequence` ``SequenceFolder`` (a :class:`~cuetrack.interfaces.Source`),
  ``check_sequence``, ``SequenceWarning``.
- :mod:`cuetrack.io.sequence_writer` ``SequenceWriter``.
- :mod:`cuetrack.io.groundtruth` ``GroundTruth``, ``read_groundtruth``, ``write_groundtruth``.
- :mod:`cuetrack.io.timestamps` ``read_timestamps``, ``write_timestamps``, ``frame_times``.
- :mod:`cuetrack.io.sequence_meta` ``SequenceMeta``, ``read_sequence_meta``, ``write_sequence_meta``.
- :mod:`cuetrack.io.tracks` ``TracksWriter``, ``read_tracks``.
- :mod:`cuetrack.io.caliscope` ``caliscope_rig``, ``read_camera_array``, ``import_caliscope``.

Nothing is imported here, so ``import cuetrack.io.tracks`` does not pull in OpenCV.
"""
