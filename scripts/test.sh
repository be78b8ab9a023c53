#!/usr/bin/env bash
# Sets everything up, then lints and runs every test (unit, topic-level, closed-loop).
# Exits non-zero when lint fails, any test fails, or no test ran.
#
# Without arguments pytest runs twice: every test but the `serial` ones on
# HYLOS_TEST_WORKERS workers (default 2, pytest-xdist; one test file per worker at a
# time, so a file's module fixtures run once; longest first, conftest.py), then the
# `serial` ones (timing-sensitive: real-time rigs) alone on the machine. Arguments go to
# one plain pytest run instead, over the files they name, or over src and test when they
# name none (`bash scripts/test.sh -m 'not closed_loop'`,
# `bash scripts/test.sh test/test_docs.py`).
set -eo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$HYLOS_ROOT"
echo '[test] ruff check'
ruff check .
PYTEST=(python -m pytest -p no:cacheprovider --import-mode=importlib)
set +e
if [ "$#" -gt 0 ]; then
  named=0
  for arg in "$@"; do
    if [ -e "${arg%%::*}" ]; then named=1; fi
  done
  if [ "$named" -eq 0 ]; then set -- "$@" src test; fi
  echo '[test] pytest'
  "${PYTEST[@]}" "$@"
  rc=$?
  if [ "$rc" -eq 5 ]; then echo '[test] no test ran' >&2; exit 1; fi
  exit "$rc"
fi
workers=${HYLOS_TEST_WORKERS:-2}
echo "[test] pytest on $workers workers: every test but the serial ones"
"${PYTEST[@]}" -n "$workers" --dist loadfile --no-loadscope-reorder -m 'not serial' src test
parallel=$?
echo '[test] pytest alone: the serial tests'
"${PYTEST[@]}" -m serial src test
serial=$?
set -e
if [ "$parallel" -eq 5 ] && [ "$serial" -eq 5 ]; then echo '[test] no test ran' >&2; exit 1; fi
for rc in "$parallel" "$serial"; do
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 5 ]; then exit "$rc"; fi
done
exit 0
