#!/usr/bin/env bash
# Whole-tool timing of the modulus and validation speed targets on the bundled paper data (release build):
#   fit-modulus + validate (no bootstrap) ≤ 1 s;  validate's bootstrap of 1000 resamples ≤ 10 s.
# Prints the best of 3 wall-clock runs of each, with the machine's core count.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
cargo build --release --quiet --bin tendon-bench
bin=target/release/tendon-bench
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

best() { # best-of-3 wall time in seconds of the command given
  local b=999999
  for _ in 1 2 3; do
    local s e
    s=$(date +%s.%N); "$@" >/dev/null 2>&1 || true; e=$(date +%s.%N)
    b=$(python3 -c "print(min($b, $e - $s))")
  done
  printf '%.3f' "$b"
}

fit=$(best "$bin" fit-modulus --out "$tmp/fm")
val=$(best "$bin" validate --bootstrap 0 --out "$tmp/v0")
both=$(python3 -c "print(f'{$fit + $val:.3f}')")
boot_total=$(best "$bin" validate --bootstrap 1000 --out "$tmp/v1000")
boot=$(python3 -c "print(f'{$boot_total - $val:.3f}')")
echo "machine: $(nproc) cores, $(uname -m)"
printf '%-52s %8s s  (target ≤ 1 s)\n' "fit-modulus + validate --bootstrap 0" "$both"
printf '%-52s %8s s\n' "  fit-modulus" "$fit"
printf '%-52s %8s s\n' "  validate --bootstrap 0" "$val"
printf '%-52s %8s s  (target ≤ 10 s)\n' "bootstrap of 1000 resamples (validate 1000 − 0)" "$boot"
