#!/usr/bin/env bash
# What CI does for the Android app, without the Android SDK (see README.md, "What is built here"):
#   1. fetch the pinned tools: JetBrains' kotlinc (npm kotlin-compiler) and the jars in
#      jvm/pom.xml (Maven Central: Robolectric's android-all = the Android 14 framework API,
#      coroutines, JNA, JUnit), cached under android-demo/build/ (git-ignored);
#   2. build the host library (target/debug/libplasys_mobile.so) and generate its Kotlin
#      bindings with the workspace's uniffi-bindgen;
#   3. compile the plain-Kotlin layer (state/ + library/ + the bindings) WITHOUT android-all on
#      the classpath, so an android.* import there fails the build;
#   4. compile the Android UI (Activities, service, Application) against android-all, -Werror;
#   5. compile and run the JVM tests against the real library (simulated module; the pair
#      screen's scan against the repository's mock BlueZ on a private system bus), ending with
#      `android-demo: N passed, N failed`.
# Usage: android-demo/check.sh        (from anywhere; exits non-zero on any failure)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
build="$here/build"
tools="$build/tools"
lib="$build/lib"
KOTLIN_VERSION=2.4.20
mkdir -p "$tools" "$lib"

log() { printf '== %s\n' "$*"; }

log "tools"
kotlinc="$tools/kotlin-compiler-$KOTLIN_VERSION/bin/kotlinc"
if [ ! -x "$kotlinc" ]; then
  (cd "$tools" && npm pack --silent "kotlin-compiler@$KOTLIN_VERSION" >/dev/null \
    && rm -rf package "kotlin-compiler-$KOTLIN_VERSION" \
    && tar xzf "kotlin-compiler-$KOTLIN_VERSION.tgz" \
    && mv package "kotlin-compiler-$KOTLIN_VERSION" \
    && rm "kotlin-compiler-$KOTLIN_VERSION.tgz")
fi
"$kotlinc" -version 2>&1 | grep -q "$KOTLIN_VERSION" || { echo "kotlinc is not $KOTLIN_VERSION" >&2; exit 1; }
kotlin_stdlib="$tools/kotlin-compiler-$KOTLIN_VERSION/lib/kotlin-stdlib.jar"

