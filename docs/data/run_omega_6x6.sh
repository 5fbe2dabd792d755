#!/bin/bash
# ln Omega of the 6x6 lattice at 15 degrees: central uniform windows + geometric tip ranges
F=${FNE:-target/release/fne}
G=h6-15.json  # from: fne generate hexagonal --lx 6 --ly 6 --angle 15 --out h6-15.json
TC=0.5773502691896258
S=4000
$F scan $G --out om6/central --from -0.4 --to 0.4 --steps 1 --windows 40 --samples $S --quiet
for r in "0.25 0.1" "0.12 0.048" "0.06 0.024" "0.03 0.012" "0.015 0.006" "0.0075 0.003"; do
  set -- $r
  lo=$(python3 -c "print($TC-$1)"); hi=$(python3 -c "print($TC-$2)")
  $F scan $G --out om6/max-$2 --from $lo --to $hi --steps 1 --windows 16 --samples $S --quiet
  lo=$(python3 -c "print(-$TC+$2)"); hi=$(python3 -c "print(-$TC+$1)")
  $F scan $G --out om6/min-$2 --from $lo --to $hi --steps 1 --windows 16 --samples $S --quiet
done
echo done
