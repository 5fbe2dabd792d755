#!/usr/bin/env bash
# Reproduce the figures of docs/tutorial.md (SVG, and PNG when rsvg-convert is installed).
#
#   bash docs/make-figures.sh                 # publication run into docs/figures/
#   SAMPLES=small bash docs/make-figures.sh --check
#                                             # tiny run into a temporary directory, then check
#                                             # every expected SVG (what CI runs)
#   bash docs/make-figures.sh --out DIR       # write the figures to DIR instead
#
# Environment:
#   SAMPLES  recorded samples per chain of the snooker runs (default 400000; "small" = 2000).
#            The 16x16 lattice uses SAMPLES/80 per chain, the ln Omega scan SAMPLES/200 per
#            window and per tau (at least 200 and 2000).
#   FNE      the fne binary (default: built with `cargo build --release`, target/release/fne).
#   WORK     directory for the runs' outputs (default: a fresh temporary directory, removed
#            at the end).
set -euo pipefail
cd "$(dirname "$0")/.."

check=0
out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --check) check=1 ;;
    --out) out="${2:?--out needs a directory}"; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    *) echo "make-figures.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done

samples="${SAMPLES:-400000}"
[ "$samples" = small ] && samples=2000
case "$samples" in
  ''|*[!0-9]*) echo "make-figures.sh: SAMPLES must be a number or 'small', got '$samples'" >&2; exit 2 ;;
esac
max() { if [ "$1" -gt "$2" ]; then echo "$1"; else echo "$2"; fi; }
hex_samples=$(max $((samples / 80)) 200)
scan_samples=$(max $((samples / 200)) 2000)

if [ -z "$out" ]; then
  if [ "$check" = 1 ]; then out="$(mktemp -d)/figures"; else out=docs/figures; fi
fi
mkdir -p "$out"

if [ -z "${FNE:-}" ]; then
  cargo build --release --quiet
  FNE=target/release/fne
fi
own_work=0
if [ -z "${WORK:-}" ]; then
  WORK="$(mktemp -d)"
  own_work=1
fi
cleanup() { if [ "$own_work" = 1 ]; then rm -rf "$WORK"; fi; }
trap cleanup EXIT

fne() { "$FNE" "$@"; }
step() { echo "== $*" >&2; }
t0=$(date +%s)

# ---- Fig. 6.4: three balls, interparticle and wall forces with the exact densities ----------
step "3 balls: $samples samples per chain"
fne sample geometries/snooker-3.json --samples "$samples" --bins 50 --out "$WORK/snooker-3" --quiet
fne plot pdf "$WORK/snooker-3" --quiet --classes interparticle,wall \
  --exact snooker3-interparticle,snooker3-wall \
  --title "Fig. 6.4: 3 balls, P(f) and the exact densities" --out "$out/fig6.4-snooker3.svg"

# ---- Fig. 6.6: six balls, P(f), P(f/<f>) and the tail near f_max ---------------------------
step "6 balls: $samples samples per chain"
fne sample geometries/snooker-6.json --samples "$samples" --bins 60 --out "$WORK/snooker-6" --quiet
fne plot pdf "$WORK/snooker-6" --quiet --classes typeI,typeII,boundary \
  --title "Fig. 6.6 (left): 6 balls, P(f)" --out "$out/fig6.6-snooker6-pdf.svg"
fne plot pdf "$WORK/snooker-6" --quiet --classes typeI,typeII,boundary --scaled \
  --title "Fig. 6.6 (right): 6 balls, P(f/<f>)" --out "$out/fig6.6-snooker6-scaled.svg"
fne plot tail "$WORK/snooker-6" --quiet --classes typeI,boundary \
  --guides typeI=3,typeI=4,boundary=3 \
  --title "Fig. 6.6 (inset): 6 balls, tails near f_max" --out "$out/fig6.6-snooker6-tail.svg"

# ---- The 16x16 triangular lattice at isotropic stress ---------------------------------------
step "hexagonal 16x16: $hex_samples samples per chain"
fne sample geometries/hexagonal-16x16.json --samples "$hex_samples" --out "$WORK/hex" --quiet
fne plot pdf "$WORK/hex" --quiet --classes all --scaled \
  --title "Triangular lattice 16x16: P(f/<f>)" --out "$out/hexagonal-16x16-linear.svg"
fne plot pdf "$WORK/hex" --quiet --classes all --scaled --log \
  --title "Triangular lattice 16x16: P(f/<f>), log scale" --out "$out/hexagonal-16x16-log.svg"
