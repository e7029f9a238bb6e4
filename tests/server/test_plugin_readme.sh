#!/bin/sh
# test_plugin_readme.sh — the commands of README.md's "Adding a physical
# effect" (its ```sh blocks), run as printed, in order, in a throwaway folder
# laid out like the repository (sources, Makefile and build linked; effects/
# and stage/ created there): make effect, the offline frame with
# FRAME_EFFECTS_DIR, make install PREFIX=... and a plug-in compiled with the
# installed pkg-config file. A printed answer ("# {...}" right below a
# command) must equal the command's output. The one command that does not
# return (build/frame-server, a server in the foreground) is not run: the
# server side is tests/server/test_plugins.c. Needs jq and pkg-config.
set -u
REPO=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${FRAME_BUILD:-build}
case $BUILD in /*) ;; *) BUILD=$REPO/$BUILD ;; esac
for t in jq pkg-config make cc; do command -v $t >/dev/null 2>&1 || { echo "FAIL: needs $t"; exit 1; }; done
W=$(mktemp -d /tmp/frame-plugreadme-XXXXXX)
trap 'rm -rf "$W"' EXIT
ln -s "$BUILD" "$W/build"
for d in engine db api server cli tests tools examples web; do ln -s "$REPO/$d" "$W/$d"; done
cp "$REPO/Makefile" "$W/"
for v in $(env | sed -n 's/^\(FRAME_[A-Z_]*\)=.*/\1/p'); do case $v in FRAME_BUILD) ;; *) unset "$v" ;; esac; done
# the section's ```sh blocks: commands and the answers printed under them
awk -v dir="$W" '
  /^## / { insec = ($0 == "## Adding a physical effect") ; next }
  !insec { next }
  /^```/ { if (insh) insh = 0; else if ($0 ~ /^```sh/) insh = 1; next }
  !insh { next }
  /^# \{/ { printf "%s\n", substr($0, 3) > (dir "/cmd." n ".ans"); next }
  /^#/ { next }
  { n++; printf "%s\n", $0 > (dir "/cmd." n) }
  END { printf "%d\n", n > (dir "/ncmd") }
' "$REPO/README.md"
n=$(cat "$W/ncmd")
[ "$n" -ge 5 ] || { echo "FAIL: only $n commands found in the section"; exit 1; }
fail=0 ran=0
i=1
while [ $i -le "$n" ]; do
  c=$(cat "$W/cmd.$i")
  case $c in
    build/frame-server*) echo "-- (not run: a server in the foreground) $c" ;;
    *)
      echo "-- $c"
      (cd "$W" && sh -c "$c") >"$W/out.$i" 2>"$W/err.$i"
      rc=$?
      ran=$((ran + 1))
      if [ $rc != 0 ]; then echo "FAIL: exit $rc"; cat "$W/err.$i"; fail=1
      elif [ -f "$W/cmd.$i.ans" ] && ! cmp -s "$W/cmd.$i.ans" "$W/out.$i"; then
        echo "FAIL: printed answer differs"; echo "  README: $(cat "$W/cmd.$i.ans")"; echo "  got:    $(cat "$W/out.$i")"; fail=1
      elif [ -f "$W/cmd.$i.ans" ]; then echo "   = $(cat "$W/out.$i")"
      fi ;;
  esac
  i=$((i + 1))
done
# the installed interface: the header, frame-effect.pc and the programs
for f in stage/include/frame/engine/effect_plugin.h stage/include/frame/engine/effects.h \
         stage/lib/pkgconfig/frame-effect.pc stage/bin/frame-server stage/bin/frame effects/pitch_dissimilarity.so; do
  [ -s "$W/$f" ] || { echo "FAIL: $f missing"; fail=1; }
done
[ $fail = 0 ] && echo "ok: $ran commands of the README section"
exit $fail
