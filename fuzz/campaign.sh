#!/usr/bin/env bash
# A long fuzz campaign: every target of `l4kde::fuzz` under libFuzzer, one
# after the other, each for RUNS executions (default 1 000 000), starting
# from the shipped seed corpus. Needs a nightly toolchain and cargo-fuzz
# (`cargo install cargo-fuzz`). New inputs go to target/fuzz-work/<target>
# (the shipped corpus is only read); a crash stops the campaign and leaves
# its input in fuzz/artifacts/<target>/: add it to fuzz/regressions/<target>/
# with the fix. Prints the executions of each target at the end.
#
# Usage: fuzz/campaign.sh [RUNS] [TARGET...]
# FUZZ_SECONDS=N also stops each target after N seconds (libFuzzer's
# -max_total_time).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
runs="${1:-1000000}"
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(scene bench_file weights golden dataset records)
cd "$here"
summary=()
for t in "${targets[@]}"; do
  work="$here/../target/fuzz-work/$t"
  mkdir -p "$work"
  log="$here/../target/fuzz-work/$t.log"
  start=$(date +%s)
  cargo +nightly fuzz run -O "$t" "$work" "corpus/$t" -- \
    -runs="$runs" ${FUZZ_SECONDS:+-max_total_time=$FUZZ_SECONDS} -max_len=65536 -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 2>&1 | tee "$log" | grep -E "^(#[0-9]+.*(DONE|pulse))|ERROR|panicked" || true
  status=${PIPESTATUS[0]}
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  summary+=("$(printf '%-11s %10s executions in %5s s, exit status %s' "$t" "${execs:-?}" "$(( $(date +%s) - start ))" "$status")")
  if [[ $status -ne 0 ]]; then
    printf '%s\n' "${summary[@]}"
    echo "FAIL: $t crashed; see fuzz/artifacts/$t/ and $log" >&2
    exit 1
  fi
done
printf '%s\n' "${summary[@]}"
