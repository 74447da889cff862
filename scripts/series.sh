#!/usr/bin/env bash
# series.sh: one prepared sample sheared at several inertial numbers (the paper's Figures 9-11,
# 14, 15; issue #7).
#
# Usage:
#   scripts/series.sh DECK OUTROOT "I1 I2 ..." [polydem options ...]
#   scripts/series.sh --plot OUT OUTROOT1 [OUTROOT2 ...]     # plot several samples together
#
#   DECK      a polydem deck; if it has only the two preparation stages (inputs/paper/*.toml),
#             a third [[stage]] (constant-p' triaxial compression, diameter "dmax") is appended to
#             a copy of it, OUTROOT/deck.toml; the shear settings are then changed by --set
#             stage.3.* options.  A deck that already has a triaxial stage 3 is copied as it is.
#   OUTROOT   output root: OUTROOT/I_<value>/ per run, OUTROOT/walltimes.csv, OUTROOT/plots/.
#   "I ..."   the inertial numbers (stage.3.inertial_number), e.g. "1e-3 5e-3 1e-4".  The first
#             one runs the whole deck (stages 1-3) with output.stage_checkpoints=true; its
#             end-of-stage-2 checkpoint is the prepared sample; every other I restarts from it
#             (`--restart CKPT --set stage.3.inertial_number=I`), so all runs shear the same sample.
#   options   passed to every polydem run, e.g. --set sample.particles=1000
#             --set stage.3.axial_strain=0.01 --threads 1.  The script itself adds
#             output.directory, output.stage_checkpoints=true, output.keep_checkpoints=100,
#             output.checkpoint=0 and output.snapshot=0 (override the last two after them if wanted).
#
# Environment: POLYDEM (default build/polydem), PYTHON (default: a python3 with numpy and
# matplotlib, /usr/bin/python3 preferred), PLOT=0 to skip the plot at the end, PLOT_ARGS extra
# plot.py options (e.g. PLOT_ARGS="--strain 0.005 --window 0.25": compare samples sheared to
# different strains at a common eps_1).
#
# Writes OUTROOT/walltimes.csv: label,inertial_number,wall_s,exit_status, where label is
# "prepare" (stages 1-2 of the first run, timed to its "end of stage 2" line), "shear" rows for
# every I (for the first I: the first run's time after stage 2), and "total_first_run".
# Each run's terminal output goes to OUTROOT/I_<value>/run.log.  Finally runs
#   scripts/plot.py --series OUTROOT/I_* --label NAME --out OUTROOT/plots
# (NAME = the deck's basename); series.csv is in OUTROOT/plots/.  For several samples (one
# OUTROOT per deck) run `scripts/series.sh --plot OUT OUTROOT1 OUTROOT2 ...`: one --series group
# (one curve) per OUTROOT.
#
# Example (issue #7, scaled down):
#   scripts/series.sh inputs/paper/A1.2.toml out/series/A1.2 "1e-3 5e-3 1e-4" \
#     --set sample.particles=1000 --set stage.3.axial_strain=0.01 --threads 1
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
POLYDEM=${POLYDEM:-$here/build/polydem}
if [ -z "${PYTHON:-}" ]; then
  PYTHON=python3
  for p in /usr/bin/python3 python3; do
    if "$p" -c 'import numpy, matplotlib' 2>/dev/null; then PYTHON=$p; break; fi
  done
fi