if [ ! -f "$lib/.complete" ] || [ "$here/jvm/pom.xml" -nt "$lib/.complete" ]; then
  rm -rf "$lib" && mkdir -p "$lib"
  mvn -q -B -Dstyle.color=never -f "$here/jvm/pom.xml" -Dmaven.repo.local="$build/m2" \
    dependency:copy-dependencies -DoutputDirectory="$lib" -DexcludeArtifactIds=kotlin-stdlib
  # Robolectric loads its Android framework itself (offline, from this directory), and two of
  # its dependencies are AARs: their classes.jar goes on the classpath.
  mkdir -p "$lib/robolectric-sdk"
  mv "$lib"/android-all-instrumented-*.jar "$lib/robolectric-sdk/"
  for aar in "$lib"/*.aar; do
    python3 -c 'import sys, zipfile; open(sys.argv[2], "wb").write(zipfile.ZipFile(sys.argv[1]).read("classes.jar"))' \
      "$aar" "${aar%.aar}.jar" && rm "$aar"
  done
  touch "$lib/.complete"
fi
jar() { local f; f=$(ls "$lib"/"$1"-[0-9]*.jar 2>/dev/null | head -n1); [ -n "$f" ] || { echo "missing jar $1 in $lib" >&2; exit 1; }; echo "$f"; }
android_all=$(jar android-all)
coroutines=$(jar kotlinx-coroutines-core-jvm)
coroutines_android=$(jar kotlinx-coroutines-android)
coroutines_test=$(jar kotlinx-coroutines-test-jvm)
jna=$(jar jna)
junit=$(jar junit)
hamcrest=$(jar hamcrest-core)

compile() { # out classpath sources...
  local out="$1" cp="$2"; shift 2
  [ "$#" -gt 0 ] || { echo "no Kotlin sources for $out" >&2; return 1; }
  rm -rf "$out"; mkdir -p "$out"
  local msg; msg=$("$kotlinc" -jvm-target 17 -Werror -cp "$cp" -d "$out" "$@" 2>&1) || { echo "$msg" >&2; return 1; }
  [ -z "$msg" ] || echo "$msg"
}

src="$here/app/src"
log "library and bindings"
generated="$build/generated/uniffi"
bindings_sources=()
target_dir="${CARGO_TARGET_DIR:-$repo/target}"
if [ -d "$repo/uniffi-bindgen" ] && [ -d "$repo/mobile-bindings/kotlin" ]; then
  (cd "$repo" && cargo build -q -p plasys-mobile && cargo build -q -p uniffi-bindgen)
  rm -rf "$generated" && mkdir -p "$generated"
  # bindgen reads mobile-bindings/uniffi.toml through `cargo metadata`: run it from the crate.
  (cd "$repo/mobile-bindings" && "$target_dir/debug/uniffi-bindgen" generate --no-format \
    --library "$target_dir/debug/libplasys_mobile.so" --language kotlin --out-dir "$generated")
  mapfile -t bindings_sources < <(find "$generated" "$repo/mobile-bindings/kotlin" -name '*.kt' | sort)
  mapfile -t library_sources < <(find "$src/main/kotlin/org/plasys/demo/library" -name '*.kt' | sort)
else
  echo "the Kotlin bindings are not in this tree yet (uniffi-bindgen/ and mobile-bindings/kotlin/):"
  echo "compiling the app without its library gateway"
  library_sources=()
fi

log "plain Kotlin layer (no android.* on the classpath)"
mapfile -t state_sources < <(find "$src/main/kotlin/org/plasys/demo/state" -name '*.kt' | sort)
state_cp="$coroutines:$jna"
compile "$build/classes/state" "$state_cp" "${state_sources[@]}" "${bindings_sources[@]}" "${library_sources[@]}"

log "Android UI against the Android 14 framework API ($(basename "$android_all"))"
mapfile -t ui_sources < <(find "$src/main/kotlin" -name '*.kt' -not -path '*/state/*' -not -path '*/library/*' | sort)
if [ "${#library_sources[@]}" -eq 0 ]; then
  # Until the bindings exist, PlasysApp's LibraryGateway is a compile-only stand-in written
  # here (never committed, never run), so that every other line of the UI is still compiled.
  mkdir -p "$build/standin"
  cat >"$build/standin/LibraryGateway.kt" <<'KT'
package org.plasys.demo.library
object LibraryGateway {
    fun open(dataDir: String): org.plasys.demo.state.PlasysGateway = throw UnsupportedOperationException(dataDir)
}
KT
  ui_sources+=("$build/standin/LibraryGateway.kt")
  echo "the library gateway is a compile-only stand-in until the bindings exist"
fi
compile "$build/classes/app" "$android_all:$coroutines:$coroutines_android:$jna:$build/classes/state" "${ui_sources[@]}"

log "btleplug's Android Java classes (droidplug) against the same API"
btleplug_dir=$(cd "$repo" && cargo metadata --format-version 1 --locked 2>/dev/null | python3 -c '
import json, os, sys
pk = [p for p in json.load(sys.stdin)["packages"] if p["name"] == "btleplug"]
print(os.path.dirname(pk[0]["manifest_path"]) if pk else "")')
droidplug="$btleplug_dir/src/droidplug/java/src/main/java"
[ -d "$droidplug" ] || { echo "btleplug's droidplug Java sources not found (at '$droidplug')" >&2; exit 1; }
mapfile -t java_sources < <(find "$droidplug" -name '*.java' | sort)
rm -rf "$build/classes/droidplug" && mkdir -p "$build/classes/droidplug"
javac -nowarn -Xlint:none --release 17 -cp "$android_all" -d "$build/classes/droidplug" "${java_sources[@]}"
echo "${#java_sources[@]} Java files of btleplug $(basename "$btleplug_dir") compiled"

log "AndroidManifest.xml against the compiled classes"
python3 "$here/jvm/check_manifest.py" "$src/main/AndroidManifest.xml" \
  "$src/main/kotlin/org/plasys/demo/state/Permissions.kt" "$build/classes/app" "$build/classes/state"

log "JVM tests"
# A private D-Bus system bus for the pair screen's streaming-scan test, which starts the
# repository's mock BlueZ (tests/support/mock_bluez.py, python3-dbusmock) on it. libdbus reads
# DBUS_SYSTEM_BUS_ADDRESS once per process, so it is set before the JVM starts. Without
# dbus-daemon or python3-dbusmock that test skips with its reason (and fails under CI).
# shellcheck source=../tests/support/private_bus.sh
. "$repo/tests/support/private_bus.sh"
start_private_system_bus "$build/bus" "$repo"
# The plain tests (state/, library/ on the real library) and the Robolectric smoke tests (ui/)
# run in one JVM, one summary line. android-all is on the classpath only as Robolectric's
# annotation/compile view; the sandbox runs the instrumented SDK from $lib/robolectric-sdk.
all_jars=$(find "$lib" -maxdepth 1 -name '*.jar' | sort | tr '\n' ':')
test_cp="${all_jars}$build/classes/state:$build/classes/app"
if [ "${#library_sources[@]}" -gt 0 ]; then
  mapfile -t test_sources < <(find "$src/test/kotlin" "$here/jvm/src" -name '*.kt' | sort)
else
  mapfile -t test_sources < <(find "$src/test/kotlin" "$here/jvm/src" -name '*.kt' -not -path '*/library/*' -not -path '*/ui/*' | sort)
  echo "NOT RUN (need the bindings): the presenter tests on the real library and the Activity smoke tests"
fi
compile "$build/classes/test" "$test_cp" "${test_sources[@]}"
rm -rf "$build/screenshots"
java -Djna.library.path="$target_dir/debug" \
  -Drobolectric.offline=true -Drobolectric.dependency.dir="$lib/robolectric-sdk" \
  -Dplasys.screenshots="$build/screenshots" \
  -cp "$kotlin_stdlib:$test_cp:$build/classes/test" \
  org.plasys.demo.testrunner.RunTestsKt "$build/classes/test"