fne plot network geometries/hexagonal-16x16.json --quiet --forces "$WORK/hex/last-sample.csv" \
  --title "Triangular lattice 16x16: a typical network (tau = 0)" \
  --out "$out/network-hexagonal-16x16-typical.svg"

# ---- Failure threshold of the diluted lattice: the extremal networks -------------------------
step "threshold of the diluted 16x16 lattice"
fne threshold geometries/diluted-16x16.json --out "$WORK/threshold" --quiet
fne plot network geometries/diluted-16x16.json --quiet --forces "$WORK/threshold/extremal-max.csv" \
  --title "Diluted lattice: the network at tau_max" --out "$out/network-diluted-16x16-taumax.svg"
fne plot network geometries/diluted-16x16.json --quiet --forces "$WORK/threshold/extremal-min.csv" \
  --title "Diluted lattice: the network at tau_min" --out "$out/network-diluted-16x16-taumin.svg"

# ---- ln Omega(tau) of a small lattice ---------------------------------------------------------
step "ln Omega(tau) of the 4x4 lattice: $scan_samples samples per chain and window"
fne generate hexagonal --lx 4 --ly 4 --out "$WORK/hexagonal-4x4.json" --quiet
fne scan "$WORK/hexagonal-4x4.json" --samples "$scan_samples" --out "$WORK/scan" --quiet
fne plot omega "$WORK/scan" --quiet \
  --title "Triangular lattice 4x4: ln Omega(tau)" --out "$out/omega-hexagonal-4x4.svg"

# ---- PNGs -----------------------------------------------------------------------------------
if command -v rsvg-convert >/dev/null 2>&1; then
  for f in "$out"/*.svg; do rsvg-convert "$f" -o "${f%.svg}.png"; done
else
  echo "rsvg-convert not found (apt-get install -y librsvg2-bin): SVGs only" >&2
fi

# ---- Check: every figure exists, is an SVG, and carries its title and legend labels ---------
if [ "$check" = 1 ]; then
  fail=0
  expect() {
    local file="$out/$1"; shift
    if [ ! -s "$file" ]; then echo "missing: $file" >&2; fail=1; return; fi
    if ! grep -q '<svg' "$file" || ! grep -q '</svg>' "$file"; then
      echo "not an SVG: $file" >&2; fail=1; return
    fi
    # "=TEXT": a line that is exactly TEXT (plotters writes each label on a line of its own);
    # otherwise TEXT anywhere in the file.
    local s
    for s in "$@"; do
      case "$s" in
        =*) grep -qxF -- "${s#=}" "$file" || { echo "$file lacks the label '${s#=}'" >&2; fail=1; } ;;
        *) grep -qF -- "$s" "$file" || { echo "$file lacks '$s'" >&2; fail=1; } ;;
      esac
    done
  }
  expect fig6.4-snooker3.svg "Fig. 6.4: 3 balls" "=interparticle" "=wall" \
    "exact: snooker3-interparticle" "exact: snooker3-wall"
  expect fig6.6-snooker6-pdf.svg "Fig. 6.6 (left)" "=typeI" "=typeII" "=boundary"
  expect fig6.6-snooker6-scaled.svg "Fig. 6.6 (right)" "=typeI" "=typeII" "=boundary"
  expect fig6.6-snooker6-tail.svg "Fig. 6.6 (inset)" "typeI (f_max = 2.5981)" \
    "boundary (f_max = 3.0000)" "typeI: c (f_max - f)^4" "boundary: c (f_max - f)^3"
  expect hexagonal-16x16-linear.svg "Triangular lattice 16x16: P(f/&lt;f&gt;)" "=all"
  expect hexagonal-16x16-log.svg "log scale" "=all"
  expect network-hexagonal-16x16-typical.svg "a typical network" "<circle" "<line"
  expect network-diluted-16x16-taumax.svg "network at tau_max" "<circle" "<line"
  expect network-diluted-16x16-taumin.svg "network at tau_min" "<circle" "<line"
  expect omega-hexagonal-4x4.svg "ln Omega(tau)" "umbrella windows, stitched"
  if [ "$fail" = 1 ]; then echo "make-figures.sh --check: FAILED ($out)" >&2; exit 1; fi
  echo "make-figures.sh --check: all figures present in $out" >&2
fi
echo "figures in $out/ ($(( $(date +%s) - t0 )) s)" >&2
