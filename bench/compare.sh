#!/usr/bin/env bash
# Runs sable and LIGGGHTS back to back on the shared granular benchmark and prints, per case, the median
# particle-steps per second of each and their ratio, the same for the best run of each (this machine's
# noise only ever slows a run down, so the best runs vary least), then peak memory and the physics after
# the run.
#   bash bench/compare.sh [REPEAT] [STEPS] [CASES...]
# CASES are KIND:N:CORES (default: loose:10000:1 loose:10000:2 dense:10000:1 dense:10000:2
# dense:100000:1 dense:100000:2). LIGGGHTS runs through ../shared/peers/liggghts/run.sh, which installs it
# from Debian (apt-get) when it is missing; set SABLE_SHARED to point elsewhere than ../shared.
# Each repeat runs LIGGGHTS then sable for a case, so both see the same machine state. Every run's output
# is kept under ${SABLE_BENCH_OUT:-/tmp/sable-compare}. After the timed cases, sable runs each dense case
# once more with leapfrog-kdk (velocity Verlet, LIGGGHTS' scheme) for the physics comparison.
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=${1:-3}
steps=${2:-2000}
shift $(( $# > 2 ? 2 : $# )) || true
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=(loose:10000:1 loose:10000:2 dense:10000:1 dense:10000:2 dense:100000:1 dense:100000:2)
shared=${SABLE_SHARED:-../shared}
out=${SABLE_BENCH_OUT:-/tmp/sable-compare}
mkdir -p /tmp/sable-bench "$out"
[ -x /usr/bin/time ] || DEBIAN_FRONTEND=noninteractive apt-get install -y time >&2
cargo build --release -q -p sable-cli
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
field() { grep -o "$1=[^ ]*" | head -1 | cut -d= -f2; }
json() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$1" "$2"; }
rss() { grep "Maximum resident" "$1" | awk '{print $NF}'; }
summary=()
printf "%-8s %7s %5s %14s %14s %7s %14s %14s %7s\n" kind n cores liggghts sable ratio best_liggghts best_sable \
  best_ratio
for c in "${cases[@]}"; do
  IFS=: read -r kind n cores <<<"$c"
  f=/tmp/sable-bench/$kind$n.csv
  [ -f "$f" ] || python3 "$shared/bench/make_packing.py" "$kind" "$n" -o "$f"
  l=(); s=()
  for r in $(seq "$repeat"); do
    tag=$kind-$n-$cores-$r
    bash "$shared/peers/liggghts/run.sh" "$kind" "$n" "$steps" "$cores" >"$out/liggghts-$tag.txt" 2>/dev/null
    l+=("$(tail -1 "$out/liggghts-$tag.txt" | cut -d= -f2)")
    /usr/bin/time -v -o "$out/sable-$tag.time" ./target/release/sable bench --input "$f" --steps "$steps" \
      --threads "$cores" --json >"$out/sable-$tag.json"
    s+=("$(json "$out/sable-$tag.json" particle_steps_per_s)")
  done
  lm=$(printf '%s\n' "${l[@]}" | median); sm=$(printf '%s\n' "${s[@]}" | median)
  lb=$(printf '%s\n' "${l[@]}" | sort -g | tail -1); sb=$(printf '%s\n' "${s[@]}" | sort -g | tail -1)
  ratio() { awk -v a="$1" -v b="$2" 'BEGIN{print a/b}'; }
  printf "%-8s %7s %5s %14.4e %14.4e %7.2f %14.4e %14.4e %7.2f\n" "$kind" "$n" "$cores" "$lm" "$sm" \
    "$(ratio "$sm" "$lm")" "$lb" "$sb" "$(ratio "$sb" "$lb")"
  tag=$kind-$n-$cores-1
  lrss=$(field peak_rss_kb_sum_ranks <"$out/liggghts-$tag.txt"); srss=$(rss "$out/sable-$tag.time")
  summary+=("$(printf "%-8s %7s %5s %10s %10s  %s %s %s | %s %s %s" "$kind" "$n" "$cores" "$lrss" "$srss" \
    "$(field mean_z_m <"$out/liggghts-$tag.txt")" "$(field ke_trans_J <"$out/liggghts-$tag.txt")" \
    "$(field contacts_per_atom <"$out/liggghts-$tag.txt")" "$(json "$out/sable-$tag.json" mean_z)" \
    "$(json "$out/sable-$tag.json" kinetic_energy)" "$(json "$out/sable-$tag.json" contacts_per_particle)")")
done
echo
echo "peak memory (kB; LIGGGHTS: sum over ranks) and physics after the run (first repeat):"
printf "%-8s %7s %5s %10s %10s  %s\n" kind n cores liggghts sable "liggghts: mean_z KE contacts/p | sable (leapfrog-dkd): same"
printf '%s\n' "${summary[@]}"
echo
echo "sable with leapfrog-kdk (velocity Verlet, as LIGGGHTS), 1 thread: mean_z KE contacts/p"
for c in "${cases[@]}"; do
  IFS=: read -r kind n cores <<<"$c"
  [ "$kind" = dense ] && [ "$cores" = 1 ] || continue
  ./target/release/sable bench --input "/tmp/sable-bench/$kind$n.csv" --steps "$steps" --threads 1 \
    --scheme leapfrog-kdk --json >"$out/sable-kdk-$kind-$n.json"
  printf "%-8s %7s  %s %s %s\n" "$kind" "$n" "$(json "$out/sable-kdk-$kind-$n.json" mean_z)" \
    "$(json "$out/sable-kdk-$kind-$n.json" kinetic_energy)" "$(json "$out/sable-kdk-$kind-$n.json" contacts_per_particle)"
done
