#!/usr/bin/env bash
# Set up (virtual environment + install) and run the test suite. Extra arguments go to pytest.
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
set +e
python -m pytest -n 2 "$@"
rc=$?
set -e
# pytest's exit 5 means "no tests collected": that is a failure of the suite, not a pass.
if [ "$rc" -eq 5 ]; then echo "no tests were collected" >&2; exit 1; fi
exit "$rc"
