#!/usr/bin/env bash
# Installs what the build and the tests need on a fresh machine, then does nothing else.
# System packages (Debian/Ubuntu names), each only when missing:
#   libclang-dev      bindgen in fmi-sys loads libclang (libclang-cpp does not count)
#   pkg-config, libfontconfig1-dev, fonts-dejavu-core   plot labels (plotters)
#   valgrind          scripts/valgrind.sh, run by the test command
#   python3-venv      creating target/venv (ensurepip)
#   calculix-ccx      the finite-element solver behind the skirt compliance (src/elastic)
# then a Python virtual environment in target/venv with scripts/requirements.txt.
# As root it installs everything missing in one apt-get call; otherwise it names every
# missing package in one message and exits 1. Safe to rerun.
# SETUP_DRY_RUN=1 prints what is missing and exits (0 when nothing is); SETUP_UID
# pretends another user id (tests).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/detect.sh

PY=${PYTHON:-python3}
missing=()
if ! find_libclang >/dev/null; then missing+=(libclang-dev); fi
if ! command -v pkg-config >/dev/null 2>&1; then missing+=(pkg-config); fi
if ! have_dejavu_fontconfig; then missing+=(libfontconfig1-dev fonts-dejavu-core); fi
if ! command -v valgrind >/dev/null 2>&1; then missing+=(valgrind); fi
if ! have_python_venv "$PY"; then missing+=(python3-venv); fi
if ! command -v ccx >/dev/null 2>&1; then missing+=(calculix-ccx); fi
if [ ${#missing[@]} -gt 0 ]; then
  # deduplicate, keep order
  mapfile -t missing < <(printf '%s\n' "${missing[@]}" | awk '!seen[$0]++')
fi

if [ "${SETUP_DRY_RUN:-0}" = 1 ]; then
  if [ ${#missing[@]} -gt 0 ]; then echo "missing: ${missing[*]}"; else echo "missing: none"; fi
  exit 0
fi

if [ ${#missing[@]} -gt 0 ]; then
  if [ "${SETUP_UID:-$(id -u)}" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "setup: installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "setup: missing system packages: ${missing[*]}" >&2
    echo "setup: install them as root, e.g.: sudo apt-get install ${missing[*]}" >&2
    exit 1
  fi
  if ! find_libclang >/dev/null; then
    echo "setup: libclang-dev is installed but no libclang shared library was found; set LIBCLANG_PATH" >&2
    exit 1
  fi
fi

VENV=target/venv
REQ=scripts/requirements.txt
if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV"
  mkdir -p target
  "$PY" -m venv "$VENV"
fi
stamp="$VENV/.requirements-installed"
if [ ! -f "$stamp" ] || ! cmp -s "$REQ" "$stamp"; then
  echo "setup: installing Python packages from $REQ"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q -r "$REQ"
  cp "$REQ" "$stamp"
fi
