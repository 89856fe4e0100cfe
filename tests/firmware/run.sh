#!/usr/bin/env bash
# Builds the firmware for both QEMU boards, runs it, and fails unless each
# board prints exactly the result lines that the host prints for the same
# demo runs (`cargo run -p l4kde-core --example demo_digest`). Also checks
# that a panic and a hard fault end QEMU with status 1 instead of hanging,
# that the image is linked with flip-link (the stack below the statics) and
# that a deliberate stack overflow (`crash=overflow`) ends in a hard fault
# with status 1 and the statics intact, and reports flash, RAM,
# instruction counts and run times.
#
# Usage: tests/firmware/run.sh            (from anywhere in the repository)
# Needs: rustup targets thumbv7em-none-eabihf and thumbv7m-none-eabi,
#        qemu-system-arm, flip-link (`cargo install flip-link`), and (for
#        the size table) the llvm-tools component.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
timeout_s="${L4KDE_QEMU_TIMEOUT:-600}"
out="$here/target/qemu"
mkdir -p "$out"

# QEMU board name, Rust target and Cargo profile (Cargo.toml says why the
# lm3s6965evb has its own)
boards=(
  "mps2-an386 thumbv7em-none-eabihf release"
  "lm3s6965evb thumbv7m-none-eabi lm3s6965"
)

now() { echo "${EPOCHREALTIME/,/.}"; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }

llvm_size="$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-size 2>/dev/null | head -n 1 || true)"
llvm_nm="$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-nm 2>/dev/null | head -n 1 || true)"
[[ -n "$llvm_nm" ]] || llvm_nm="$(command -v nm || true)"
if ! command -v flip-link >/dev/null; then
  echo "FAIL: flip-link is not installed (cargo install flip-link)" >&2
  exit 1
fi

# address_of ELF SYMBOL: the symbol's address as a decimal number.
address_of() {
  local hex
  hex=$("$llvm_nm" "$1" | awk -v s="$2" '$3 == s { print $1 }' | head -n 1)
  [[ -n "$hex" ]] && echo $((16#$hex))
}

echo "== host: demo_digest"
t=$(now)
# The test profile (opt-level 2) reuses what `cargo test --workspace` built.
(cd "$root" && cargo run --profile test --quiet -p l4kde-core --example demo_digest) >"$out/host.txt"
echo "   $(since "$t") s"
cat "$out/host.txt"
if [[ ! -s "$out/host.txt" ]]; then
  echo "FAIL: the host printed no result lines" >&2
  exit 1
fi

failed=0
summary=()
for entry in "${boards[@]}"; do
  read -r board target profile <<<"$entry"
  elf="$here/target/$target/$profile/l4kde-firmware"
  qemu=(qemu-system-arm -machine "$board" -nographic
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf")

  echo "== $board ($target): build"
  t=$(now)
  # From the crate's folder, so that its .cargo/config.toml (the flip-link
  # linker) applies.
  (cd "$here" && cargo build --profile "$profile" --quiet --target "$target")
  echo "   $(since "$t") s"
  stack_top=$(address_of "$elf" _stack_start)
  statics=$(address_of "$elf" __sdata)
  if [[ -n "$llvm_nm" && -n "$stack_top" && -n "$statics" && $stack_top -le $statics ]]; then
    printf '   OK: flip-link layout, the stack (top %#x) lies below the statics (%#x)\n' "$stack_top" "$statics"
  else
    echo "FAIL: $board's image is not linked with flip-link (stack top ${stack_top:-?}, statics ${statics:-?})" >&2
    failed=1
  fi

  echo "== $board: run"
  t=$(now)
  status=0
  timeout "$timeout_s" "${qemu[@]}" >"$out/$board.txt" 2>"$out/$board.stderr" || status=$?
  run_s=$(since "$t")
  cat "$out/$board.txt"
  echo "   exit status $status, $run_s s"
  if [[ $status -ne 0 ]]; then
    echo "FAIL: $board exited with status $status" >&2
    cat "$out/$board.stderr" >&2
    failed=1
  fi
  grep -v '^#' "$out/$board.txt" >"$out/$board.results" || true
  if diff -u "$out/host.txt" "$out/$board.results" >"$out/$board.diff"; then
    echo "   OK: $board prints exactly the host's result lines"
  else
    echo "FAIL: $board's result lines differ from the host's:" >&2
    cat "$out/$board.diff" >&2
    failed=1
  fi

  for crash in panic fault overflow; do
    status=0
    timeout 30 "${qemu[@]}" -append "crash=$crash" >"$out/$board.$crash.txt" 2>/dev/null || status=$?
    want='^(panic|hard fault):'
    # An overflow must end in the hard fault handler with the statics intact.
    [[ $crash == overflow ]] && want='^hard fault: the statics above the stack are intact$'
    if [[ $status -eq 1 ]] && grep -qE "$want" "$out/$board.$crash.txt"; then
      echo "   OK: crash=$crash reported and exited with status 1"
    else
      echo "FAIL: crash=$crash on $board: exit status $status (want 1 with a message)" >&2
      cat "$out/$board.$crash.txt" >&2
      failed=1
    fi
  done

  # Flash = everything loaded into flash (vector table, code, read-only data,
  # .data's initial image); static RAM = .data + .bss + .uninit.
  flash="?" ; ram="?"
  if [[ -n "$llvm_size" ]]; then
    read -r flash ram < <("$llvm_size" -A "$elf" | awk '
      $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" { f += $2 }
      $1 == ".data" { f += $2; r += $2 }
      $1 == ".bss" || $1 == ".uninit" { r += $2 }
      END { print f, r }')
  fi
  stack=$(sed -n 's/^# ram: .*stack_peak=\([0-9]*\).*/\1/p' "$out/$board.txt")
  ram_size=$(sed -n 's/^# ram: .* of \([0-9]*\)$/\1/p' "$out/$board.txt")
  summary+=("$(printf '%-12s %-22s flash %6s B  static RAM %6s B  stack peak %5s B  of %8s B RAM  qemu %6s s' \
    "$board" "$target" "$flash" "$ram" "${stack:-?}" "${ram_size:-?}" "$run_s")")
  while read -r line; do
    summary+=("    $line")
  done < <(sed -n -e 's/^# \(.* seed=[0-9]*\) instructions=\([0-9]*\) stack=\([0-9]*\)$/\1: \2 instructions, stack \3 B/p' \
                 -e 's/^# \(golden check\) instructions=\([0-9]*\)$/\1: \2 instructions/p' \
                 -e 's/^# \(one .*\)$/\1/p' "$out/$board.txt")
done

echo "== summary"
printf '%s\n' "${summary[@]}"
if [[ $failed -ne 0 ]]; then
  echo "FAIL: firmware check" >&2
  exit 1
fi
echo "OK: both boards agree with the host"
