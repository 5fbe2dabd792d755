"""fne: the force network ensemble of static granular packings, from Python.

Physics. A static packing of frictionless, infinitely hard disks (2D) or spheres (3D) fixes the
contact directions. The contact forces f >= 0 that balance every particle (A f = 0) and carry
the imposed stress or wall load form a convex polytope; the force network ensemble
(Snoeijer, van Hecke et al.) gives every point of it the same weight. fne samples that
polytope with hit-and-run Markov chains and reports P(f) per force class, with batch-means
error bars and R-hat / ESS diagnostics.

API (numpy in, numpy out): :class:`Packing` (``load``, ``from_arrays``, ``from_lammps``,
``from_xyz``, ``from_csv``), :func:`sample` (returns a :class:`Result` with ``.classes``,
``.histogram(cls)``, ``.summary``, ``.trace()`` and ``.to_arviz()``), :func:`threshold`,
:func:`scan` and :func:`random_matrices` (the ``fne threshold``, ``fne scan`` and ``fne
random`` commands). Errors are the classes of :mod:`fne.errors`. See docs/python.md.
"""

import json
import os
import tempfile

import numpy as np

from . import errors
from .errors import FneError, FileError, GeometryError, InfeasibleError, SettingError
from . import _fne

__all__ = [
    "Packing",
    "Result",
    "ClassSummary",
    "sample",
    "threshold",
    "scan",
    "random_matrices",
    "FneError",
    "GeometryError",
    "SettingError",
    "InfeasibleError",
    "FileError",
    "DEFAULT_IMPORT_TOLERANCE",
]

__version__ = _fne.FNE_VERSION
DEFAULT_IMPORT_TOLERANCE = _fne.DEFAULT_IMPORT_TOLERANCE


def _float_array(x, name, ndim):
    try:
        a = np.array(x, dtype=np.float64, order="C")
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: not an array of numbers ({e})") from None
    if a.ndim != ndim:
        want = "(N, d)" if ndim == 2 else "(N,)"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a))[0][0])
        raise ValueError(f"{name}[{k}] is not finite (NaN or inf)")
    return a


