# Detection helpers for scripts/setup.sh, kept in their own file so that
# tests/setup/detect_test.sh can run them against fixture folders.
# Source it; it defines functions only.

# The folders clang-sys (bindgen's loader) searches, in its order, after
# LIBCLANG_PATH and `llvm-config --libdir`. LIBCLANG_SEARCH_DIRS (space-separated)
# replaces them, for tests/setup/detect_test.sh.
libclang_default_dirs() {
  local d
  if [ -n "${LIBCLANG_SEARCH_DIRS:-}" ]; then
    for d in $LIBCLANG_SEARCH_DIRS; do echo "$d"; done
    return 0
  fi
  for d in /usr/local/lib /usr/local/lib64 /usr/lib /usr/lib64 \
    /usr/lib/x86_64-linux-gnu /usr/lib/aarch64-linux-gnu /usr/lib/*-linux-gnu \
    /usr/lib/llvm-*/lib /usr/local/llvm*/lib /usr/lib64/llvm; do
    [ -d "$d" ] && echo "$d"
  done
  return 0
}

# find_libclang [DIR...]: print the first libclang shared library bindgen would
# load, searching LIBCLANG_PATH (a folder, or a file in it), then the given
# folders (default: llvm-config's libdir and libclang_default_dirs). The names
# are clang-sys's on Linux: libclang.so, libclang-N.so, libclang.so.N,
# libclang-N.so.M. libclang-cpp.so.N (the C++ library) never counts: bindgen
# cannot load it. Returns 1 when none is found.
find_libclang() {
  local dirs=() d f base
  if [ -n "${LIBCLANG_PATH:-}" ]; then
    if [ -f "$LIBCLANG_PATH" ]; then dirs+=("$(dirname "$LIBCLANG_PATH")"); else dirs+=("$LIBCLANG_PATH"); fi
  fi
  if [ $# -gt 0 ]; then
    dirs+=("$@")
  else
    if [ -z "${LIBCLANG_SEARCH_DIRS:-}" ] && command -v llvm-config >/dev/null 2>&1; then
      dirs+=("$(llvm-config --libdir 2>/dev/null)")
    fi
    while IFS= read -r d; do dirs+=("$d"); done < <(libclang_default_dirs)
  fi
  for d in "${dirs[@]}"; do
    [ -d "$d" ] || continue
    for f in "$d"/libclang.so "$d"/libclang-*.so "$d"/libclang.so.* "$d"/libclang-*.so.*; do
      [ -e "$f" ] || continue
      base=$(basename "$f")
      case "$base" in
        libclang-cpp*) continue ;;
      esac
      echo "$f"
      return 0
    done
  done
  return 1
}

# have_python_venv PYTHON: true when PYTHON can create a virtual environment
# with pip (Debian's python3 needs python3-venv for ensurepip).
have_python_venv() {
  "$1" -c 'import venv, ensurepip' >/dev/null 2>&1
}

# have_dejavu_fontconfig: fontconfig's development files (plotters links it)
# and a DejaVu font for the plot labels.
have_dejavu_fontconfig() {
  pkg-config --exists fontconfig 2>/dev/null && fc-list 2>/dev/null | grep -qi dejavu
}
