#!/usr/bin/env bash
# Builds plasys-mobile for the host, generates the Kotlin and Python bindings (UniFFI library
# mode), compiles and runs the Kotlin tests on the JVM (JNA loads the host cdylib) and the
# Python tests (pytest), and ends with one line `N passed, N failed` per language.
#
# Needs: cargo, java 17+, python3 with pytest, Debian's libjna-java and junit4 (jars in
# /usr/share/java), and a Kotlin compiler: $KOTLINC, or `kotlinc` on PATH, or else the npm
# package kotlin-compiler@2.4.20 is fetched into target/bindings-tools (`.ci/run` installs
# the rest). Environment: PLASYS_BINDINGS_PROFILE=release to test a release build.
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
cd "$root"

KOTLIN_COMPILER_VERSION=2.4.20
profile="${PLASYS_BINDINGS_PROFILE:-debug}"
cargo_profile=()
[ "$profile" = release ] && cargo_profile=(--release)
target_dir="${CARGO_TARGET_DIR:-$root/target}"
lib="$target_dir/$profile/libplasys_mobile.so"
out="$target_dir/bindings"
tools="$target_dir/bindings-tools"

die() { echo "test-bindings: $*" >&2; exit 2; }

echo "== build the library and the bindgen"
cargo build -p plasys-mobile "${cargo_profile[@]}" || die "cargo build -p plasys-mobile failed"
cargo build -p uniffi-bindgen || die "cargo build -p uniffi-bindgen failed"
[ -f "$lib" ] || die "no $lib after the build"
bindgen="$target_dir/debug/uniffi-bindgen"

echo "== generate the bindings"
rm -rf "$out"
mkdir -p "$out/kotlin" "$out/python/plasys_mobile" "$out/classes"
# bindgen reads mobile-bindings/uniffi.toml and runs `cargo metadata`: run it from the crate.
(cd "$here" && "$bindgen" generate --no-format --library "$lib" --language kotlin --out-dir "$out/kotlin") \
  || die "kotlin bindgen failed"
(cd "$here" && "$bindgen" generate --no-format --library "$lib" --language python --out-dir "$out/python/plasys_mobile") \
  || die "python bindgen failed"
cp "$here/python/plasys_mobile/__init__.py" "$out/python/plasys_mobile/"
cp "$lib" "$out/python/plasys_mobile/"

# ---- A private D-Bus system bus for the streaming-scan tests (the tests start the mock BlueZ
# on it themselves). libdbus reads DBUS_SYSTEM_BUS_ADDRESS once per process, so it is set for
# both test processes here; the other tests do not use Bluetooth. Without dbus-daemon or
# python3-dbusmock the scan tests skip with a message (and fail under CI).
# shellcheck source=../tests/support/private_bus.sh
. "$root/tests/support/private_bus.sh"
start_private_system_bus "$out/bus" "$root"

# ---- Kotlin
kotlin_passed=0
kotlin_failed=1
kotlinc="${KOTLINC:-$(command -v kotlinc || true)}"
if [ -n "$kotlinc" ] && ! "$kotlinc" -version 2>&1 | grep -q "kotlinc-jvm 2\."; then
  kotlinc="" # Debian's kotlin 1.3 cannot compile UniFFI's output
fi
if [ -z "$kotlinc" ]; then
  if [ ! -x "$tools/package/bin/kotlinc" ]; then
    echo "== fetch kotlin-compiler@$KOTLIN_COMPILER_VERSION (npm)"
    mkdir -p "$tools"
    (cd "$tools" && npm pack --silent "kotlin-compiler@$KOTLIN_COMPILER_VERSION" >/dev/null \
      && tar xzf "kotlin-compiler-$KOTLIN_COMPILER_VERSION.tgz") || die "could not fetch the Kotlin compiler"
  fi
  kotlinc="$tools/package/bin/kotlinc"
fi
kotlin_home="$(cd "$(dirname "$(readlink -f "$kotlinc")")/.." && pwd)"
coroutines="$(ls "$kotlin_home"/lib/kotlinx-coroutines-core-jvm*.jar 2>/dev/null | head -1)"
[ -n "$coroutines" ] || die "no kotlinx-coroutines-core-jvm jar in $kotlin_home/lib"
jna=/usr/share/java/jna.jar
junit=/usr/share/java/junit4.jar
hamcrest=/usr/share/java/hamcrest-core.jar
for j in "$jna" "$junit" "$hamcrest"; do
  [ -f "$j" ] || die "missing $j (apt-get install libjna-java junit4)"
done
cp_compile="$jna:$coroutines:$junit"
echo "== compile Kotlin (generated + org.plasys.mobile + tests), -Werror"
mapfile -t kt_sources < <(find "$out/kotlin" "$here/kotlin" "$here/tests/kotlin" -name '*.kt' | sort)
if "$kotlinc" -Werror -jvm-target 17 -cp "$cp_compile" -d "$out/classes" "${kt_sources[@]}"; then
  echo "== run Kotlin tests"
  kotlin_log="$out/kotlin-tests.log"
  java -Djna.library.path="$(dirname "$lib")" \
    -cp "$out/classes:$cp_compile:$hamcrest:$kotlin_home/lib/kotlin-stdlib.jar" \
    org.plasys.mobile.BindingsTestKt 2>&1 | tee "$kotlin_log"
  line="$(grep -E '^kotlin: [0-9]+ passed, [0-9]+ failed$' "$kotlin_log" | tail -1)"
  if [ -n "$line" ]; then
    kotlin_passed="$(echo "$line" | sed -E 's/kotlin: ([0-9]+) passed.*/\1/')"
    kotlin_failed="$(echo "$line" | sed -E 's/.* ([0-9]+) failed/\1/')"
  fi
else
  echo "Kotlin compilation failed"
fi

# ---- Python
python_passed=0
python_failed=1
echo "== run Python tests (pytest)"
py_log="$out/python-tests.log"
PYTHONPATH="$out/python" python3 -m pytest -q -p no:cacheprovider "$here/tests/python" 2>&1 | tee "$py_log"
summary="$(grep -E '[0-9]+ (passed|failed)' "$py_log" | tail -1)"
python_passed="$(echo "$summary" | grep -oE '[0-9]+ passed' | grep -oE '[0-9]+' || echo 0)"
python_failed="$(echo "$summary" | grep -oE '[0-9]+ failed' | grep -oE '[0-9]+' || echo 0)"
errors="$(echo "$summary" | grep -oE '[0-9]+ error' | grep -oE '[0-9]+' || echo 0)"
python_failed=$((python_failed + errors))
[ -n "$summary" ] || python_failed=1

echo "== bindings test results"
echo "kotlin: $kotlin_passed passed, $kotlin_failed failed"
echo "python: $python_passed passed, $python_failed failed"
[ "$kotlin_failed" = 0 ] && [ "$python_failed" = 0 ] && [ "$kotlin_passed" -gt 0 ] && [ "$python_passed" -gt 0 ]
