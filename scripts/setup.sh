#!/usr/bin/env bash
# Installs the Debian packages tendon-bench needs to build and test, when they are missing:
#   libopencv-dev (OpenCV 4.6), clang + libclang-dev (for the opencv crate's bindings),
#   pkg-config, and with --test also chromium (the report test renders report.html headless)
#   and the rustfmt and clippy toolchain components (through rustup, when rustup is present).
# Safe to run repeatedly: it does nothing when everything is present.
set -euo pipefail

want_test=0
[ "${1:-}" = "--test" ] && want_test=1

missing=()
have_pkg() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
for p in libopencv-dev clang libclang-dev pkg-config; do
  have_pkg "$p" || missing+=("$p")
done
# Packages only the test suite needs: Debian's Chromium, which renders report.html headless.
test_packages=(chromium)
if [ "$want_test" = 1 ]; then
  for p in "${test_packages[@]}"; do
    have_pkg "$p" || missing+=("$p")
  done
fi

if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  if [ "$(id -u)" != 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
      echo "setup: need root (or sudo) to install: ${missing[*]}" >&2; exit 1
    fi
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The toolchain components scripts/test.sh gates on (cargo fmt --check, cargo clippy).
if [ "$want_test" = 1 ] && command -v rustup >/dev/null 2>&1; then
  installed="$(rustup component list --installed 2>/dev/null || true)"
  for c in rustfmt clippy; do
    if ! grep -q "^$c-" <<<"$installed"; then
      echo "setup: adding rust component $c" >&2
      rustup component add "$c"
    fi
  done
fi

pkg-config --exists opencv4 || { echo "setup: opencv4 not found by pkg-config" >&2; exit 1; }
