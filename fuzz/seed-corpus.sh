#!/usr/bin/env bash
# Seed corpora for the `checkpoint` and `cli_args` fuzz targets (docs/robustness.md, Fuzzing):
#
#   fuzz/seed-corpus.sh            # then: cd fuzz && RUSTC_BOOTSTRAP=1 cargo fuzz run checkpoint
#
# corpus/checkpoint/: real checkpoint.bin files of small snooker-6 runs made with the release
# binary (FNE, default target/release/fne): finished runs with other chain counts, bins and
# burn-in, a shard, a merge, and a run killed while sampling (a mid-run checkpoint).
# corpus/cli_args/: argument vectors, one argument per line, for every subcommand, written
# against the fixtures the target puts in its scratch directory (snooker-3.json,
# snooker-6.json, hex.json = `fne generate hexagonal --lx 3 --ly 4` with a stress target, and
# run/, a finished 2-chain run of snooker-3). Existing corpus files are kept.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
fne="$(realpath "${FNE:-$here/../target/release/fne}")"
[ -x "$fne" ] || { echo "seed-corpus: no fne binary at $fne (cargo build --release, or set FNE)" >&2; exit 2; }
geo="$here/../geometries/snooker-6.json"
ck="$here/corpus/checkpoint"
cl="$here/corpus/cli_args"
mkdir -p "$ck" "$cl"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

run() { "$fne" sample "$geo" --quiet --out "$tmp/$1" "${@:2}"; cp "$tmp/$1/checkpoint.bin" "$ck/$1.bin"; }
run c2-s200 --chains 2 --samples 200
run c4-s300-b10 --chains 4 --samples 300 --bins 10 --burn-in 50
run c1-s100-thin3 --chains 1 --samples 100 --thin 3 --seed 9
run shard0of2 --chains 4 --samples 200 --shard 0/2 --burn-in 200
run shard1of2 --chains 4 --samples 200 --shard 1/2 --burn-in 200
"$fne" merge --quiet --out "$tmp/merged" "$tmp/shard0of2" "$tmp/shard1of2"
cp "$tmp/merged/checkpoint.bin" "$ck/merged.bin"
# killed while sampling: its last periodic checkpoint
timeout -s KILL 3 "$fne" sample "$geo" --quiet --out "$tmp/mid" --chains 2 --samples 100000000 \
  --checkpoint-secs 0.5 || true
cp "$tmp/mid/checkpoint.bin" "$ck/mid-run.bin"

seed() { printf '%s\n' "${@:2}" | head -c -1 >"$cl/$1"; }
seed info info snooker-6.json
seed info-json info snooker-3.json --json
seed sample sample snooker-3.json --out s --samples 20 --chains 2 --burn-in 20
seed sample-shard sample snooker-6.json --out s --samples 20 --chains 2 --shard 1/2 --burn-in 20 --bins 8
seed sample-resume sample --resume run --samples 60
seed merge merge run --out m
seed threshold threshold hex.json
seed threshold-out threshold hex.json --out t
seed scan scan hex.json --out sc --steps 2 --samples 100 --chains 1 --burn-in 10 --windows 4 --max-windows 8
seed scan-fixed scan hex.json --out sc --steps 2 --samples 50 --chains 1 --burn-in 10 --windows 4 --fixed-windows
seed tail tail snooker-3.json --out tl --samples 100 --chains 2 --burn-in 10 --max-windows 2 --down-to 1e-3
seed yield yield hex.json --angles 4 --out y
seed random random --like snooker-3.json --out r --realizations 2 --samples 20 --chains 1 --burn-in 10
seed export export snooker-3.json --out e.json
seed export-basis export hex.json --out e.json --basis-out b.json
seed plot-pdf plot pdf run --out p.svg --scaled --log
seed plot-network plot network snooker-3.json --forces run/last-sample.csv --out n.svg
seed generate-snooker generate snooker --rows 4 --out g.json
seed generate-hexagonal generate hexagonal --lx 3 --ly 4 --out h.json
seed generate-jammed generate jammed --n 32 --seed 3 --dphi 0.05 --out j.json
echo "seed-corpus: $(ls "$ck" | wc -l) checkpoints in $ck, $(ls "$cl" | wc -l) argument vectors in $cl"
