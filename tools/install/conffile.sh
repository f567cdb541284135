#!/bin/sh
# A config file as a conffile: `install SRC DEST RUNDIR LOGDIR` and `uninstall SRC DEST RUNDIR
# LOGDIR`.
#
# The shipped file is SRC with its run-time paths moved to the installed ones: a relative
# [control] socket (the repository's "../out/pcnld.sock") becomes RUNDIR/pcnld.sock and a
# relative [log] dir becomes LOGDIR (the unit's RuntimeDirectory and LogsDirectory); absolute
# values and "" (no socket) are kept. The other relative names (robot, safety, scenario, ...)
# resolve against the config file's own directory (src/config/box_config.cpp) and are installed
# beside it, so they stay as they are.
#
# install: DEST absent -> SRC is installed as DEST. DEST equal to SRC -> nothing to do.
#   DEST different (edited on site: calibration, safety limits) -> DEST is kept and SRC is
#   installed as DEST.new, with a notice; silently resetting a validated config on a surgical
#   controller would be worse than leaving the new defaults for the operator to merge.
# uninstall: DEST and DEST.new are removed when they still equal SRC; an edited DEST is kept,
#   with a notice.
set -eu
action=$1 src=$2 dest=$3 rundir=$4 logdir=$5
shipped=$(mktemp)
trap 'rm -f "$shipped"' EXIT
sed -e '/^\[control\]/,/^\[/ s|^\([ \t]*socket[ \t]*=[ \t]*\)"[^/"][^"]*"|\1"'"$rundir"'/pcnld.sock"|' \
    -e '/^\[log\]/,/^\[/ s|^\([ \t]*dir[ \t]*=[ \t]*\)"[^/"][^"]*"|\1"'"$logdir"'"|' "$src" > "$shipped"
src=$shipped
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
