#!/usr/bin/env bash
# Tests scripts/lib/detect.sh (what scripts/setup.sh decides to install) against fixture
# folders made here: libclang must be found the way bindgen's clang-sys finds it, and
# libclang-cpp (the clang C++ library, which bindgen cannot load) must never count.
# Prints "N passed, M failed"; exits 1 on any failure.
set -uo pipefail
cd "$(dirname "$0")/../.."
. scripts/lib/detect.sh

root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
mk() { mkdir -p "$root/$1"; shift_dir=$1; shift; for f in "$@"; do : >"$root/$shift_dir/$f"; done; }
mk cpp-only libclang-cpp.so.14 libclang-cpp.so.14.0.6
mk versioned libclang-14.so.1
mk soname libclang.so.1
mk plain libclang.so
mk dash libclang-16.so
mk empty
mk mixed libclang-cpp.so.14 libclang-14.so.14.0.6

passed=0 failed=0
check() { # name expected(found|missing) [expected-file] -- dirs...
  local name=$1 want=$2 file=$3; shift 4
  local got status
  got=$(find_libclang "$@"); status=$?
  if [ "$want" = missing ]; then
    if [ $status -ne 0 ] && [ -z "$got" ]; then passed=$((passed + 1)); echo "ok   $name"
    else failed=$((failed + 1)); echo "FAIL $name: found '$got'"; fi
  else
    if [ $status -eq 0 ] && [ "$(basename "$got")" = "$file" ]; then passed=$((passed + 1)); echo "ok   $name"
    else failed=$((failed + 1)); echo "FAIL $name: got '$got' (status $status), want $file"; fi
  fi
}

(
  unset LIBCLANG_PATH
  check "only libclang-cpp.so.14: not libclang" missing - -- "$root/cpp-only"
  check "libclang-14.so.1 is found" found libclang-14.so.1 -- "$root/versioned"
  check "libclang.so.1 is found" found libclang.so.1 -- "$root/soname"
  check "libclang.so is found" found libclang.so -- "$root/plain"
  check "libclang-16.so is found" found libclang-16.so -- "$root/dash"
  check "empty folder: missing" missing - -- "$root/empty"
  check "libclang-cpp beside libclang-14: libclang-14" found libclang-14.so.14.0.6 -- "$root/mixed"
  check "search order: first folder with one" found libclang-14.so.1 -- "$root/cpp-only" "$root/empty" "$root/versioned"
  check "no such folder: missing" missing - -- "$root/nonexistent"
  LIBCLANG_PATH="$root/versioned" check "LIBCLANG_PATH folder wins" found libclang-14.so.1 -- "$root/plain"
  LIBCLANG_PATH="$root/soname/libclang.so.1" check "LIBCLANG_PATH as a file" found libclang.so.1 -- "$root/empty"
  LIBCLANG_PATH="$root/cpp-only" check "LIBCLANG_PATH with only libclang-cpp: missing" missing - -- "$root/empty"
  echo "$passed $failed" >"$root/counts"
)
read -r passed failed <"$root/counts"

# python3-venv detection: a Python without ensurepip is reported.
fake="$root/python-without-ensurepip"
cat >"$fake" <<'PY'
#!/usr/bin/env bash
case "$*" in *ensurepip*) echo "No module named ensurepip" >&2; exit 1;; esac
exec python3 "$@"
PY
chmod +x "$fake"
if ! have_python_venv "$fake"; then passed=$((passed + 1)); echo "ok   python without ensurepip needs python3-venv"
else failed=$((failed + 1)); echo "FAIL python without ensurepip was accepted"; fi

# setup.sh's dry run names every missing package in one line: folders with only
# libclang-cpp, a PATH without valgrind, a Python without ensurepip.
bin="$root/bin"; mkdir -p "$bin"
for tool in bash awk cat dirname basename ls mktemp id pkg-config fc-list grep python3 cmp printf env ccx; do
  p=$(command -v "$tool") && ln -sf "$p" "$bin/$tool"
done
out=$(PATH="$bin" LIBCLANG_SEARCH_DIRS="$root/cpp-only $root/empty" PYTHON="$fake" SETUP_DRY_RUN=1 bash scripts/setup.sh 2>&1)
case "$out" in
  *libclang-dev*valgrind*python3-venv*) passed=$((passed + 1)); echo "ok   dry run names all missing: $out" ;;
  *) failed=$((failed + 1)); echo "FAIL dry run: $out" ;;
esac
# Without root: one message naming every missing package, exit 1, nothing installed.
out=$(PATH="$bin" LIBCLANG_SEARCH_DIRS="$root/cpp-only" PYTHON="$fake" SETUP_UID=1000 bash scripts/setup.sh 2>&1); status=$?
case "$status:$out" in
  1:*"missing system packages: libclang-dev valgrind python3-venv"*) passed=$((passed + 1)); echo "ok   without root: one message, exit 1" ;;
  *) failed=$((failed + 1)); echo "FAIL without root (exit $status): $out" ;;
esac
# ... and this machine, after setup, lacks nothing.
out=$(SETUP_DRY_RUN=1 bash scripts/setup.sh 2>&1)
if [ "$out" = "missing: none" ]; then passed=$((passed + 1)); echo "ok   this machine after setup: $out"
else failed=$((failed + 1)); echo "FAIL this machine after setup: $out"; fi

echo "detect: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
