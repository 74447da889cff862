#!/usr/bin/env bash
# Fault injection: a full disk during the HDF5 writes (time series series.h5, a snapshot, a
# checkpoint). A file size limit (`ulimit -f`, in KiB) stands in for the full disk: no root or
# small file system needed. polydem ignores SIGXFSZ itself, so the write fails with EFBIG ("File
# too large") as a full disk fails with ENOSPC. Every case asserts: exit status 1 (an output that
# could not be written), no crash and no HDF5 diagnostics, one line on stderr naming the file and
# the OS reason, no temporary file left in the output directory, and the state saved (final.data)
# as the message says. The checkpoint case also restarts from the last intact checkpoint.
# On 2 ranks (mpirun) the same, but no final.data (not saved there), with Open MPI's own shared-memory files kept off the limit
# (btl self,tcp) and SIGXFSZ ignored from the shell (Open MPI's start-up writes before polydem
# can); Open MPI adds its MPI_ABORT banner there, so only polydem's lines are counted.
# Usage: fault_full_disk.sh POLYDEM SOURCE_DIR [MPIEXEC]
set -euo pipefail
exe=$1; src=$2; mpiexec=${3:-}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
# Open MPI's singleton start-up keeps its data in a shared-memory file larger than the limits
# below: the hash store instead.
export PMIX_MCA_gds=hash
quick="$src/tests/decks/quick.toml"
base=(--threads 1 --set stage.1.steps=200 --set stage.2.steps=100 --set output.thermo=10)

fail() { echo "fault_full_disk: $*"; exit 1; }

# limited KIB LOG ERR COMMAND...: COMMAND under a file size limit of KIB KiB; its status in $rc.
limited() {
  local kib=$1 log=$2 err=$3; shift 3
  set +e
  (ulimit -f "$kib"; "$@" > "$log" 2> "$err")
  rc=$?
  set -e
}

# expect_clean_failure CASE DIR FILE ERR MAX_LINES: the checks every case makes.
expect_clean_failure() {
  local case=$1 dir=$2 file=$3 err=$4 max=$5 lines
  [ "$rc" -ne 0 ] || fail "$case: exit status 0 after a failed write"
  [ "$rc" = 1 ] || fail "$case: exit status $rc, not 1 (README, Exit status: an output that could not be written)"
  [ "$rc" -lt 128 ] || fail "$case: killed by a signal (exit status $rc): $(head -c 2000 "$err")"
  ! grep -Eqi "segmentation|core dumped|signal|HDF5-DIAG" "$err" || fail "$case: crash or HDF5 diagnostics: $(head -c 2000 "$err")"
  if [ "$max" = mpi ]; then lines=$(grep -c "^polydem" "$err" || true); max=1; else lines=$(wc -l < "$err"); fi
  [ "$lines" -le "$max" ] || fail "$case: $lines lines on stderr (at most $max): $(head -c 2000 "$err")"
  grep -q "$file" "$err" || fail "$case: the message does not name $file: $(cat "$err")"
  grep -q "File too large" "$err" || fail "$case: the message lacks the OS reason: $(cat "$err")"
  ! ls "$dir" | grep -q "tmp" || fail "$case: temporary files left behind: $(ls "$dir")"
  ls core* > /dev/null 2>&1 && fail "$case: core file written"
  echo "fault_full_disk: $case: exit status $rc, $lines line(s) on stderr: $(grep -m1 "^polydem" "$err")"
}

# expect_state_saved CASE DIR ERR: final.data holds the state at the failure, and the message says so.
expect_state_saved() {
  grep -q "saved in $2/final.data" "$3" || fail "$1: the message does not say where the state is: $(cat "$3")"
  head -1 "$2/final.data" | grep -q "after a failed write" || fail "$1: final.data is not the state at the failure"
}

# 1. The time series: series.h5 outgrows 20 KiB at the end of stage 2 (thermo.csv, the data
#    files of 100 particles stay below).
limited 20 series.log series.err "$exe" "$quick" "${base[@]}" --set sample.particles=100 --set output.directory='"s"'
expect_clean_failure series s "s/series.h5" series.err 1
expect_state_saved series s series.err
[ -s s/series.h5 ] || fail "series: the earlier (complete) series.h5 is gone"

# 2. A snapshot: 300 particles give a 45 KiB snapshot, over 42 KiB; the data files (39 KiB) fit.
limited 42 snapshot.log snapshot.err "$exe" "$quick" "${base[@]}" --set output.snapshot=100 --set output.directory='"p"'
expect_clean_failure snapshot p "p/snapshot_0000000000.h5" snapshot.err 1
expect_state_saved snapshot p snapshot.err

# 3. A checkpoint: a run without limit writes the one at step 100; its restart under a 60 KiB
#    limit cannot write the next (79 KiB). The intact one stays `latest` and restarts.
"$exe" "$quick" --threads 1 --set stage.1.steps=100 --set stage.2.steps=1 --set output.checkpoint=100 \
  --set output.directory='"c"' > first.log
[ "$(cat c/latest)" = checkpoint_0000000100.h5 ] || fail "checkpoint: the first run wrote no checkpoint at step 100"
limited 60 checkpoint.log checkpoint.err "$exe" "$quick" --threads 1 --set stage.1.steps=100 --set stage.2.steps=150 \
  --set output.checkpoint=100 --set output.directory='"c"' --restart c
expect_clean_failure checkpoint c "c/checkpoint_0000000200.h5" checkpoint.err 1
expect_state_saved checkpoint c checkpoint.err
grep -q "newest complete checkpoint is c/checkpoint_0000000100.h5" checkpoint.err \
  || fail "checkpoint: the message does not name the intact checkpoint: $(cat checkpoint.err)"
[ "$(cat c/latest)" = checkpoint_0000000100.h5 ] || fail "checkpoint: latest no longer names the intact checkpoint"
"$exe" "$quick" --threads 1 --set stage.1.steps=100 --set stage.2.steps=150 --set output.checkpoint=100 \
  --set output.directory='"c"' --restart c > again.log 2> again.err || fail "checkpoint: restart after the failure: $(cat again.err)"
grep -q "restart from c/checkpoint_0000000100.h5 at step 100" again.log || fail "checkpoint: restart not from step 100"

# 4. Two ranks: a checkpoint (rank 0 writes it) and a snapshot (written collectively, MPI-IO).
if [ -n "$mpiexec" ]; then
  mpi=(env OMPI_MCA_btl=self,tcp "$mpiexec" -np 2 --oversubscribe --allow-run-as-root)
  trap '' XFSZ
  limited 60 mpi_checkpoint.log mpi_checkpoint.err "${mpi[@]}" "$exe" "$quick" "${base[@]}" --set output.checkpoint=100 \
    --set output.directory='"mc"'
  expect_clean_failure mpi_checkpoint mc "mc/checkpoint_0000000100.h5" mpi_checkpoint.err mpi
  [ ! -e mc/final.data ] || fail "mpi_checkpoint: final.data written on several ranks (README: the state is not saved)"
  limited 42 mpi_snapshot.log mpi_snapshot.err "${mpi[@]}" "$exe" "$quick" "${base[@]}" --set output.snapshot=100 \
    --set output.directory='"mp"'
  expect_clean_failure mpi_snapshot mp "mp/snapshot_0000000000.h5" mpi_snapshot.err mpi
  [ ! -e mp/final.data ] || fail "mpi_snapshot: final.data written on several ranks (README: the state is not saved)"
  trap - XFSZ
fi
echo "fault_full_disk: ok"
