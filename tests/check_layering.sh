#!/bin/bash
# The floors of src/ (README, Layout): every #include "FOLDER/..." of a file under src/F/ names F
# itself or a folder F may include, so includes point downwards only and no two folders include
# each other. Also: every header opens (after #pragma once) with a comment saying what it holds.
# Usage: check_layering.sh SRC_DIR
set -u
src=${1:?usage: check_layering.sh SRC_DIR}
declare -A may=(
  [core]=""
  [neighbor]="core"
  [comm]="core"
  [physics]="core neighbor"
  [run]="core neighbor comm physics"
  [io]="core neighbor comm physics run"
  [analysis]="core neighbor comm physics run io"
  [protocol]="core neighbor comm physics run io analysis"
  [app]="core neighbor comm physics run io analysis protocol"
)
bad=0
for dir in "$src"/*/; do
  floor=$(basename "$dir")
  if [[ -z ${may[$floor]+set} ]]; then
    echo "src/$floor/: a folder with no floor; add it to tests/check_layering.sh and README's Layout"
    bad=1
    continue
  fi
  for file in "$dir"*.hpp "$dir"*.cpp; do
    [[ -e $file ]] || continue
    while IFS=: read -r line target; do
      to=${target%%/*}
      [[ $to == "$floor" || " ${may[$floor]} " == *" $to "* ]] && continue
      echo "src/$floor/$(basename "$file"):$line includes \"$target\": $floor may include only: ${may[$floor]:-itself}"
      bad=1
    done < <(grep -n '^#include "[a-z_]*/' "$file" | sed 's/^\([0-9]*\):#include "\([^"]*\)".*/\1:\2/')
  done
  for header in "$dir"*.hpp; do
    [[ -e $header ]] || continue
    if [[ $(grep -v '^#pragma once' "$header" | head -1) != '//'* ]]; then
      echo "src/$floor/$(basename "$header"): does not open with a comment saying what it holds"
      bad=1
    fi
  done
done
[[ $bad == 0 ]] && echo "layering: every include points to its own floor or one below"
exit $bad
