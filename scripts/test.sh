#!/usr/bin/env bash
# Sets everything up, then lints and runs every test (unit, topic-level, closed-loop).
# Exits non-zero when lint fails, any test fails, or no test ran.
set -eo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$HYLOS_ROOT"
echo '[test] ruff check'
ruff check .
echo '[test] pytest'
set +e
python -m pytest -p no:cacheprovider --import-mode=importlib "$@" src test
rc=$?
set -e
if [ "$rc" -eq 5 ]; then echo '[test] no test ran' >&2; exit 1; fi
exit "$rc"
