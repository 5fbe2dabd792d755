#!/bin/bash
# diluted 16x16 at 15 degrees: tip exponents from geometric tip ranges, and a central piece
F=${FNE:-target/release/fne}
G=diluted-15.json  # geometries/diluted-16x16.json with target.angle_deg = 15
TMAX=0.4948716593053891
TMIN=-0.5107329304369778
S=500
for r in "0.005 0.002" "0.0125 0.005"; do
  set -- $r
  lo=$(python3 -c "print($TMAX-$1)"); hi=$(python3 -c "print($TMAX-$2)")
  $F scan $G --out omd15/max-$2 --from $lo --to $hi --steps 1 --windows 48 --samples $S --burn-in 50 --quiet
  lo=$(python3 -c "print($TMIN+$2)"); hi=$(python3 -c "print($TMIN+$1)")
  $F scan $G --out omd15/min-$2 --from $lo --to $hi --steps 1 --windows 48 --samples $S --burn-in 50 --quiet
done
$F scan $G --out omd15/central --from -0.2 --to 0.2 --steps 1 --windows 40 --samples $S --burn-in 50 --quiet
echo done
