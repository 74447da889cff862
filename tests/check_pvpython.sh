#!/usr/bin/env bash
# Headless ParaView render of a polydem snapshot series: opens SERIES_DIR/polydem.xmf with
# ParaView's XDMF reader, draws the particles as sphere glyphs scaled by their radius, writes
# WORK_DIR/snapshot_render.png and checks that it is a real picture (tests/render_snapshot_pv.py).
# Usage: check_pvpython.sh SERIES_DIR WORK_DIR.  Exit 77 (CTest: skipped) without ParaView.
#
# ParaView is not in scripts/install_packages.sh (it would add minutes to every CI set-up). To run
# this test on Debian 12:
#   apt-get install --no-install-recommends paraview python3-paraview xvfb xauth
# Debian ships pvbatch (no pvpython) built for GLX only, so without a display it renders into an
# Xvfb server started by xvfb-run. A Kitware binary (pvpython/pvbatch with EGL or OSMesa) renders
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
       "(apt-get install --no-install-recommends paraview python3-paraview xvfb xauth)"
  exit 77
fi
[ -f "$series/polydem.xmf" ] || { echo "check_pvpython.sh: FAIL: no $series/polydem.xmf"; exit 1; }

rm -rf "$work"
mkdir -p "$work"
png=$work/snapshot_render.png
wrap=()
if [ -z "${DISPLAY:-}" ] && command -v xvfb-run >/dev/null 2>&1; then
  wrap=(xvfb-run -a -s "-screen 0 1280x1024x24")
fi
echo "check_pvpython.sh: ${wrap[*]:+${wrap[*]} }$pv --force-offscreen-rendering render_snapshot_pv.py $series $png"
# The working directory is WORK_DIR: ParaView may leave files of its own in the current one.
render() {
  (cd "$work" && "${wrap[@]}" "$pv" --force-offscreen-rendering "$here/render_snapshot_pv.py" "$series" "$png") \
    >"$work/pv.log" 2>&1
}
render; rc=$?
# Under load xvfb-run can hand ParaView a display before the Xvfb server accepts connections
# (seen once in ~10 runs): one more try for that start-up failure only, never for a render error.
if [ $rc -ne 0 ] && [ ${#wrap[@]} -gt 0 ] && grep -q 'bad X server connection' "$work/pv.log"; then
  echo "check_pvpython.sh: the Xvfb server was not ready; trying once more"
  sleep 2
  render; rc=$?
fi
# ParaView's log is long (stack traces on a crash): keep the lines that say what happened.
grep -v -E '^\s*[0-9]+\s+0x' "$work/pv.log" | tail -n 40
if [ $rc -ne 0 ] && [ ${#wrap[@]} -eq 0 ] && grep -q 'bad X server connection' "$work/pv.log"; then
  echo "check_pvpython.sh: $pv has no off-screen rendering and there is no X display: install xvfb" \
       "(xvfb-run) to run this test"
  exit 77
fi
if [ $rc -eq 0 ]; then
  echo "check_pvpython.sh: OK: $png"
elif [ $rc -ne 77 ]; then
  echo "check_pvpython.sh: FAIL: $(basename "$pv") exited with status $rc (full log: $work/pv.log)"
fi
exit $rc
