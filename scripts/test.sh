#!/usr/bin/env bash
# Set up (virtual environment + install) and run the test suite: every test, `slow` ones included, on 2 workers
# that take the next test as they finish one (tests marked with one xdist_group run on one worker, in turn);
# pytest-timeout fails a test that runs past its limit (pyproject.toml); the 15 slowest are listed at the end.
# Extra arguments go to pytest.
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
set +e
python -m pytest -n 2 --dist loadgroup --durations=15 "$@"
rc=$?
set -e
# pytest's exit 5 means "no tests collected": that is a failure of the suite, not a pass.
if [ "$rc" -eq 5 ]; then echo "no tests were collected" >&2; exit 1; fi
exit "$rc"
