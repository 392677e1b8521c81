#!/usr/bin/env bash
# A/B comparison of sable binaries on one benchmark case: runs each binary in turn, REPEAT times, and
# prints each binary's particle-steps per second sorted (the machine's noise only ever slows a run down,
# so compare the best and the median).
#   bash bench/ab.sh INPUT.csv STEPS THREADS REPEAT BINARY...
# e.g. cp target/release/sable /tmp/sable_a; (change, build); bash bench/ab.sh \
#        /tmp/sable-bench/dense10000.csv 2000 1 5 /tmp/sable_a target/release/sable
set -euo pipefail
[ $# -ge 5 ] || { echo "usage: $0 INPUT.csv STEPS THREADS REPEAT BINARY..." >&2; exit 2; }
input=$1 steps=$2 threads=$3 repeat=$4
shift 4
declare -A runs
for _ in $(seq "$repeat"); do
  for b in "$@"; do
    v=$("$b" bench --input "$input" --steps "$steps" --threads "$threads" | tail -1 | cut -d= -f2)
    runs[$b]="${runs[$b]:-} $v"
  done
done
for b in "$@"; do echo "$b: $(echo ${runs[$b]} | tr ' ' '\n' | sort -g | tr '\n' ' ')"; done
