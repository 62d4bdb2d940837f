# The static gates of .ci/run, run by `pre-commit run --all-files` or on every `git commit` after
# `pre-commit install`. Local hooks: they use the project's own venv (.venv, with the `test` extra
# that pins ruff and mypy), so nothing is downloaded and the versions are CI's.
repos:
  - repo: local
    hooks:
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check
        language: system
        types: [python]
        files: ^(framework|plugins|tests|benchmarks)/
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
        files: ^(framework|plugins|tests|benchmarks)/
      - id: mypy
        name: mypy (framework/, plugins/)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false  # mypy checks the whole of [tool.mypy] files, as CI does
        always_run: true
