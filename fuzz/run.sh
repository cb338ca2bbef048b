#!/usr/bin/env bash
# Runs every fuzz target for FUZZ_SECONDS each, one after another (the machine's cores are
# shared), from the committed seed corpus. New inputs go to BUILD/corpus/<target> (the committed
# seeds are never modified); a finding is saved as BUILD/artifacts/<target>/crash-… and fails the run.
set -euo pipefail
BUILD=${1:?build dir}
SECONDS_EACH=${2:-20}
HERE=$(cd "$(dirname "$0")" && pwd)
TARGETS=${FUZZ_TARGETS:-"pcd csv scenario dataset config detections kitti bag mcap"}
status=0
for t in $TARGETS; do
  mkdir -p "$BUILD/corpus/$t" "$BUILD/artifacts/$t"
  echo "fuzz: $t for ${SECONDS_EACH}s"
  if ! "$BUILD/fuzz_$t" -max_total_time="$SECONDS_EACH" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/$t/" "$BUILD/corpus/$t" "$HERE/corpus/$t" \
       > "$BUILD/fuzz_$t.log" 2>&1; then
    echo "fuzz: $t FOUND A PROBLEM (see $BUILD/fuzz_$t.log and $BUILD/artifacts/$t/)"
    tail -40 "$BUILD/fuzz_$t.log"
    status=1
  else
    grep -E "stat::number_of_executed_units|stat::new_units_added" "$BUILD/fuzz_$t.log" | tr '\n' ' '
    echo
  fi
done
exit $status
