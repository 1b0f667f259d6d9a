#!/usr/bin/env bash
# Set up (as scripts/test.sh) and run ruff: the linter and the formatter's check (settings in pyproject.toml).
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
ruff check .
ruff format --check .
