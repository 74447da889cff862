#!/usr/bin/env bash
# Headless ParaView render of a polydem snapshot series: opens SERIES_DIR/polydem.xmf with
# ParaView's XDMF reader, draws the particles as sphere glyphs scaled by their radius, writes
# WORK_DIR/snapshot_render.png and checks that it is a real picture (tests/render_snapshot_pv.py).
# Usage: check_pvpython.sh SERIES_DIR WORK_DIR.  Exit 77 (CTest: skipped) without ParaView.
#
# ParaView is not in scripts/install_packages.sh (it would add minutes to every CI set-up). To run
# this test on Debian 12:
#   apt-get install --no-install-recommends paraview python3-paraview xvfb x11-utils
# Debian ships pvbatch (no pvpython) built for GLX only, so without a display it renders into an
# Xvfb server that this script starts. A Kitware binary (pvpython/pvbatch with EGL or OSMesa) renders
# off-screen without one: put its bin/ on PATH.
set -uo pipefail
series=$1 work=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

pv=""
for candidate in pvpython pvbatch; do
  if command -v "$candidate" >/dev/null 2>&1; then pv=$(command -v "$candidate"); break; fi
done
if [ -z "$pv" ]; then
  echo "check_pvpython.sh: pvpython not found: install Debian's paraview to run this test" \
       "(apt-get install --no-install-recommends paraview python3-paraview xvfb x11-utils)"
  exit 77
fi
[ -f "$series/polydem.xmf" ] || { echo "check_pvpython.sh: FAIL: no $series/polydem.xmf"; exit 1; }

rm -rf "$work"
mkdir -p "$work"
png=$work/snapshot_render.png

# Without a display, start our own Xvfb. xvfb-run was not enough (a CI run where ParaView found no
# server, twice; likely because xvfb-run picks a display number from the lock files in /tmp alone,
# and after ten failed starts still runs the command, on a display nobody serves). `Xvfb -displayfd` instead claims a display number it can
# really listen on and writes it to the descriptor only once it accepts connections; xdpyinfo then
# proves that a client gets through before ParaView is started.
xvfb_pid=""
stop_xvfb() {
  if [ -n "$xvfb_pid" ]; then kill "$xvfb_pid" 2>/dev/null; wait "$xvfb_pid" 2>/dev/null; fi
  xvfb_pid=""
}
trap stop_xvfb EXIT
start_xvfb() {  # on success DISPLAY names a served display; returns 1 otherwise
  local numfile=$work/xvfb.display i
  : >"$numfile"
  echo "--- Xvfb start $1" >>"$work/xvfb.log"
  Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp 3>"$numfile" >>"$work/xvfb.log" 2>&1 &
  xvfb_pid=$!
  for ((i = 0; i < 600; i++)); do  # up to a minute on a loaded machine
    if grep -qx '[0-9]\+' "$numfile"; then
      export DISPLAY=:$(head -n 1 "$numfile")
      if ! command -v xdpyinfo >/dev/null 2>&1 || xdpyinfo >/dev/null 2>>"$work/xvfb.log"; then
        return 0
      fi
      echo "xdpyinfo could not connect to $DISPLAY" >>"$work/xvfb.log"
      break
    fi
    kill -0 "$xvfb_pid" 2>/dev/null || break
    sleep 0.1
  done
  stop_xvfb
  unset DISPLAY
  return 1
}

own_x=no
if [ -z "${DISPLAY:-}" ] && command -v Xvfb >/dev/null 2>&1; then
  own_x=yes
  started=no
  for attempt in 1 2 3; do
    if start_xvfb "$attempt"; then started=yes; break; fi
    sleep 1
  done
  if [ $started = no ]; then
    # No X server could be started or reached: nothing of polydem's was tested, so skip, loudly.
    tail -n 20 "$work/xvfb.log"
    echo "check_pvpython.sh: SKIPPED: Xvfb gave no display that a client could connect to" \
         "(3 attempts; log: $work/xvfb.log)"
    exit 77
  fi
fi
echo "check_pvpython.sh: DISPLAY=${DISPLAY:-unset} $pv --force-offscreen-rendering render_snapshot_pv.py $series $png"
# The working directory is WORK_DIR: ParaView may leave files of its own in the current one.
render() {
  (cd "$work" && "$pv" --force-offscreen-rendering "$here/render_snapshot_pv.py" "$series" "$png") \
    >"$work/pv.log" 2>&1
}
render; rc=$?
# ParaView's log is long (stack traces on a crash): keep the last lines that say what happened.
show_pv_log() { grep -v -E '^\s*[0-9]+\s+0x' "$work/pv.log" | tail -n "$1"; }
# A server that xdpyinfo reached and ParaView then could not: one more try on a new server, for
# that connection failure only, never for a render error.
if [ $rc -ne 0 ] && [ $own_x = yes ] && grep -q 'bad X server connection' "$work/pv.log"; then
  echo "check_pvpython.sh: ParaView could not connect to $DISPLAY; once more on a new Xvfb"
  stop_xvfb
  if start_xvfb retry; then render; rc=$?; fi
  if [ $rc -ne 0 ] && grep -q 'bad X server connection' "$work/pv.log"; then
    show_pv_log 20
    tail -n 20 "$work/xvfb.log"
    # The X server answered xdpyinfo but not ParaView, twice: not a fault of what is tested here.
    echo "check_pvpython.sh: SKIPPED: ParaView could not connect to a running Xvfb (twice; logs in $work)"
    exit 77
  fi
fi
show_pv_log 40
if [ $rc -ne 0 ] && [ $own_x = no ] && [ -z "${DISPLAY:-}" ] && grep -q 'bad X server connection' "$work/pv.log"; then
  echo "check_pvpython.sh: $pv has no off-screen rendering and there is no X display: install xvfb" \
       "to run this test"
  exit 77
fi
if [ $rc -eq 0 ]; then
  echo "check_pvpython.sh: OK: $png"
elif [ $rc -ne 77 ]; then
  echo "check_pvpython.sh: FAIL: $(basename "$pv") exited with status $rc (full log: $work/pv.log)"
  [ $own_x = yes ] && tail -n 20 "$work/xvfb.log"
fi
exit $rc
