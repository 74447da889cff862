#!/usr/bin/env bash
# Fault campaign: what a long run meets, tried the way it happens, each case checked against an
# uninterrupted run of the same deck.
#   kill    SIGKILL of the whole run (every rank) at a random time, on 1 and 2 ranks, with frequent
#           checkpoints; then `--restart DIR` until done. Survived: the restart completes;
#           bitwise: final.data and thermo.csv equal the uninterrupted run's byte for byte.
#   torn    the newest checkpoint cut to half its size (a write torn by a crash): the restart is
#           refused naming the file, exits with a non-zero status (no signal), leaves thermo.csv
#           as it was; the older checkpoint, named on the command line, then finishes bitwise.
#   damaged one byte of the newest checkpoint changed: the same.
#   disk    a full disk (tests/fault_full_disk.sh, by `ulimit -f`), when that script is there.
# Usage: fault_campaign.sh EXE SRC MPIEXEC   (FAULT_KILLS=N kill cases per rank count, default 3;
#        FAULT_SEED; KEEP=1 keeps the work folder). Prints one summary line:
#        "fault campaign: C cases, S survived, B bitwise (kill K, torn T, damaged D, disk F)".
set -uo pipefail
exe=$1; src=$2; mpiexec=$3
kills=${FAULT_KILLS:-3}
RANDOM=${FAULT_SEED:-$$}
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT; echo "work: $work"
cd "$work" || exit 1
deck=(--set sample.solid_fraction=0.3 --set sample.particles=1500 --set stage.1.steps=6000
      --set 'stage.1.strain_rate=[-5e3,-5e3,-5e3]' --set stage.2.steps=1500 --set run.max_overlap=0.5
      --set output.checkpoint=500 --set output.keep_checkpoints=2 --set output.thermo=250 --threads 1)
launch() {  # ranks dir [args...]: in a session of its own (pid: its id), so that a kill reaches every rank
  local np=$1 dir=$2; shift 2
  setsid "$mpiexec" -np "$np" --oversubscribe --allow-run-as-root "$exe" "$src/tests/decks/quick.toml" \
    "${deck[@]}" --set output.directory="\"$dir\"" "$@" >> "$dir.log" 2>&1 &
  pid=$!
}
same_run() {  # reference dir: final.data (after its title) and thermo.csv byte for byte
  cmp -s <(tail -n +2 "$1/final.data") <(tail -n +2 "$2/final.data") && cmp -s "$1/thermo.csv" "$2/thermo.csv"
}
cases=0 survived=0 bitwise=0 n_kill=0 n_torn=0 n_damaged=0 n_disk=0
fail() { echo "FAULT CASE FAILED: $*"; }
declare -A seconds
for np in 1 2; do
  start=$SECONDS
  launch $np ref$np; wait "$pid" || { echo "the reference run on $np rank(s) failed"; cat ref$np.log; exit 1; }
  seconds[$np]=$((SECONDS - start > 1 ? SECONDS - start : 1))
done

# kill: SIGKILL at a random time, restarts until done.
for np in 1 2; do
  for k in $(seq 1 "$kills"); do
    dir=kill${np}_$k; cases=$((cases + 1)); n_kill=$((n_kill + 1))
    launch $np $dir
    delay=$(awk -v r=$RANDOM -v t="${seconds[$np]}" 'BEGIN {printf "%.2f", 0.2 + (r / 32767) * 0.8 * t}')
    sleep "$delay"
    # Every process of the run's session: mpiexec may put its ranks in process groups of their
    # own, and a rank left alive would go on writing into the directory beside the restart.
    pkill -KILL -s "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
    for _ in $(seq 1 100); do pgrep -s "$pid" > /dev/null || break; sleep 0.05; done
    ok=0
    for attempt in 1 2 3; do
      if [ ! -f $dir/latest ]; then  # killed before its first checkpoint: the run starts again
        rm -rf $dir; launch $np $dir
      else
        launch $np $dir --restart $dir
      fi
      if wait "$pid"; then ok=1; break; fi
    done
    if [ $ok = 1 ] && [ -f $dir/final.data ]; then
      survived=$((survived + 1))
      if same_run ref$np $dir; then bitwise=$((bitwise + 1)); else fail "$dir (killed after ${delay}s) differs from ref$np"; fi
    else
      fail "$dir (killed after ${delay}s): no restart completed"; tail -5 $dir.log
    fi
  done
done

# torn and damaged: the newest checkpoint of a finished run spoiled, the older one used instead.
for spoil in torn damaged; do
  for np in 1 2; do
    dir=${spoil}$np; cases=$((cases + 1))
    [ $spoil = torn ] && n_torn=$((n_torn + 1)) || n_damaged=$((n_damaged + 1))
    cp -r ref$np $dir
    newest=$dir/$(cat $dir/latest)
    older=$(ls $dir/checkpoint_*.h5 | grep -v "$(cat $dir/latest)" | tail -1)
    size=$(stat -c %s "$newest")
    if [ $spoil = torn ]; then
      truncate -s $((size / 2)) "$newest"
    else
      # A byte in the middle of the particle positions (free space or padding would not matter).
      at=$(/usr/bin/python3 -c "import h5py, sys; d = h5py.File(sys.argv[1], 'r')['particles/position']; print(d.id.get_offset() + d.id.get_storage_size() // 2)" "$newest" 2>/dev/null || echo $((size / 2)))
      printf '\x5a' | dd of="$newest" bs=1 seek="$at" conv=notrunc status=none
    fi
    before=$(md5sum $dir/thermo.csv)
    launch $np $dir --restart $dir; wait "$pid"; rc=$?
    if [ $rc = 0 ] || [ $rc -ge 128 ]; then fail "$dir: restart from a $spoil checkpoint exited $rc"; continue; fi
    grep -q "$(basename "$newest")" $dir.log || { fail "$dir: the refusal does not name $(basename "$newest")"; continue; }
    [ "$(md5sum $dir/thermo.csv)" = "$before" ] || { fail "$dir: thermo.csv touched by a refused restart"; continue; }
    launch $np $dir --restart "$older"; wait "$pid" || { fail "$dir: the older checkpoint did not restart"; continue; }
    survived=$((survived + 1))
    if same_run ref$np $dir; then bitwise=$((bitwise + 1)); else fail "$dir: restart from $older differs"; fi
  done
done

# disk: a full disk during each kind of write (its own script, its own case count).
if [ -f "$src/tests/fault_full_disk.sh" ]; then
  out=$(bash "$src/tests/fault_full_disk.sh" "$exe" "$src" "$mpiexec" 2>&1); rc=$?
  echo "$out" | grep ': exit status '
  n=$(echo "$out" | grep -c ': exit status ')  # one line per case (write kind, rank count)
  [ "$n" -gt 0 ] || n=1
  cases=$((cases + n)); n_disk=$n
  [ $rc = 0 ] && survived=$((survived + n)) || fail "full disk (tests/fault_full_disk.sh exited $rc)"
fi

echo "fault campaign: $cases cases, $survived survived, $bitwise bitwise (kill $n_kill, torn $n_torn, damaged $n_damaged, disk $n_disk; bitwise counts kill, torn and damaged)"
[ $survived = $cases ] && [ $bitwise = $((n_kill + n_torn + n_damaged)) ]
