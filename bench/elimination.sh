#!/usr/bin/env bash
# Where the dense step's time goes, measured by elimination. Builds sable once as it is and once with each
# patch of bench/probes/, each of which replaces a stage of the contact pass by a trivial stand-in that
# keeps the data flow:
#   kernel-stand-in.patch             the force law (Lanes::resolve) by a few multiplications;
#   kernel-and-gather-stand-in.patch  the same, and the batch gather by the gather of the positions only;
#   scan-only.patch                   nothing after the row scan: no batches, no forces.
# The stand-ins give forces of about zero, so the packing falls freely: keep the runs short (500 steps
# move it by less than 0.04 mm), and read only the speeds. The builds run interleaved (bench/ab.sh), one
# thread. The patches apply to the committed code (HEAD), in a separate worktree, so the working tree is
# left alone; they may need refreshing when the contact pass changes.
#   bash bench/elimination.sh [INPUT.csv] [STEPS] [REPEAT]
set -euo pipefail
cd "$(dirname "$0")/.."
input=${1:-/tmp/sable-bench/dense10000.csv}
steps=${2:-500}
repeat=${3:-7}
if [ ! -f "$input" ]; then
  mkdir -p "$(dirname "$input")"
  python3 "${SABLE_SHARED:-../shared}/bench/make_packing.py" dense 10000 -o "$input"
fi
root=$PWD
work=$(mktemp -d)
trap 'git -C "$root" worktree remove --force "$work/tree" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git worktree add -q --detach "$work/tree" HEAD
bins=()
for p in none bench/probes/*.patch; do
  name=$(basename "$p" .patch)
  git -C "$work/tree" checkout -q -- .
  [ "$p" = none ] || git -C "$work/tree" apply "$root/$p"
  # Built from inside the worktree, so that its .cargo/config.toml (target-cpu=native) applies.
  (cd "$work/tree" && cargo build --release -q -p sable-cli --target-dir "$root/target/elimination")
  cp "$root/target/elimination/release/sable" "$work/sable-$name"
  bins+=("$work/sable-$name")
done
bash bench/ab.sh "$input" "$steps" 1 "$repeat" "${bins[@]}"
