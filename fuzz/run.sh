#!/usr/bin/env bash
# Replays every target's seeds and past crash inputs (regressions/), then fuzzes every target for a
# fixed time from its seeds, two targets at a time (one a core).
#   fuzz/run.sh [BUILD_DIR] [SECONDS]     (defaults: build-asan, 20)
# New inputs go to a scratch copy, so the repository's corpus stays as it is. A crash prints its
# log and keeps its input in BUILD_DIR/fuzz/artifacts/<target>/; the exit status is then 1.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
seconds=${2:-20}
targets=(rig marker_set subject model config recording markers_csv c3d trc qtm_tsv control
  node_wire)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
artifacts="$build/fuzz/artifacts"
mkdir -p "$artifacts"
artifacts=$(cd "$artifacts" && pwd)

fuzz_one() {
  local t=$1 bin="$build/fuzz/fuzz_$1"
  mkdir -p "$work/$t" "$artifacts/$t"
  local inputs=("$PWD/fuzz/corpus/$t")
  [[ -d fuzz/regressions/$t ]] && inputs+=("$PWD/fuzz/regressions/$t")
  if ! "$bin" -runs=0 "${inputs[@]}" >"$work/$t.replay.log" 2>&1; then
    echo "fuzz: $t: a seed or past crash input fails again"
    tail -n 60 "$work/$t.replay.log"
    return 1
  fi
  if "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$artifacts/$t/" "$work/$t" "$PWD/fuzz/corpus/$t" >"$work/$t.log" 2>&1; then
    echo "fuzz: $t: $(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$t.log" |
      grep -o '[0-9]*$') runs in ${seconds} s, no crash"
  else
    echo "fuzz: $t: CRASH (input kept in $artifacts/$t/)"
    tail -n 60 "$work/$t.log"
    return 1
  fi
}
export -f fuzz_one
export build seconds work artifacts
printf '%s\n' "${targets[@]}" | xargs -P 2 -I{} bash -c 'fuzz_one {}'
