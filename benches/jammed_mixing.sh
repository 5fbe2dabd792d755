#!/usr/bin/env bash
# Mixing options on jammed packings (issue 13, item 4): work per option.
#
#   benches/jammed_mixing.sh SCENE SAMPLES SEEDS [OPTIONS]
#
#   SCENE    packing file (geometries/jammed-256.json, or
#            `fne generate jammed --n 1024 --seed 1 --out j1024.json`)
#   SAMPLES  --samples per run (the same for every option unless OPTIONS overrides it)
#   SEEDS    a count N (seeds 1..N), a range A..B, or a list 1,2,5
#   OPTIONS  comma-separated letters to run (default a,b,c,d,e,f,g); `g:20000` runs option g
#            with 20000 samples instead of SAMPLES (the table says so)
#
#   a  defaults                       b  --moves coordinate
#   c  --reflect 0.9                  d  --rounding on
#   e  --rounding on --reflect 0.9    f  --rounding auto
#   g  --moves isotropic --rounding on
#   h  --basis mixed (wheels + dense complement; diluted lattices, issue 13 item 5)
#
# Every run: `fne sample SCENE --chains 1 --samples S --seed K --quiet` (burn-in: the default,
# auto), one at a time, timed by /usr/bin/time (user + sys of the whole process, setup
# included). Observable: pooled var(f/<f>) of class `all` = variance / mean^2 from
# summary.json. Work = sd(observable over seeds)^2 / seeds x mean CPU-s (lower is better).
# Runs whose summary.json exists are not repeated, so the script can be re-run with more
# seeds; TABLE_ONLY=1 only prints the table of what is there.
#
# Environment: FNE (binary; default target/release/fne of this repository), OUT (scratch
# directory; default /tmp/jammed_mixing/<scene name>), EXTRA (flags added to every run, e.g.
# `--max-burn-in 12800`).
set -euo pipefail

if [ $# -lt 3 ]; then
  sed -n '2,30p' "$0"; exit 2
fi
scene=$1; samples=$2; seeds_arg=$3; opts_arg=${4:-a,b,c,d,e,f,g}
here=$(cd "$(dirname "$0")/.." && pwd)
FNE=${FNE:-$here/target/release/fne}
name=$(basename "$scene" .json)
OUT=${OUT:-/tmp/jammed_mixing/$name}
mkdir -p "$OUT"

case $seeds_arg in
  *..*) seeds=$(seq "${seeds_arg%..*}" "${seeds_arg#*..}") ;;
  *,*)  seeds=$(echo "$seeds_arg" | tr ',' ' ') ;;
  *)    seeds=$(seq 1 "$seeds_arg") ;;
esac

flags_of() {
  case $1 in
    a) echo "" ;;
    b) echo "--moves coordinate" ;;
    c) echo "--reflect 0.9" ;;
    d) echo "--rounding on" ;;
    e) echo "--rounding on --reflect 0.9" ;;
    f) echo "--rounding auto" ;;
    g) echo "--moves isotropic --rounding on" ;;
    h) echo "--basis mixed" ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
}

echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) cores, load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# scene $scene, samples $samples, seeds $(echo $seeds | tr '\n' ' '), binary $FNE ($("$FNE" --version 2>/dev/null || echo '?'))"
opt_list=""
for spec in $(echo "$opts_arg" | tr ',' ' '); do
  o=${spec%%:*}; s=$samples
  [ "$spec" != "$o" ] && s=${spec#*:}
  flags_of "$o" > /dev/null
  opt_list="$opt_list $o:$s"
done
# seeds outer, options inner: a drift of the machine's load hits every option alike
for k in $seeds; do
  [ "${TABLE_ONLY:-0}" = 1 ] && break
  for os in $opt_list; do
    o=${os%%:*}; s=${os#*:}
    d=$OUT/$o-s$s-seed$k
    [ -f "$d/summary.json" ] && continue
    rm -rf "$d"
    # shellcheck disable=SC2046
    if ! /usr/bin/time -f "%U %S %e" -o "$d.time" \
        "$FNE" sample "$scene" --chains 1 --samples "$s" --seed "$k" --quiet \
        $(flags_of "$o") ${EXTRA:-} --out "$d" > "$d.log" 2>&1; then
      echo "# option $o seed $k failed: $(tail -n 3 "$d.log" | tr '\n' ' ')"
    fi
  done
done
echo "# load average at end: $(cut -d' ' -f1-3 /proc/loadavg)"

python3 - "$OUT" "$opt_list" $seeds <<'EOF'
import json, math, os, sys
out, opt_list, seeds = sys.argv[1], sys.argv[2].split(), [int(k) for k in sys.argv[3:]]
flags = {"a": "defaults", "b": "--moves coordinate", "c": "--reflect 0.9",
         "d": "--rounding on", "e": "--rounding on --reflect 0.9", "f": "--rounding auto",
         "g": "--moves isotropic --rounding on", "h": "--basis mixed"}
rows = []
for spec in opt_list:
    o, s = spec.split(":")
    obs, cpu, burn, ess, slow, applied, moves, dikin = [], [], [], [], [], set(), set(), set()
    for k in seeds:
        d = f"{out}/{o}-s{s}-seed{k}"
        try:
            j = json.load(open(f"{d}/summary.json"))
            u, sy, _ = open(f"{d}.time").read().split()[-3:]
        except (OSError, ValueError):
            continue
        c = [c for c in j["results"]["classes"] if c["name"] == "all"][0]
        obs.append(c["variance"] / c["mean"] ** 2)
        cpu.append(float(u) + float(sy))
        burn.append(j["results"]["burn_in"]["sweeps"])
        ess.append(c["second_moment_diag"]["ess_bulk"])
        slow.append(j["results"]["slowest_force"]["ess"])
        applied.add("yes" if j["rounding"]["applied"] else "no")
        moves.add(j["moves"])
        if j["rounding"]["dikin_condition"] is not None:
            dikin.add(f'{j["rounding"]["dikin_condition"]:.3g}')
    n = len(obs)
    if n == 0:
        rows.append((o, s, 0)); continue
    m = sum(obs) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in obs) / (n - 1)) if n > 1 else float("nan")
    se = sd / math.sqrt(n)
    mc = sum(cpu) / n
    rows.append((o, s, n, m, se, sd, mc, se * se * mc, sum(burn) / n, min(burn), max(burn),
                 sum(ess) / n, sum(e / c for e, c in zip(ess, cpu)) / n,
                 "/".join(sorted(applied)), "/".join(sorted(moves)), "/".join(sorted(dikin)) or "-",
                 sum(slow) / n))
ok = [r for r in rows if r[2] > 1]
base = next((r for r in ok if r[0] == "a"), ok[0] if ok else None)
w = [1 / r[4] ** 2 for r in ok if r[4] > 0]
pooled = sum(r[3] / r[4] ** 2 for r in ok if r[4] > 0) / sum(w) if w else float("nan")
print(f"\npooled (inverse-variance weighted over options) var(f/<f>) = {pooled:.5f}\n")
print("| option | flags | samples | seeds | moves | rounding applied (Dikin cond.) | var(f/<f>) mean ± SE | z vs (a) | z vs pooled | CPU-s mean | work = SE² × CPU-s | work / work(a) | burn-in sweeps mean (min-max) | ESS <f²> mean | ESS <f²> / CPU-s | ESS slowest force mean |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    if r[2] == 0:
        print(f"| {r[0]} | {flags[r[0]]} | {r[1]} | 0 | no runs | | | | | | | | | | | |"); continue
    o, s, n, m, se, sd, mc, work, bm, bmin, bmax, essm, esspc, app, mv, dk, sl = r
    zb = (m - base[3]) / math.hypot(se, base[4]) if base and o != base[0] else 0.0
    zp = (m - pooled) / se if se > 0 else float("nan")
    flag = " **(>3σ)**" if abs(zb) > 3 or abs(zp) > 3 else ""
    rel = work / base[7] if base else float("nan")
    print(f"| {o} | {flags[o]} | {s} | {n} | {mv} | {app} ({dk}) | {m:.5f} ± {se:.5f}{flag} | {zb:+.1f} | {zp:+.1f} | {mc:.2f} | {work:.2e} | {rel:.2f} | {bm:.0f} ({bmin}-{bmax}) | {essm:.0f} | {esspc:.1f} | {sl:.0f} |")
EOF
