#!/usr/bin/env bash
# Input and output errors that name what went wrong (issue #19): a directory given as the data
# file; a damaged newest checkpoint refused by name, with the intact older ones named and how to
# restart from one; a LAMMPS data file with a bad atom line refused at file:line; output that
# cannot be written carries the OS reason (a name too long, a path through a file). (EACCES is not tested here: the suite may run as root, which bypasses it.)
# Usage: cli_io_errors.sh POLYDEM SOURCE_DIR
set -euo pipefail
exe=$1; src=$2
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cd "$work"
quick="$src/tests/decks/quick.toml"
fail() { echo "cli_io_errors: $*"; exit 1; }
# The quick deck reading its sample from a file (the generator's keys out).
grep -Ev '^(psd|size_ratio|d_max|particles|seed|solid_fraction) ' "$quick" > fromfile.toml

# A directory as [sample] file: an input error (status 2) naming the key and saying what it is.
mkdir adir
set +e; msg=$("$exe" fromfile.toml --set sample.file='"adir"' --threads 1 2>&1); rc=$?; set -e
[ $rc = 2 ] || fail "directory as the data file: expected exit 2, got $rc: $msg"
echo "$msg" | grep -q "\[sample\] file" && echo "$msg" | grep -q "'adir' is a directory" \
  || fail "directory as the data file not named as such: $msg"

# A damaged newest checkpoint: refused by name; the older intact ones are named, with the way to
# restart from one, and that way works.
"$exe" "$quick" --threads 1 --set stage.1.steps=200 --set stage.2.steps=100 --set output.checkpoint=100 \
  --set output.directory='"c"' > run.log
newest=c/$(cat c/latest)
[ "$newest" = c/checkpoint_0000000300.h5 ] || fail "expected the step-300 checkpoint as latest, got $newest"
size=$(stat -c %s "$newest")
dd if=/dev/urandom of="$newest" bs=1 count=64 seek=$((size / 2)) conv=notrunc status=none
set +e; msg=$("$exe" "$quick" --threads 1 --set output.directory='"c"' --restart c 2>&1); rc=$?; set -e
[ $rc != 0 ] || fail "a damaged checkpoint was accepted"
echo "$msg" | grep -q "checkpoint_0000000300.h5" || fail "the damaged checkpoint is not named: $msg"
echo "$msg" | grep -q "c/checkpoint_0000000200.h5, c/checkpoint_0000000100.h5" \
  || fail "the intact older checkpoints are not named: $msg"
echo "$msg" | grep -q -- "--restart c/checkpoint_0000000200.h5" || fail "no way to restart given: $msg"
"$exe" "$quick" --threads 1 --set output.directory='"c"' --restart c/checkpoint_0000000200.h5 > again.log \
  || fail "the named intact checkpoint does not restart"

# A LAMMPS data file with an atom id of 0, text after the fields, or image flags that are not
# integers: refused, naming file:line (the first Atoms line, edited in a file polydem wrote).
first=$(awk '/^Atoms/ {n = NR + 2} n && NR == n {print NR; exit}' c/initial.data)
for edit in 's/^[0-9]* /0 /' 's/$/ junk/' 's/ 0 0 0$/ a b c/'; do
  sed "${first}${edit}" c/initial.data > edited.data
  set +e; msg=$("$exe" fromfile.toml --threads 1 --set sample.file='"edited.data"' --set stage.1.steps=1 --set stage.2.steps=1 \
    --set output.directory='"e"' 2>&1); rc=$?; set -e
  [ $rc != 0 ] && echo "$msg" | grep -q "edited.data:$first:" \
    || fail "data file edited by '$edit' not refused at edited.data:$first (exit $rc): $msg"
done

# Output that cannot be written: the OS reason is in the message.
long=$(printf 'n%.0s' $(seq 1 300))
set +e; msg=$("$exe" "$quick" --threads 1 --set stage.1.steps=10 --set stage.2.steps=10 \
  --set output.directory="\"$long\"" 2>&1); rc=$?; set -e
[ $rc != 0 ] && echo "$msg" | grep -q "File name too long" || fail "a name too long: no OS reason: $msg"
echo "precious" > afile
set +e; msg=$("$exe" "$quick" --threads 1 --set stage.1.steps=10 --set stage.2.steps=10 \
  --set output.directory='"afile/out"' 2>&1); rc=$?; set -e
[ $rc != 0 ] && echo "$msg" | grep -q "afile/out" && echo "$msg" | grep -q "Not a directory" \
  || fail "an output directory through a file: no OS reason: $msg"
[ "$(cat afile)" = precious ] || fail "the file in the way was touched"
echo "cli_io_errors: ok"
