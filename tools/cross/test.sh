#!/bin/sh
# `make CROSS=aarch64-linux-gnu test`: runs the cross-built suites under qemu-user on the build
# machine, as test/run-suites.sh runs the native ones (same closing line).
#
#   tools/cross/test.sh CROSS BUILD CONF SUITE_BINARY...
#
# Every target binary runs through a wrapper script (BUILD/qemu-test/<suite>, BUILD/qemu-bin/<tool>)
# that execs `qemu-<cpu> -L /usr/<CROSS>` on it, so nothing needs binfmt_misc (nor root); the
# suites find the wrapped tools through PCNL_BIN_DIR=BUILD/qemu-bin, whose parent is still BUILD.
# Without qemu-<cpu> (or a binfmt_misc handler for it) the run is skipped with a message and
# exit 0: the cross build itself has been made and checked by the compiler. PCNL_EMULATOR tells
# the tests that they run emulated (a test that needs the real kernel's scheduling skips).
set -u
cross=$1 build=$2 conf=$3
shift 3
cpu=${cross%%-*}
qemu=qemu-$cpu
root=$(pwd)

if command -v "$qemu" >/dev/null 2>&1; then
  emu="$(command -v "$qemu") -L /usr/$cross"
elif command -v "$qemu-static" >/dev/null 2>&1; then
  emu="$(command -v "$qemu-static") -L /usr/$cross"
elif grep -qx enabled "/proc/sys/fs/binfmt_misc/$qemu" 2>/dev/null; then
  emu=""  # the kernel hands $cpu binaries to its registered qemu
else
  echo "test: SKIPPED: the $cpu suites in $build are built but not run: no $qemu on PATH"
  echo "test: (Debian: apt-get install qemu-user) and no binfmt_misc handler $qemu registered."
  exit 0
fi
echo "test: running the $cpu suites of $build under ${emu:-binfmt_misc $qemu}"

# wrap DIR BINARY: DIR/<name> execs BINARY (absolute) through the emulator.
wrap() {
  mkdir -p "$1"
  w="$1/$(basename "$2")"
  case "$2" in /*) target=$2 ;; *) target=$root/$2 ;; esac
  printf '#!/bin/sh\n# %s under qemu-user (tools/cross/test.sh).\nexec %s "%s" "$@"\n' \
    "$(basename "$2")" "$emu" "$target" >"$w"
  chmod 0755 "$w"
}

rm -rf "$build/qemu-bin" "$build/qemu-test"
for tool in "$build"/bin/*; do
  [ -f "$tool" ] && [ -x "$tool" ] && wrap "$build/qemu-bin" "$tool"
done
suites=""
for bin in "$@"; do
  wrap "$build/qemu-test" "$bin"
  suites="$suites $build/qemu-test/$(basename "$bin")"
done

# CROSS for the make that a suite runs itself (the install test): it unsets MAKEFLAGS.
export CROSS="$cross"
# shellcheck disable=SC2086
PCNL_EMULATOR=$qemu PCNL_BIN_DIR=$build/qemu-bin PCNL_CONF=$conf sh test/run-suites.sh "$build" $suites
