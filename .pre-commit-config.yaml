# Hooks run by `pre-commit install` before each commit (pre-commit is not a project
# dependency: `pip install pre-commit`). CI does not run these; it runs `make test`, which
# checks ruff (lint and format) and mypy with the same settings from pyproject.toml.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
        args: [src, tests, benchmarks, examples]
        pass_filenames: false
      - id: ruff-format
  - repo: https://github.com/pre-commit/mirrors-mypy
    rev: v2.4.1
    hooks:
      - id: mypy
        # the [tool.mypy] section of pyproject.toml names the files to check
        args: []
        pass_filenames: false
        additional_dependencies: [numpy>=1.24, pytest>=7.4, types-PyYAML]
