#!/bin/bash
# The preparation study of issue 20, item 1: one run per line of a plan file, run two at a time
# (one thread each), each the paper deck's stages 1-2 (isotropic compression at mu = 0.15, then
# mu = 0.3 and equilibrate at p') followed by two stricter equilibrations, so that one run gives
# the state at three equilibrium criteria:
#   stage 2: unbalanced force 1e-2, E_kin/(p'V) 1e-4  (the paper decks' criteria)
#   stage 3: unbalanced force 1e-3, E_kin/(p'V) 1e-5
#   stage 4: unbalanced force 1e-4, E_kin/(p'V) 1e-5 (1e-6 is not reached: the rattlers keep
#            moving, measured on A1.2 with the unbalanced force at 3e-6 after 600 000 steps)
# A checkpoint is written at the end of each stage (scripts/coordination.py reads them).
# The base every plan line changes: the protocol of the first Table 1 attempt (issue 6): mu 0.15
# in the compression, the loose cloud at I up to 0.1, the last half of the pressure at I = 2e-3
# (set here, whatever the decks now say); the plan's --set options come after and win.
#
#   scripts/preparation_study.sh PLAN OUT_ROOT [POLYDEM]
# STRICT=0 leaves the two stricter stages out (the paper decks' stages 1-2 only).
# PLAN: lines "label sample [--set key=value ...]", e.g.
#   A5_base A5 --set sample.particles=2000
# Each run goes to OUT_ROOT/label (deck.toml, log, stage checkpoints, final.data).
set -euo pipefail
plan=$1; root=$2; polydem=${3:-build/polydem}
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$root"
one() {
  local label=$1 sample=$2; shift 2
  local dir=$root/$label
  [ -f "$dir/done" ] && return 0
  mkdir -p "$dir"
  { cat "$here/inputs/paper/$sample.toml"; [ "${STRICT:-1}" = 0 ] || cat <<'TOML'

[[stage]]                   # stricter: unbalanced force 1e-3
type = "equilibrate"
pressure = 1.0e5
max_steps = 300000
unbalanced_force = 1e-3
kinetic_energy = 1e-5

[[stage]]                   # stricter still: unbalanced force 1e-4
type = "equilibrate"
pressure = 1.0e5
max_steps = 300000
unbalanced_force = 1e-4
kinetic_energy = 1e-5
TOML
  } > "$dir/deck.toml"
  local t0=$SECONDS
  "$polydem" "$dir/deck.toml" --threads 1 --set output.directory="$dir/run" --set output.stage_checkpoints=true \
    --set output.thermo=5000 --set material.friction=0.15 --set stage.1.max_inertial_number=0.1 \
    --set stage.1.settle_inertial_number=2e-3 \
    "$@" > "$dir/log" 2>&1 || echo "exit $?" >> "$dir/log"
  echo "$((SECONDS - t0))" > "$dir/wall_s"
  touch "$dir/done"
}
export -f one; export root here polydem STRICT
grep -v '^\s*#' "$plan" | grep -v '^\s*$' | xargs -P "${JOBS:-2}" -L 1 bash -c 'one "$@"' _
