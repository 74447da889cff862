#!/usr/bin/env bash
# tangential_update_study.sh: the same prepared samples sheared with both tangential updates
# (issue 18, results/tangential_update.md).
#
# Usage: scripts/tangential_update_study.sh OUTROOT [JOBS]
#
# For each sample (A5 and A10 of inputs/paper/, scaled down: SAMPLES="A5:1000 A10:2000", the
# particle counts; A10 needs 2000 for its box to stay above two cut-offs of its largest sphere
# while it is compressed): one run prepares it
# (stages 1-2, with the default time-consistent update) and shears it at I_dmax = 1e-3; every
# other shear restarts from its end-of-stage-2 checkpoint, so that all shears of a sample start
# from the same state: I_dmax = 1e-3 and 1e-4 with `time_consistent` and `lammps2021`. The shears
# run JOBS at a time (default 2), longest first. Outputs (not committed): OUTROOT/SAMPLE/UPDATE/I_<I>/
# (thermo.csv, run.log), OUTROOT/walltimes.csv (sample,update,I,steps,wall_s,exit_status).
# Environment: POLYDEM (default build/polydem), SAMPLES, STRAIN_A5, STRAIN_A10, STRAIN_A10_LOW
# (axial strain of the shears: A5 0.01; A10 0.01 at I = 1e-3 and 0.002 at 1e-4).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
POLYDEM=${POLYDEM:-$here/build/polydem}
[ $# -ge 1 ] || { sed -n '2,16p' "$0"; exit 2; }
root=$1
jobs=${2:-2}
SAMPLES=${SAMPLES:-"A5:1000 A10:2000"}
mkdir -p "$root"
root=$(cd "$root" && pwd)
wall=$root/walltimes.csv
echo "sample,update,inertial_number,steps,wall_s,exit_status" > "$wall"

# A shear stage appended to the paper deck (which has only the preparation stages).
deck_for() {  # SAMPLE -> OUTROOT/SAMPLE/deck.toml
  local sample=$1 deck=$root/$1/deck.toml
  mkdir -p "$root/$sample"
  cp "$here/inputs/paper/$sample.toml" "$deck"
  cat "$here/scripts/triaxial_stage.toml" >> "$deck"
  echo "$deck"
}

strain_for() {  # SAMPLE I
  case "$1:$2" in
    A10:1e-4) echo "${STRAIN_A10_LOW:-0.002}" ;;
    A10:*) echo "${STRAIN_A10:-0.01}" ;;
    *) echo "${STRAIN_A5:-0.01}" ;;
  esac
}

# One run: SAMPLE UPDATE I [polydem options]; its terminal output to DIR/run.log.
run_one() {
  local sample=$1 update=$2 I=$3; shift 3
  local dir=$root/$sample/$update/I_$I n
  n=$(cat "$root/$sample/particles")
  mkdir -p "$dir"
  local t0 t1 status steps
  t0=$(date +%s.%N)
  set +e
  "$POLYDEM" "$root/$sample/deck.toml" "$@" --overwrite --threads 1 --set sample.particles="$n" \
    --set material.friction=0.15 --set stage.1.max_inertial_number=0.1 --set stage.1.settle_inertial_number=2e-3 \
    --set material.tangential_update="\"$update\"" --set stage.3.inertial_number="$I" \
    --set stage.3.axial_strain="$(strain_for "$sample" "$I")" \
    --set output.stage_checkpoints=true --set output.keep_checkpoints=100 --set output.checkpoint=0 \
    --set output.snapshot=0 --set output.thermo=2000 --set output.directory="\"$dir\"" > "$dir/run.log" 2>&1
  status=$?
  set -e
  t1=$(date +%s.%N)
  steps=$(tail -n 1 "$dir/thermo.csv" 2>/dev/null | cut -d, -f1)  # the last thermo row's step
  echo "$sample,$update,$I,${steps:-},$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }'),$status" >> "$wall"
  return 0
}
export -f run_one strain_for
export root POLYDEM wall

# Preparation (and the first shear), the samples side by side.
names=()
for entry in $SAMPLES; do
  sample=${entry%%:*}
  names+=("$sample")
  deck_for "$sample" > /dev/null
  echo "${entry##*:}" > "$root/$sample/particles"
  run_one "$sample" time_consistent 1e-3 &
done
wait
for sample in "${names[@]}"; do
  ckpt=$(sed -n 's/.*end of stage 2: checkpoint \([^ ]*\).*/\1/p' "$root/$sample/time_consistent/I_1e-3/run.log" | tail -n 1)
  [ -n "$ckpt" ] && [ -e "$ckpt" ] || { echo "no end-of-stage-2 checkpoint for $sample" >&2; exit 1; }
  echo "$ckpt" > "$root/$sample/prepared_checkpoint"
done

# The other shears from the prepared samples, longest first.
{
  for job in "A10 time_consistent 1e-4" "A10 lammps2021 1e-4" "A5 time_consistent 1e-4" "A5 lammps2021 1e-4" \
             "A10 lammps2021 1e-3" "A5 lammps2021 1e-3"; do
    set -- $job
    echo "$job $(cat "$root/$1/prepared_checkpoint")"
  done
} | xargs -P "$jobs" -L 1 bash -c 'run_one "$0" "$1" "$2" --restart "$3"'
cat "$wall"