class Packing:
    """A validated packing: particles, contacts and the target that fixes the force scale.

    Physics: each contact carries one unknown force magnitude f >= 0 along the line of centres
    (or the wall normal); the particles' force balance and the target (a wall load, the total
    force, or the stress tensor sigma = (1/V) sum_c f_c r_c u_c u_c^T of a periodic box) are
    the linear constraints whose repulsive solutions form the ensemble.

    Make one with :meth:`load` (fne's JSON format, docs/formats.md), :meth:`from_arrays`, or
    :meth:`from_lammps` / :meth:`from_xyz` / :meth:`from_csv` (contacts detected within a
    relative tolerance, rattlers removed). ``to_json()`` is the canonical packing file.
    """

    def __init__(self, text, name, report=None):
        self._json = text
        self._dict = json.loads(text)
        self.name = name
        #: counts of an import (contacts, rattlers, z, largest overlap), or None
        self.import_report = json.loads(report) if report else None

    @classmethod
    def load(cls, path):
        """Load and validate a packing file (fne's JSON format)."""
        path = os.fspath(path)
        text, _ = _fne.read_packing(path, "fne", "{}")
        return cls(text, path)

    @classmethod
    def from_arrays(
        cls,
        positions,
        radii,
        box=None,
        walls=None,
        contacts=None,
        shifts=None,
        labels=None,
        contact_tolerance=None,
        target=None,
        remove_rattlers=True,
        overlapping_only=False,
        name="",
    ):
        """A packing from numpy arrays.

        positions: (N, d) centres, d = 2 or 3; radii: (N,) > 0; box: d periodic side lengths
        (origin 0), or None. walls: None, ``"box"`` (the box bounds are fixed walls instead of
        periodic), or a list of wall contacts ``{"particle": k, "normal": [...], "wall":
        "bottom"}`` (fne's format). contacts: (M, 2) particle pairs (i, j) with optional
        ``shifts`` (M, d) periodic images and ``labels`` (M strings or None); when None, the
        contacts are detected: pairs with ||x_j - x_i| - (r_i + r_j)| <= t (r_i + r_j), t =
        contact_tolerance (default DEFAULT_IMPORT_TOLERANCE; an overlap beyond t is an error),
        rattlers (fewer than d + 1 contacts) removed when ``remove_rattlers`` (not with an
        explicit list of walls). target: None / "auto" (pressure 1 in a periodic box, else the
        sum of forces = the number of contacts), "pressure", "isotropic", "total_force", or a
        dict in fne's target format. Bad arrays raise ValueError.
        """
        pos = _float_array(positions, "positions", 2)
        rad = _float_array(radii, "radii", 1)
        if pos.shape[1] not in (2, 3):
            raise ValueError(f"positions must have shape (N, 2) or (N, 3), got {pos.shape}")
        if rad.shape[0] != pos.shape[0]:
            raise ValueError(f"radii has {rad.shape[0]} entries for {pos.shape[0]} positions")
        if np.any(rad <= 0):
            k = int(np.argwhere(rad <= 0)[0][0])
            raise ValueError(f"radii[{k}] = {rad[k]} is not positive")
        lbox = None if box is None else [float(x) for x in np.asarray(box, dtype=float).ravel()]
        walls_box = isinstance(walls, str) and walls == "box"
        if isinstance(walls, str) and not walls_box:
            raise ValueError(f"walls must be None, 'box' or a list of wall contacts, got {walls!r}")
        if walls_box and lbox is None:
            raise ValueError("walls='box' needs the box")
        walls_json = json.dumps(list(walls)) if (walls is not None and not walls_box) else None
        c = None
        s = None
        if contacts is not None:
            c = np.array(contacts, dtype=np.int64, order="C")
            if c.ndim != 2 or c.shape[1] != 2:
                raise ValueError(f"contacts must have shape (M, 2), got {c.shape}")
            if shifts is not None:
                s = np.array(shifts, dtype=np.int64, order="C")
        kind, tjson = None, None
        if isinstance(target, dict):
            tjson = json.dumps(target)
        elif target is not None:
            kind = str(target)
        text, report = _fne.packing_from_arrays(
            pos, rad, lbox, walls_box, walls_json, c, s,
            None if labels is None else [None if x is None else str(x) for x in labels],
            None if contact_tolerance is None else float(contact_tolerance),
            kind, tjson, bool(remove_rattlers), bool(overlapping_only), str(name),
        )
        return cls(text, name or "arrays", report)

    @classmethod
    def _read(cls, path, fmt, options):
        path = os.fspath(path)
        opts = {k: v for k, v in options.items() if v is not None}
        if "box" in opts:
            opts["box"] = [float(x) for x in opts["box"]]
        text, report = _fne.read_packing(path, fmt, json.dumps(opts))
        return cls(text, path, report)

    @classmethod
    def from_lammps(cls, path, radius_column=None, diameter_column=None, timestep=None,
                    dimension=None, box=None, tolerance=None, overlapping=False,
                    remove_rattlers=True, target=None, name=None):
        """Read a LAMMPS text dump (as ``fne import lammps``): ``ITEM:`` headers, several
        timesteps (default the last), any column order, x/xs/xu coordinates, a radius or
        diameter column, box flags pp (periodic) and f/m (walls)."""
        return cls._read(path, "lammps", dict(
            radius_column=radius_column, diameter_column=diameter_column, timestep=timestep,
            dimension=dimension, box=box, tolerance=tolerance, overlapping=overlapping,
            remove_rattlers=remove_rattlers, target=target, name=name))

    @classmethod
    def from_xyz(cls, path, radius_column=None, diameter_column=None, frame=None,
                 dimension=None, box=None, tolerance=None, overlapping=False,
                 remove_rattlers=True, target=None, name=None):
        """Read an XYZ file (plain ``species x y z radius`` or extended XYZ with Properties=
        and Lattice=), as ``fne import xyz``."""
        return cls._read(path, "xyz", dict(
            radius_column=radius_column, diameter_column=diameter_column, frame=frame,
            dimension=dimension, box=box, tolerance=tolerance, overlapping=overlapping,
            remove_rattlers=remove_rattlers, target=target, name=name))

    @classmethod
    def from_csv(cls, path, radius_column=None, diameter_column=None, box=None,
                 tolerance=None, overlapping=False, remove_rattlers=True, target=None,
                 name=None):
        """Read a CSV particle list with a header row (x, y[, z], radius or diameter), as
        ``fne import csv``."""
        return cls._read(path, "csv", dict(
            radius_column=radius_column, diameter_column=diameter_column, box=box,
            tolerance=tolerance, overlapping=overlapping, remove_rattlers=remove_rattlers,
            target=target, name=name))

    def to_json(self):
        """The packing file (fne's JSON format, canonical field order)."""
        return self._json

    def save(self, path):
        """Write the packing file."""
        with open(path, "w") as f:
            f.write(self._json)

    @property
    def dimension(self):
        """Spatial dimension d (2 or 3)."""
        return self._dict["dimension"]

    @property
    def positions(self):
        """(N, d) particle centres."""
        return np.array([p["position"] for p in self._dict["particles"]], dtype=float)

    @property
    def radii(self):
        """(N,) particle radii."""
        return np.array([p["radius"] for p in self._dict["particles"]], dtype=float)

    @property
    def box(self):
        """Periodic box side lengths, or None."""
        b = self._dict.get("periodic_box")
        return None if b is None else np.array(b, dtype=float)

    @property
    def contacts(self):
        """(M, 2) interparticle contacts (i, j); forces 0..M-1, then the wall contacts."""
        c = self._dict.get("contacts", [])
        return np.array([[x["i"], x["j"]] for x in c], dtype=np.int64).reshape(-1, 2)

    @property
    def target(self):
        """The target dict (fne's format)."""
        return dict(self._dict["target"])

    def with_target(self, target):
        """The same packing with another target (a dict in fne's target format)."""
        d = dict(self._dict)
        d["target"] = target
        return Packing(_fne.packing_canonical(json.dumps(d), self.name), self.name)

    def __repr__(self):
        d = self._dict
        return (f"Packing({self.name!r}: {len(d['particles'])} particles, "
                f"{len(d.get('contacts', []))} contacts, {len(d.get('walls', []))} wall contacts, "
                f"{d['dimension']}D)")


class ClassSummary:
    """Results of one force class: name, forces, mean, se (batch means), variance, second
    moment, rhat and ess (bulk ESS of the class-mean series), and the diagnostics of the
    second moment (rhat_m2, ess_m2)."""

    def __init__(self, c):
        self.name = c["name"]
        self.n_forces = c["n_forces"]
        self.mean = c["mean"]
        self.se = c["mean_se"]
        self.variance = c["variance"]
        self.second_moment = c["second_moment"]
        md, sd = c["mean_diag"], c["second_moment_diag"]
        self.rhat = md.get("rhat")
        self.ess = md.get("ess_bulk")
        self.rhat_m2 = sd.get("rhat")
        self.ess_m2 = sd.get("ess_bulk")
        self.diagnostics = {"mean": md, "second_moment": sd}

    def __repr__(self):
        return (f"ClassSummary({self.name!r}: mean {self.mean:.6g} +- {self.se:.2g}, "
                f"var {self.variance:.6g}, R-hat {self.rhat}, ESS {self.ess})")


class Result:
    """The result of :func:`sample`.

    Physics: P(f) is the density of one contact force of the class over the ensemble (all
    forces of the class pooled); x = f/<f> rescales by the class mean. Standard errors come
    from batch means over the chains; R-hat and ESS are the rank-normalised split
    diagnostics (Vehtari et al. 2021) of the per-draw class moments.
    """

    def __init__(self, summary_json, classes_json, trace, trace_index):
        #: summary.json of the run, as a dict
        self.summary = json.loads(summary_json)
        self._classes = json.loads(classes_json)
        #: the classes (``all`` first) as ClassSummary objects
        self.classes = [ClassSummary(c) for c in self._classes]
        self._trace = trace
        self.trace_index = None if trace_index is None else json.loads(trace_index)

    def class_names(self):
        """Names of the force classes, ``all`` first."""
        return [c.name for c in self.classes]

    def __getitem__(self, name):
        for c in self.classes:
            if c.name == name:
                return c
        raise KeyError(f"no force class {name!r} (classes: {self.class_names()})")

    def histogram(self, cls="all", scaled=False):
        """P(f) of a class as arrays: (edges, density, se). ``scaled``: P(x), x = f/<f>
        (edges / <f>, density x <f>)."""
        for c in self._classes:
            if c["name"] == cls:
                bins = c["bins"]
                edges = np.array([b["lo"] for b in bins] + [bins[-1]["hi"]], dtype=float)
                dens = np.array([b["density"] for b in bins], dtype=float)
                se = np.array([b["density_se"] if b["density_se"] is not None else np.nan
                               for b in bins], dtype=float)
                if scaled:
                    m = c["mean"]
                    return edges / m, dens * m, se * m
                return edges, dens, se
        raise KeyError(f"no force class {cls!r} (classes: {self.class_names()})")

    def trace(self, columns=None):
        """The trace (chains x draws x k, float64) recorded with ``sample(..., trace=SPEC)``;
        ``columns`` (names such as ``"mean[all]"``, ``"f[3]"``) selects some of its k columns.
        ``trace_index["columns"]`` names them."""
        if self._trace is None:
            raise FneError("no trace: call fne.sample(..., trace='all' | COUNT | [indices])")
        if columns is None:
            return self._trace
        names = self.trace_index["columns"]
        idx = [names.index(c) for c in columns]
        return self._trace[:, :, idx]

    def to_arviz(self):
        """The trace as an ``arviz.InferenceData`` (posterior group; one variable per column,
        named as in ``trace_index["columns"]`` with brackets replaced: ``mean_all``, ``f_3``)."""
        try:
            import arviz as az
        except ImportError as e:
            raise ImportError("to_arviz() needs ArviZ: pip install arviz") from e
        t = self.trace()
        names = [n.replace("[", "_").replace("]", "") for n in self.trace_index["columns"]]
        return az.from_dict(posterior={n: t[:, :, k] for k, n in enumerate(names)})


def _settings(kw):
    names = {"samples": "samples_per_chain", "thin": "thin_sweeps",
             "bins": "n_bins", "batches": "n_batches", "max_samples": "max_samples_per_chain",
             "fmax": "histogram_upper"}
    kw = dict(kw)
    burn_in = kw.pop("burn_in", None)
    max_burn_in = kw.pop("max_burn_in", None)
    out = {names.get(k, k): v for k, v in kw.items() if v is not None}
    # burn_in: a number of sweeps (fixed) or "auto" (the default: doubling windows until the
    # stationarity checks pass, at most max_burn_in sweeps), as --burn-in of `fne sample`
    if burn_in is not None and burn_in != "auto":
        if max_burn_in is not None:
            raise SettingError("invalid setting 'max_burn_in': it is the cap of the automatic "
                               "burn-in: give burn_in='auto' (or no burn_in), not a number")
        if isinstance(burn_in, bool) or not isinstance(burn_in, (int, np.integer)):
            raise SettingError(f"invalid setting 'burn_in': must be 'auto' or a number of "
                               f"sweeps, got {burn_in!r}")
        out["burn_in_sweeps"] = int(burn_in)
        out["burn_in_rule"] = "fixed"
    elif max_burn_in is not None:
        out["burn_in_rule"] = {"auto": {"max_sweeps": int(max_burn_in)}}
    return json.dumps(out)


def sample(packing, samples=None, chains=None, seed=None, trace=None, out=None, **settings):
    """Sample the force network ensemble of ``packing`` (as ``fne sample``).

    Physics: hit-and-run chains on the polytope {f >= 0, A f = b}: from the current point,
    a random direction in the solution space, the chord of the polytope along it, a uniform
    point on the chord. The stationary law is uniform on the polytope, i.e. the ensemble.

    samples (per chain, default 10000), chains (4), seed (1) and the settings of ``fne sample``
    by their flag names with underscores: burn_in ("auto" or a number of sweeps), max_burn_in,
    thin, bins, batches, moves ("isotropic" or
    "coordinate"), basis ("auto", "dense", "local", "projected", "mixed"), reflect ("auto", the default as for `fne sample`, or a probability), rounding ("auto", the
    default as for `fne sample`, "off", "on"), target_ess, max_samples, sweep_moves, coarse_levels, row_moves ("auto", the default, "on", "off"), fmax. trace: "all",
    a count of forces chosen evenly, or a list of force indices: records every draw of those
    forces and of the class moments (:meth:`Result.trace`). out: also write the run's files
    (histograms.csv, summary.json, last-sample.csv, trace.npy) into this directory, which is
    claimed as ``fne sample --out`` claims it before anything is computed: it must be new,
    empty or hold no file fne writes, and no other fne (process or call) may be writing it
    (:class:`FileError` with fne's message otherwise); it is locked until the files are
    written, and a refused or failed call leaves no directory it created.

    The GIL is released while the chains run; Ctrl-C stops the run (KeyboardInterrupt)
    between segments (~1 % of the run each).
    """
    if not isinstance(packing, Packing):
        packing = Packing.load(packing)
    kw = dict(settings, samples=samples, chains=chains, seed=seed)
    for k, v in kw.items():
        if isinstance(v, np.generic):  # numpy scalars as Python numbers
            kw[k] = v = v.item()
        if isinstance(v, float) and not np.isfinite(v):
            raise SettingError(f"invalid setting '{k}': must be a finite number, got {v}")
    if trace is not None and not isinstance(trace, str):
        if isinstance(trace, (int, np.integer)):
            trace = str(int(trace))
        else:
            trace = ",".join(str(int(i)) for i in trace) + ","
    s, c, t, idx = _fne.sample(packing.to_json(), packing.name, _settings(kw),
                               trace, None if out is None else os.fspath(out))
    return Result(s, c, t, idx)


def threshold(packing, angle=None, bisect=False, out=None):
    """Exact biaxial failure thresholds tau_min, tau_max of a 2D packing at fixed pressure
    (two LPs; as ``fne threshold``). Physics: the anisotropy tau = (s1 - s2)/(s1 + s2) of the
    imposed stress can only be carried by repulsive forces in [tau_min, tau_max]; at the
    ends the ensemble shrinks to a face of the polytope. Returns a dict (``threshold``: the
    thresholds, the extremal networks' statistics; ``bisection`` with ``bisect``)."""
    if not isinstance(packing, Packing):
        packing = Packing.load(packing)
    return json.loads(_fne.threshold(packing.to_json(), packing.name,
                                     None if angle is None else float(angle), bool(bisect),
                                     None if out is None else os.fspath(out)))


def _options(options, lists=()):
    """The options of scan / random_matrices as JSON: None values dropped, numpy scalars as
    Python numbers, the names in ``lists`` given as "a,b" or a single name split into lists."""
    opts = {}
    for k, v in options.items():
        if v is None:
            continue
        if isinstance(v, np.generic):
            v = v.item()
        if isinstance(v, float) and not np.isfinite(v):
            raise SettingError(f"invalid setting '{k}': must be a finite number, got {v}")
        if k in lists and isinstance(v, str):
            v = [x.strip() for x in v.split(",")]
        elif k in lists and not isinstance(v, (list, tuple)):
            raise SettingError(f"invalid setting '{k}': must be a name, 'a,b' or a list of "
                               f"names, got {v!r}")
        opts[k] = v
    return json.dumps(opts)


def scan(packing, out=None, **options):
    """The ensemble versus the anisotropy at fixed pressure, and ln Omega(tau) by umbrella
    windows (as ``fne scan``; options by flag name: from_, to, steps, windows, bins_per_window,
    max_windows, shared_fraction, min_shared, fixed_windows, samples, chains, seed, burn_in;
    an unknown name or a value of the wrong type is a :class:`SettingError`).
    Physics: Omega(tau) is the volume of the polytope at anisotropy tau; its logarithm is the
    ensemble's entropy, whose slope is the conjugate "angoricity". Writes the outputs of
    ``fne scan`` into ``out`` (a temporary directory if None) and returns them as a dict."""
    if not isinstance(packing, Packing):
        packing = Packing.load(packing)
    if "from_" in options:
        options["from"] = options.pop("from_")
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory()
        out = tmp.name
    try:
        return json.loads(_fne.scan(packing.to_json(), packing.name, os.fspath(out),
                                    _options(options)))
    finally:
        if tmp is not None:
            tmp.cleanup()


def random_matrices(packing, out=None, **options):
    """The packing's P(f/<f>) against random constraint matrices of the same shape (Sec. 6.6.2
    of the thesis; as ``fne random``; options by flag name: kind and entries (a list or
    "a,b"), stress_rows, realizations, seed, samples, chains, burn_in, thin, x_max, x_bins,
    fine_bins; an unknown name or a value of the wrong type is a :class:`SettingError`). Physics: if P(f) depended only on the counting of equations and unknowns,
    random matrices would reproduce it. Returns the comparisons (KS, L1, shape of P(x))."""
    if not isinstance(packing, Packing):
        packing = Packing.load(packing)
    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory()
        out = tmp.name
    try:
        return json.loads(_fne.random_matrices(packing.to_json(), packing.name, os.fspath(out),
                                               _options(options, lists=("kind", "entries"))))
    finally:
        if tmp is not None:
            tmp.cleanup()
