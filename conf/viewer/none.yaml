# No viewer (the default): nothing is imported, nothing slows the run.
defaults:
  - /schema/viewer/none@_here_
  - _self_
