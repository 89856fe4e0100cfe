#!/usr/bin/env bash
# Where the instructions of one learned selection go on a QEMU board: builds
# the firmware with its `probes-only` feature (the golden check and the
# selection probes, no demo runs), runs it with QEMU's instruction trace
# (`-d in_asm,exec,nochain`, about 4 GB in a temporary folder, removed
# after) and prints the instructions per query of each function in the
# learned bounded search with the prepared cache (`scripts/firmware-profile.py`).
#
#   scripts/firmware-profile.sh [m4f|m3]      (default m4f; ~3 min, m3 ~10 min: its soft-float calls dominate)
#
# Needs what tests/firmware/run.sh needs, and python3.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-m4f}" in
  m4f) board=mps2-an386 target=thumbv7em-none-eabihf profile=release ;;
  m3) board=lm3s6965evb target=thumbv7m-none-eabi profile=lm3s6965 ;;
  *) sed -n '2,11p' "$0" >&2; exit 2 ;;
esac
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
(cd "$root/tests/firmware" && CARGO_TARGET_DIR="$root/tests/firmware/target/profile" \
  cargo build --quiet --profile "$profile" --target "$target" --features probes-only)
elf="$root/tests/firmware/target/profile/$target/$profile/l4kde-firmware"
nm="$(ls "$(rustc --print sysroot)"/lib/rustlib/*/bin/llvm-nm | head -n 1)"
"$nm" "$elf" >"$work/nm.txt"
qemu-system-arm -machine "$board" -nographic -semihosting-config enable=on,target=native \
  -icount shift=0 -d in_asm,exec,nochain -D "$work/trace.log" -kernel "$elf" |
  grep "learned bounded search on" | head -n 1
python3 "$root/scripts/firmware-profile.py" "$work/trace.log" "$work/nm.txt" 20
