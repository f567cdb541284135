#!/bin/sh
# `make CROSS=aarch64-linux-gnu test`: runs the cross-built suites under qemu-user on the build
# machine, as test/run-suites.sh runs the native ones (same closing line).
#
#   tools/cross/test.sh CROSS BUILD CONF SUITE_BINARY...
#
# Every target binary runs through a wrapper script (BUILD/qemu-test/<suite>, BUILD/qemu-bin/<tool>)
# that runs `qemu-<cpu> -L <sysroot>` on it, so nothing needs binfmt_misc (nor root); the
# suites find the wrapped tools through PCNL_BIN_DIR=BUILD/qemu-bin, whose parent is still BUILD.
# Without qemu-<cpu> (or a binfmt_misc handler for it) the run is skipped with a message and
# exit 0: the cross build itself has been made and checked by the compiler. PCNL_EMULATOR tells
# the tests that they run emulated (a test that needs the real kernel's scheduling skips).
#
# The sysroot (-L) is chosen so that the loader and the C library are one glibc build: the
# arm64 -dev packages bring the multiarch libc6:arm64 (/lib/aarch64-linux-gnu, Debian's
# updates), the cross toolchain its own libc6-arm64-cross (/usr/aarch64-linux-gnu/lib, the
# release's). `-L /usr/aarch64-linux-gnu` ran the second's loader, which then found the first's
# libc.so.6 through /etc/ld.so.cache: 2.36-8cross1's loader with 2.36-9+deb12u15's libc, whose
# struct rtld_global differs by 8 bytes, so pthread_create walked a list that is not its stack
# cache and never came back (the 2026-12-18 "hangs": every test that started a second thread
# or forked).
set -u
cross=$1 build=$2 conf=$3
shift 3
cpu=${cross%%-*}
qemu=qemu-$cpu
root=$(pwd)

if command -v "$qemu" >/dev/null 2>&1; then
  emu=$(command -v "$qemu")
elif command -v "$qemu-static" >/dev/null 2>&1; then
  emu=$(command -v "$qemu-static")
elif grep -qx enabled "/proc/sys/fs/binfmt_misc/$qemu" 2>/dev/null; then
  emu=""  # the kernel hands $cpu binaries to its registered qemu (QEMU_LD_PREFIX below)
else
  echo "test: SKIPPED: the $cpu suites in $build are built but not run: no $qemu on PATH"
  echo "test: (Debian: apt-get install qemu-user) and no binfmt_misc handler $qemu registered."
  exit 0
fi

# sysroot BINARY: the first of / (multiarch) and /usr/CROSS whose loader ($interp) for BINARY
# loads the libc.so.6 from its own directory; nothing (and the reason on stderr) when none does.
interp=$("$cross-readelf" -l "$1" 2>/dev/null | sed -n 's/.*program interpreter: \(.*\)]$/\1/p')
sysroot() {
  [ -n "$interp" ] || { echo "test: $1: no program interpreter in its ELF header" >&2; return 1; }
  for prefix in / "/usr/$cross"; do
    loader=${prefix%/}$interp
    [ -e "$loader" ] || continue
    libc=$(QEMU_LD_PREFIX=$prefix ${emu:-env} "$loader" --list "$1" 2>/dev/null |
      sed -n 's/^[[:space:]]*libc\.so\.[0-9]* => \([^ ]*\) .*/\1/p')
    [ -e "${prefix%/}$libc" ] && libc=${prefix%/}$libc  # qemu looks in the sysroot first
    [ -n "$libc" ] && [ "$(dirname "$(readlink -f "$loader")")" = "$(dirname "$(readlink -f "$libc")")" ] &&
      { echo "$prefix"; return 0; }
    echo "test: -L $prefix: the loader $loader would load ${libc:-no libc.so.6} (another glibc build)" >&2
  done
  return 1
}
if ! root_fs=$(sysroot "$1"); then
  echo "test: FAILED: no sysroot whose loader ($interp) and C library are one glibc build (above);"
  echo "test: the target's libc6 (libc6:arm64 for aarch64) comes with the -dev packages: make CROSS=$cross deps"
  exit 1
fi
export QEMU_LD_PREFIX="$root_fs"
[ -n "$emu" ] && emu="$emu -L $root_fs"
echo "test: running the $cpu suites of $build under ${emu:-binfmt_misc $qemu} (loader ${root_fs%/}$interp)"

# wrap DIR BINARY: DIR/<name> execs BINARY (absolute) through the emulator.
wrap() {
  mkdir -p "$1"
  w="$1/$(basename "$2")"
  case "$2" in /*) target=$2 ;; *) target=$root/$2 ;; esac
  printf '#!/bin/sh\n# %s under qemu-user (tools/cross/test.sh).\nexec %s "%s" "$@"\n' \
    "$(basename "$2")" "$emu" "$target" >"$w"
  chmod 0755 "$w"
}

# wrap_suite DIR BINARY: DIR/<name> runs BINARY through the emulator for at most
# PCNL_CROSS_SUITE_TIMEOUT seconds (default 2 h, about ten times the slowest suite measured
# under qemu on the loaded 2-core host), so that a test that does not end is a failure naming
# the test that was running (test/run-suites.sh shows the log's last lines), not a run that
# never closes.
limit=${PCNL_CROSS_SUITE_TIMEOUT:-7200}
wrap_suite() {
  mkdir -p "$1"
  name=$(basename "$2")
  w="$1/$name"
  case "$2" in /*) target=$2 ;; *) target=$root/$2 ;; esac
  cat >"$w" <<EOF
#!/bin/sh
# $name under qemu-user (tools/cross/test.sh), stopped after $limit s.
timeout -k 30 $limit $emu "$target" "\$@"
rc=\$?
[ "\$rc" -eq 124 ] && echo "$name: stopped after $limit s under $qemu (PCNL_CROSS_SUITE_TIMEOUT): the test above did not end"
exit "\$rc"
EOF
  chmod 0755 "$w"
}

rm -rf "$build/qemu-bin" "$build/qemu-test"
for tool in "$build"/bin/*; do
  [ -f "$tool" ] && [ -x "$tool" ] && wrap "$build/qemu-bin" "$tool"
done
suites=""
for bin in "$@"; do
  wrap_suite "$build/qemu-test" "$bin"
  suites="$suites $build/qemu-test/$(basename "$bin")"
done

# CROSS for the make that a suite runs itself (the install test): it unsets MAKEFLAGS.
export CROSS="$cross"
# shellcheck disable=SC2086
PCNL_EMULATOR=$qemu PCNL_BIN_DIR=$build/qemu-bin PCNL_CONF=$conf sh test/run-suites.sh "$build" $suites
