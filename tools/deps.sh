#!/bin/sh
# Install the Debian packages named on the command line that are not installed yet.
# Used by `make deps` (and so by `make run` and `make test`); does nothing when all are present.
# A name with an architecture (libccd-dev:arm64, for `make CROSS=aarch64-linux-gnu`) needs that
# architecture in dpkg's list: it is added (dpkg --add-architecture) only when missing, before
# the package lists are updated.
set -eu

missing=""
archs=""
for pkg in "$@"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
  case "$status" in
    *"install ok installed"*) ;;
    *) missing="$missing $pkg" ;;
  esac
  case "$pkg" in
    *:*) arch=${pkg##*:}
         if [ "$arch" != "$(dpkg --print-architecture)" ] && ! dpkg --print-foreign-architectures | grep -qx "$arch"; then
           case " $archs " in *" $arch "*) ;; *) archs="$archs $arch" ;; esac
         fi ;;
  esac
done

[ -z "$missing" ] && exit 0

echo "deps: installing missing Debian packages:$missing"
if [ "$(id -u)" -eq 0 ]; then
  SUDO=""
elif command -v sudo >/dev/null 2>&1; then
  SUDO="sudo"
else
  echo "deps: not root and no sudo; install these packages and run again:$missing" >&2
  [ -n "$archs" ] && echo "deps: (first: dpkg --add-architecture for$archs)" >&2
  exit 1
fi
for arch in $archs; do
  echo "deps: adding the Debian architecture $arch (dpkg --add-architecture $arch)"
  $SUDO dpkg --add-architecture "$arch"
done
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing
