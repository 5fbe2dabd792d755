"""LAMMPS dumps through the Python API: one written by a small generator here (a jammed
packing shipped with fne, atoms shuffled, columns in another order, two timesteps), and a
hand-made dump with two timesteps, shuffled columns and walls; bad dumps raise GeometryError
with FILE: line L."""

import json

import numpy as np
import pytest

import fne


def write_dump(path, d, order, lo=0.0):
    L = d["periodic_box"]
    n = len(d["particles"])
    with open(path, "w") as f:
        for ts, squeeze in [(100, 0.8), (200, 1.0)]:
            f.write(f"ITEM: TIMESTEP\n{ts}\nITEM: NUMBER OF ATOMS\n{n}\n")
            f.write(f"ITEM: BOX BOUNDS pp pp pp\n{lo!r} {lo + L[0]!r}\n{lo!r} {lo + L[1]!r}\n-0.5 0.5\n")
            f.write("ITEM: ATOMS z radius y id type x\n")
            for k in order:
                p = d["particles"][k]
                x, y = p["position"]
                f.write(f"0 {p['radius']!r} {y + lo!r} {k + 1} 1 {x * squeeze + lo!r}\n")


def test_generated_dump_round_trip(tmp_path, geometries):
    d = json.loads((geometries / "jammed-256.json").read_text())
    order = np.random.default_rng(1).permutation(len(d["particles"]))
    dump = tmp_path / "jammed.dump"
    write_dump(dump, d, order)
    p = fne.Packing.from_lammps(dump, overlapping=True, tolerance=d["contact_tolerance"])
    assert p.import_report["rattlers"] == 6
    want = [(c["i"], c["j"]) for c in d["contacts"]]
    assert list(map(tuple, p.contacts.tolist())) == want
    assert np.array_equal(p.positions, np.array([q["position"] for q in d["particles"]]))
    # the squeezed first timestep overlaps
    with pytest.raises(fne.GeometryError, match=r"jammed.dump: line \d+: .*overlap by"):
        fne.Packing.from_lammps(dump, timestep=100, overlapping=True,
                                tolerance=d["contact_tolerance"])


HAND = """ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS ff ff pp
0 4
0 4
-0.5 0.5
ITEM: ATOMS radius x id y
0.5 0.5 1 0.5
0.5 2.0 2 0.5
0.5 3.5 3 0.5
ITEM: TIMESTEP
10
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS ff ff pp
0 2
0 2
-0.5 0.5
ITEM: ATOMS y id radius x
0.5 3 0.5 1.5
1.5 2 0.5 1.0
0.5 1 0.5 0.5
"""


def test_hand_made_dump(tmp_path):
    dump = tmp_path / "hand.dump"
    dump.write_text(HAND)
    # timestep 10 (the last): three disks in a 2 x 2 box, 1 and 3 on the floor touching,
    # 2 above them: |x2 - x1| = (0.5, 1.0), distance 1.118 > 1: it touches only the top wall,
    # a rattler (fewer than d + 1 = 3 contacts)
    p = fne.Packing.from_lammps(dump)
    assert p.import_report["rattlers"] == 1
    assert p.contacts.tolist() == [[0, 2]]
    walls = sorted((w["particle"], w["wall"]) for w in p._dict["walls"])
    assert walls == [(0, "xlo"), (0, "ylo"), (2, "xhi"), (2, "ylo")]
    assert np.allclose(p.positions, [[0.5, 0.5], [1.0, 1.5], [1.5, 0.5]])
    keep = fne.Packing.from_lammps(dump, remove_rattlers=False)
    assert (1, "yhi") in [(w["particle"], w["wall"]) for w in keep._dict["walls"]]
    # timestep 0: nothing touches but the walls
    q = fne.Packing.from_lammps(dump, timestep=0, remove_rattlers=False)
    assert q.contacts.shape == (0, 2)


def test_bad_dump(tmp_path):
    dump = tmp_path / "bad.dump"
    dump.write_text(HAND.replace("0.5 3 0.5 1.5", "0.5 3 0.5 one"))
    with pytest.raises(fne.GeometryError, match=r"bad.dump: line 22: column 'x': 'one' is not a number"):
        fne.Packing.from_lammps(dump)
    dump.write_text(HAND.replace("ATOMS y id radius x", "ATOMS y id size x"))
    with pytest.raises(fne.GeometryError, match=r"line 21: no column 'radius'"):
        fne.Packing.from_lammps(dump)
