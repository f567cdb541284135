#!/bin/sh
# A config file as a conffile: `install SRC DEST` and `uninstall SRC DEST`.
#
# install: DEST absent -> SRC is installed as DEST. DEST equal to SRC -> nothing to do.
#   DEST different (edited on site: calibration, safety limits) -> DEST is kept and SRC is
#   installed as DEST.new, with a notice; silently resetting a validated config on a surgical
#   controller would be worse than leaving the new defaults for the operator to merge.
# uninstall: DEST and DEST.new are removed when they still equal SRC; an edited DEST is kept,
#   with a notice.
set -eu
action=$1 src=$2 dest=$3
case $action in
  install)
    if [ ! -e "$dest" ]; then
      install -D -m 644 "$src" "$dest"
    elif cmp -s "$src" "$dest"; then
      chmod 644 "$dest"
    else
      install -D -m 644 "$src" "$dest.new"
      echo "kept the edited $dest; the shipped version is $dest.new"
    fi
    ;;
  uninstall)
    for f in "$dest.new" "$dest"; do
      if [ -e "$f" ] && cmp -s "$src" "$f"; then rm -f "$f"; fi
    done
    if [ -e "$dest" ]; then echo "kept the edited $dest"; fi
    ;;
  *)
    echo "conffile.sh: unknown action '$action' (expected install or uninstall)" >&2
    exit 2
    ;;
esac
