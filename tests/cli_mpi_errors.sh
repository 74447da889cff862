#!/usr/bin/env bash
# Under mpirun: an error raised on every rank alike is printed once (by rank 0), one raised on one
# rank by that rank, with the exit status of README's table; and the progress line, whose escape
# codes belong on a terminal, stays out of a log (Open MPI gives its ranks a pseudo-terminal even
# when mpirun's own output goes to a file).
set -euo pipefail
exe=$1; src=$2; mpiexec=${3:-mpirun}
work=$(mktemp -d); [ -n "${KEEP:-}" ] || trap 'rm -rf "$work"' EXIT
cd "$work"
mpi=("$mpiexec" -np 2 --oversubscribe --allow-run-as-root)
quick="$src/tests/decks/quick.toml"
small=(--set sample.particles=300 --threads 1)
expect() {  # expect STATUS WHAT COMMAND...: stdout in out.log, stderr in err.log
  local want=$1 what=$2; shift 2
  set +e; "$@" > out.log 2> err.log; local rc=$?; set -e
  [ "$rc" = "$want" ] || { echo "$what: expected exit $want, got $rc"; cat out.log err.log; exit 1; }
}
once() {  # once PATTERN WHAT: PATTERN in exactly one line of err.log
  local n; n=$(grep -c -- "$1" err.log || true)
  [ "$n" = 1 ] || { echo "$2: '$1' printed $n times"; cat err.log; exit 1; }
}

expect 2 "deck error" "${mpi[@]}" "$exe" "$quick" --set material.poisson_ratio=0.7
once "poisson_ratio" "deck error"
expect 2 "command-line error" "${mpi[@]}" "$exe" "$quick" --no-such-option
once "no-such-option" "command-line error"
# A checkpoint refused: every rank fails alike (rank 0 read it and told the others).
head -c 3000 "$quick" > broken.h5
expect 3 "corrupt checkpoint" "${mpi[@]}" "$exe" "$quick" "${small[@]}" --set output.directory='"b"' --restart broken.h5
once "polydem: error" "corrupt checkpoint"
grep -q "broken.h5" err.log || { echo "checkpoint not named"; cat err.log; exit 1; }
# The grid does not fit the rank count: a deck error found on every rank.
expect 2 "grid for another rank count" "${mpi[@]}" "$exe" "$quick" "${small[@]}" --set 'domain.grid=[3,1,1]' \
  --set output.directory='"g"'
once "polydem: error" "grid for another rank count"
# A sample that only rank 0 makes and fails to: rank 0 tells the others (the start's checks
# share its error), so every rank fails alike and rank 0 prints it once.
expect 3 "sample that cannot be made" "${mpi[@]}" "$exe" "$quick" --set sample.particles=1 --threads 1 \
  --set output.directory='"n"'
once "polydem: error" "sample that cannot be made"
grep -q "^polydem: error: sample: box side" err.log || { echo "not rank 0's message"; cat err.log; exit 1; }

# A log of a good run on 2 ranks: the thermo lines, no escape codes, no progress line.
"${mpi[@]}" "$exe" "$quick" "${small[@]}" --set stage.1.steps=3000 --set output.thermo=500 \
  --set output.directory='"r"' > run.log 2> run.err
grep -q "^ *3000 " run.log || { echo "no thermo line"; cat run.log; exit 1; }
if grep -q $'\033' run.log || grep -q $'\r' run.log || grep -q "ETA" run.log; then
  echo "terminal control codes or a progress line in the log"; cat -A run.log | head -20; exit 1
fi
echo "cli_mpi_errors: ok"
