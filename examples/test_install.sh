#!/usr/bin/env bash
# CTest install.example_and_relocated_cli (docs/LIBRARY.md): installs the build into a temporary
# prefix, builds examples/custom_controller against it with find_package(rehab CONFIG) and runs
# it, then moves the installed tree elsewhere and runs its `rehab devices` and `rehab clock` from
# outside the source tree, and checks that no path of the source tree is compiled into the binary.
#   examples/test_install.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$(cd "$1" && pwd)
build=$(cd "$2" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/rehab-install-test.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fail() { echo "test_install: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/prefix" >"$tmp/install.log" || { cat "$tmp/install.log" >&2; fail "cmake --install failed"; }
for f in bin/rehab lib/librehab.a include/rehab/task/runner.hpp lib/cmake/rehab/rehabConfig.cmake \
         lib/cmake/rehab/rehabConfigVersion.cmake share/rehab/devices/cbm-motus/device.yaml \
         share/doc/rehab/README.md share/doc/rehab/LIBRARY.md; do
  [ -e "$tmp/prefix/$f" ] || fail "not installed: $f"
done

# The example, out of tree, against the installed package only.
cmake -S "$src/examples/custom_controller" -B "$tmp/example" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" >"$tmp/example.log" 2>&1 || { cat "$tmp/example.log" >&2; fail "the example does not configure"; }
cmake --build "$tmp/example" -j 2 >>"$tmp/example.log" 2>&1 || { cat "$tmp/example.log" >&2; fail "the example does not build"; }

# The installed tree, moved: nothing may point at where it was installed or built.
mv "$tmp/prefix" "$tmp/moved"
root="$tmp/moved"
cd "$tmp"
out=$(env -u REHAB_DEVICE_PATH REHAB_DEVICE_PATH="$root/share/rehab/devices" "$tmp/example/custom_controller" cbm-motus 2) \
  || fail "the example failed: $out"
echo "$out"
case "$out" in *"mean error"*mm*) ;; *) fail "the example printed no error with its unit: $out" ;; esac

devices=$(env -u REHAB_DEVICE_PATH "$root/bin/rehab" devices) || fail "rehab devices failed"
echo "$devices"
for d in cbm-motus tti-exo youbot-planar rehab-exos; do
  grep -q "^  $d " <<<"$devices" || fail "rehab devices does not list $d"
done
grep -qx "$root/share/rehab/devices:" <<<"$devices" || fail "rehab devices does not name $root/share/rehab/devices"

installed=$(env -u REHAB_DEVICE_PATH "$root/bin/rehab" clock --device cbm-motus --seed 3 --no-db --json) \
  || fail "the installed rehab clock failed"
built=$(env -u REHAB_DEVICE_PATH "$build/bin/rehab" clock --device cbm-motus --seed 3 --no-db --json)
[ "$installed" = "$built" ] || fail "the installed rehab clock differs from the build tree's"
grep -q '"mean_error_m"' <<<"$installed" || fail "no mean_error_m in: $installed"

# A listed folder that does not exist is an error naming it (exit 2), not skipped.
set +e
err=$(REHAB_DEVICE_PATH="$tmp/no-such-folder" "$root/bin/rehab" devices 2>&1 >/dev/null); rc=$?
set -e
[ "$rc" = 2 ] || fail "a missing REHAB_DEVICE_PATH folder gave exit $rc, not 2"
grep -qF "$tmp/no-such-folder" <<<"$err" || fail "the error does not name the missing folder: $err"

if strings "$root/bin/rehab" | grep -qF "$src"; then
  fail "the installed binary holds a path of the source tree ($src): $(strings "$root/bin/rehab" | grep -F "$src" | head -3)"
fi
echo "test_install: ok (installed, example built and run, relocated CLI ran)"
