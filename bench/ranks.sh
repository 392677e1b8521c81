#!/usr/bin/env bash
# sable across MPI ranks against LIGGGHTS across MPI ranks, back to back on the shared benchmark:
# per case, the median particle-steps per second of LIGGGHTS with 1 and 2 ranks, of sable with 1 and 2
# ranks of 1 thread each (mpirun) and of sable in one process of 2 threads; the 2-rank/1-rank ratios;
# the share of the step spent communicating (sable: rank 0's ghost exchanges, agreement and migrations,
# waiting included; LIGGGHTS: its "Comm" line); sable's ghosts and bytes per step.
#   bash bench/ranks.sh [REPEAT] [STEPS] [CASES...]      CASES: KIND:N (default dense:10000 dense:100000)
# Needs the `mpi` feature's system packages (scripts/install-mpi.sh) and LIGGGHTS (installed by
# ../shared/peers/liggghts/run.sh from Debian when missing). Outputs under ${SABLE_BENCH_OUT:-/tmp/sable-ranks}.
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-3}
steps=${2:-2000}
shift $(( $# > 2 ? 2 : $# )) || true
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(dense:10000 dense:100000)
shared=${SABLE_SHARED:-../shared}
out=${SABLE_BENCH_OUT:-/tmp/sable-ranks}
mkdir -p /tmp/sable-bench "$out"
bash scripts/install-mpi.sh >/dev/null
cargo build --release -q -p sable-cli --features mpi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1]))
for k in sys.argv[2].split('.'): d=d[k]
print(d)" "$1" "$2"; }
ratio() { awk -v a="$1" -v b="$2" 'BEGIN{printf "%.2f", a/b}'; }
# LIGGGHTS' Comm share (% of its loop time) from the newest log of its runner.
# (Its timed run's line, the first: "Comm  time (%) = SECONDS (PERCENT)".)
lcomm() { grep -h "^Comm" "$(ls -t "${LIGGGHTS_BENCH_TMP:-/tmp/liggghts_bench}"/log_*.txt | head -1)" | head -1 \
  | sed 's/.*(\([^()]*\))[^()]*$/\1/'; }
printf "%-7s %7s | %11s %11s %5s %6s | %11s %11s %5s %11s | %6s %8s %10s\n" kind n lig_1r lig_2r ratio comm% \
  sable_1r sable_2r ratio sable_2thr comm% ghosts bytes/step
for c in "${cases[@]}"; do
  IFS=: read -r kind n <<<"$c"
  f=/tmp/sable-bench/$kind$n.csv
  [ -f "$f" ] || python3 "$shared/bench/make_packing.py" "$kind" "$n" -o "$f"
  l1=(); l2=(); s1=(); s2=(); st=(); lc=(); sc=()
  for r in $(seq "$repeat"); do
    tag=$kind-$n-$r
    bash "$shared/peers/liggghts/run.sh" "$kind" "$n" "$steps" 1 >"$out/liggghts-1-$tag.txt" 2>/dev/null
    l1+=("$(tail -1 "$out/liggghts-1-$tag.txt" | cut -d= -f2)")
    bash "$shared/peers/liggghts/run.sh" "$kind" "$n" "$steps" 2 >"$out/liggghts-2-$tag.txt" 2>/dev/null
    l2+=("$(tail -1 "$out/liggghts-2-$tag.txt" | cut -d= -f2)"); lc+=("$(lcomm)")
    ./target/release/sable bench --input "$f" --steps "$steps" --threads 1 --json >"$out/sable-1-$tag.json"
    s1+=("$(json "$out/sable-1-$tag.json" particle_steps_per_s)")
    mpirun -np 2 --bind-to core ./target/release/sable bench --input "$f" --steps "$steps" --threads 1 --json \
      >"$out/sable-2-$tag.json"
    s2+=("$(json "$out/sable-2-$tag.json" particle_steps_per_s)")
    sc+=("$(json "$out/sable-2-$tag.json" decomposition.communication_share)")
    ./target/release/sable bench --input "$f" --steps "$steps" --threads 2 --json >"$out/sable-t-$tag.json"
    st+=("$(json "$out/sable-t-$tag.json" particle_steps_per_s)")
  done
  m() { printf '%s\n' "$@" | median; }
  L1=$(m "${l1[@]}"); L2=$(m "${l2[@]}"); S1=$(m "${s1[@]}"); S2=$(m "${s2[@]}"); ST=$(m "${st[@]}")
  j="$out/sable-2-$kind-$n-1.json"
  printf "%-7s %7s | %11.4e %11.4e %5s %6s | %11.4e %11.4e %5s %11.4e | %6.1f %8s %10s\n" "$kind" "$n" "$L1" "$L2" \
    "$(ratio "$L2" "$L1")" "$(m "${lc[@]}")" "$S1" "$S2" "$(ratio "$S2" "$S1")" "$ST" \
    "$(awk -v x="$(m "${sc[@]}")" 'BEGIN{print 100*x}')" "$(json "$j" decomposition.ghosts)" \
    "$(json "$j" decomposition.ghost_bytes_per_step)"
  echo "  physics (first repeat): mean_z 1 rank $(json "$out/sable-1-$kind-$n-1.json" mean_z), 2 ranks $(json "$j" mean_z);" \
    "contacts/particle $(json "$out/sable-1-$kind-$n-1.json" contacts_per_particle), $(json "$j" contacts_per_particle)"
done