plot_groups() {  # OUT ROOT...
  local out=$1; shift
  local args=()
  for root in "$@"; do
    local runs=()
    for d in "$root"/I_*/; do [ -f "$d/thermo.csv" ] && runs+=("${d%/}"); done
    [ ${#runs[@]} -gt 0 ] || { echo "series.sh: no runs under $root" >&2; continue; }
    args+=(--series "${runs[@]}" --label "$(cat "$root/label" 2>/dev/null || basename "$root")")
  done
  [ ${#args[@]} -gt 0 ] || return 1
  # shellcheck disable=SC2086  # PLOT_ARGS: extra plot.py options, word-split on purpose
  "$PYTHON" "$here/scripts/plot.py" "${args[@]}" ${PLOT_ARGS:-} --out "$out"
}

if [ "${1:-}" = "--plot" ]; then
  [ $# -ge 3 ] || { sed -n '2,40p' "$0"; exit 2; }
  out=$2; shift 2
  plot_groups "$out" "$@"
  exit $?
fi

if [ $# -lt 3 ]; then sed -n '2,40p' "$0"; exit 2; fi
deck=$1; root=$2; read -r -a inertia <<< "$3"; shift 3
extra=("$@")
[ ${#inertia[@]} -ge 1 ] || { echo "series.sh: no inertial numbers" >&2; exit 2; }
[ -f "$deck" ] || { echo "series.sh: no deck $deck" >&2; exit 2; }

mkdir -p "$root"
root=$(cd "$root" && pwd)
name=$(basename "$deck" .toml)
echo "$name" > "$root/label"

# The deck used by every run: the given one, plus a shear stage if it has only two stages.
run_deck=$root/deck.toml
cp "$deck" "$run_deck"
if [ "$(grep -c '^[[:space:]]*\[\[stage\]\]' "$run_deck")" -lt 3 ]; then
  cat "$here/scripts/triaxial_stage.toml" >> "$run_deck"
fi

fixed=(--set output.stage_checkpoints=true --set output.keep_checkpoints=100
       --set output.checkpoint=0 --set output.snapshot=0)
wall_csv=$root/walltimes.csv
echo "label,inertial_number,wall_s,exit_status" > "$wall_csv"

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

# Runs polydem "$@" with its output to $log (and the terminal); sets $t_stage2 to the time the
# "end of stage 2" line appeared and $status to polydem's exit status.
run_logged() {
  local log=$1; shift
  t_stage2=""
  : > "$log"
  set +e
  { "$POLYDEM" "$@" 2>&1; echo "__polydem_status $?"; } | while IFS= read -r line; do
      case $line in
        "__polydem_status "*) echo "${line#__polydem_status }" > "$log.status"; continue ;;
        *"end of stage 2"*) now > "$log.stage2" ;;
      esac
      printf '%s\n' "$line" >> "$log"
      printf '%s\n' "$line"
    done
  set -e
  status=$(cat "$log.status" 2>/dev/null || echo 1); rm -f "$log.status"
  if [ -f "$log.stage2" ]; then t_stage2=$(cat "$log.stage2"); rm -f "$log.stage2"; fi
}

first=${inertia[0]}
dir=$root/I_$first
mkdir -p "$dir"
echo "== $name: prepare (stages 1-2) and shear at I = $first -> $dir"
t0=$(now)
run_logged "$dir/run.log" "$run_deck" --overwrite "${extra[@]}" "${fixed[@]}" \
  --set output.directory="\"$dir\"" --set stage.3.inertial_number="$first"
t1=$(now)
if [ -n "$t_stage2" ]; then
  echo "prepare,,$(elapsed "$t0" "$t_stage2"),$status" >> "$wall_csv"
  echo "shear,$first,$(elapsed "$t_stage2" "$t1"),$status" >> "$wall_csv"
fi
echo "total_first_run,$first,$(elapsed "$t0" "$t1"),$status" >> "$wall_csv"
ckpt=$(sed -n 's/.*end of stage 2: checkpoint \([^ ]*\).*/\1/p' "$dir/run.log" | tail -n 1)
if [ -z "$ckpt" ] || [ ! -e "$ckpt" ]; then
  echo "series.sh: no end-of-stage-2 checkpoint in $dir/run.log (status $status)" >&2
  exit 1
fi
echo "prepared sample: $ckpt"
echo "$ckpt" > "$root/prepared_checkpoint"

for I in "${inertia[@]:1}"; do
  dir=$root/I_$I
  mkdir -p "$dir"
  echo "== $name: shear at I = $I from $ckpt -> $dir"
  t0=$(now)
  run_logged "$dir/run.log" "$run_deck" --restart "$ckpt" --overwrite "${extra[@]}" "${fixed[@]}" \
    --set output.directory="\"$dir\"" --set stage.3.inertial_number="$I"
  t1=$(now)
  echo "shear,$I,$(elapsed "$t0" "$t1"),$status" >> "$wall_csv"
  [ "$status" = 0 ] || echo "series.sh: run at I = $I exited with $status" >&2
done

cat "$wall_csv"
if [ "${PLOT:-1}" != 0 ]; then plot_groups "$root/plots" "$root" || echo "series.sh: plot failed" >&2; fi
