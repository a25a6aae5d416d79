# pre-commit install   (then ruff, and mypy on src, run on every commit; `pre-commit run --all-files` runs them on the tree)
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8   # the ruff the test extra installs here
    hooks:
      - id: ruff
        args: [--fix]
        files: ^(src|tests|benchmarks|docs/examples)/
      - id: ruff-format
        files: ^(src|tests|benchmarks|docs/examples)/
  # mypy src with the project's environment (numpy's and numba's own types; [tool.mypy] in pyproject.toml)
  - repo: local
    hooks:
      - id: mypy
        name: mypy src
        entry: mypy src
        language: system
        pass_filenames: false
        files: ^src/.*\.py$
