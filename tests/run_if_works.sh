#!/bin/sh
# run_if_works.sh FEATURE PROBE... --then TEST...
# Runs the probe of a host feature (umockdev's preload, a network namespace, ...); when it works,
# runs the test and returns its status; when it does not, says so loudly and exits 77, which ctest
# reports as skipped (SKIP_RETURN_CODE 77). The host never decides a failure, and the probe is
# bounded (10 s) so that a broken feature cannot hang the suite.
feature=$1
shift
probe=""
while [ $# -gt 0 ] && [ "$1" != "--then" ]; do
  probe="$probe '$1'"
  shift
done
[ "${1:-}" = "--then" ] || { echo "usage: run_if_works.sh FEATURE PROBE... --then TEST..." >&2; exit 2; }
shift
if ! out=$(eval "timeout --kill-after=2 10 $probe" 2>&1); then
  echo "SKIPPED: $feature does not work on this host: probe$probe failed:"
  echo "$out" | tail -n 5
  exit 77
fi
exec "$@"
