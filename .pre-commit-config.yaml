# `pre-commit install` once; the hooks then run ruff on the staged files of each commit.
# rev must match the ruff pin in pyproject.toml (the `test` extra), so that the hook, `make lint`
# and CI agree.  The configuration itself is read from pyproject.toml ([tool.ruff*]).
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.5
    hooks:
      - id: ruff-check
      - id: ruff-format
