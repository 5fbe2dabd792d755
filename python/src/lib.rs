//! The compiled part of the Python module `fne` (`fne._fne`): thin functions over the fne
//! library that take packing JSON, numpy arrays and settings dictionaries (as JSON) and
//! return JSON and numpy arrays; `python/fne/__init__.py` wraps them in classes. Errors are
//! raised as the exception classes of `fne.errors` with fne's own message; chains run with
//! the GIL released, and Ctrl-C is checked between segments of the run.

use fne::geometry::import::{self, Boundary, ImportSettings, ImportTarget, RawParticles};
use fne::geometry::{
    ContactSpec, PackingFile, ParticleSpec, TargetSpec, WallContactSpec, FORMAT_NAME,
    FORMAT_VERSION,
};
use fne::io::outdir::{OutputDir, OutputKind};
use fne::run::trace::{TraceRecorder, TraceSpec};
use fne::run::{RunState, SampleSettings};
use fne::{FneError, ForceNetwork, Packing};
use numpy::ndarray::Array3;
use numpy::{PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// The `fne.errors` class for an fne error, raised with fne's message.
fn py_err(py: Python<'_>, e: FneError) -> PyErr {
    let class = match &e {
        FneError::Geometry { .. } | FneError::Parse { .. } => "GeometryError",
        FneError::Setting { .. } => "SettingError",
        FneError::Infeasible(_) | FneError::Inconsistent(_) | FneError::Unbounded(_) => {
            "InfeasibleError"
        }
        FneError::Io { .. } | FneError::Write { .. } | FneError::Output { .. } => "FileError",
        _ => "FneError",
    };
    let msg = e.to_string();
    match py
        .import("fne.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((msg.clone(),)))
    {
        Ok(v) => PyErr::from_value(v),
        Err(_) => pyo3::exceptions::PyRuntimeError::new_err(msg),
    }
}

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(format!("fne: bad JSON from the Python layer: {e}"))
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string_pretty(v).map_err(json_err)
}

/// Validate packing JSON (`name` is used in messages); the canonical JSON of the file.
#[pyfunction]
fn packing_canonical(py: Python<'_>, text: &str, name: &str) -> PyResult<String> {
    let path = Path::new(name);
    let file: PackingFile = serde_json::from_str(text).map_err(|e| {
        py_err(
            py,
            FneError::geometry(
                path,
                format!("line {}, column {}", e.line(), e.column()),
                e.to_string(),
            ),
        )
    })?;
    Packing::from_file(file.clone(), path).map_err(|e| py_err(py, e))?;
    to_json(&file)
}

/// Packing JSON from arrays (see `fne.Packing.from_arrays`): the packing file and, when the
/// contacts were detected, the import report (JSON).
#[pyfunction]
#[pyo3(signature = (positions, radii, lbox, walls_box, walls_json, contacts, shifts, labels, contact_tolerance, target_kind, target_json, remove_rattlers, overlapping_only, name))]
#[allow(clippy::too_many_arguments)]
fn packing_from_arrays(
    py: Python<'_>,
    positions: PyReadonlyArray2<'_, f64>,
    radii: PyReadonlyArray1<'_, f64>,
    lbox: Option<Vec<f64>>,
    walls_box: bool,
    walls_json: Option<String>,
    contacts: Option<PyReadonlyArray2<'_, i64>>,
    shifts: Option<PyReadonlyArray2<'_, i64>>,
    labels: Option<Vec<Option<String>>>,
    contact_tolerance: Option<f64>,
    target_kind: Option<String>,
    target_json: Option<String>,
    remove_rattlers: bool,
    overlapping_only: bool,
    name: String,
) -> PyResult<(String, Option<String>)> {
    let pos = positions.as_array();
    let r = radii.as_array();
    let (n, d) = (pos.nrows(), pos.ncols());
    if d != 2 && d != 3 {
        return Err(PyValueError::new_err(format!(
            "positions must have shape (N, 2) or (N, 3), got ({n}, {d})"
        )));
    }
    if r.len() != n {
        return Err(PyValueError::new_err(format!(
            "radii has {} entries for {n} positions",
            r.len()
        )));
    }
    if n == 0 {
        return Err(PyValueError::new_err("no particles"));
    }
    if let Some((k, _)) = pos
        .outer_iter()
        .enumerate()
        .find(|(_, x)| x.iter().any(|v| !v.is_finite()))
    {
        return Err(PyValueError::new_err(format!(
            "positions[{k}] is not finite (NaN or inf)"
        )));
    }
    if let Some((k, v)) = r
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        return Err(PyValueError::new_err(format!(
            "radii[{k}] = {v} is not positive and finite"
        )));
    }
    if let Some(l) = &lbox {
        if l.len() != d || l.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(PyValueError::new_err(format!(
                "box must be {d} positive side lengths, got {l:?}"
            )));
        }
    }
    let positions: Vec<Vec<f64>> = pos.outer_iter().map(|x| x.to_vec()).collect();
    let radii: Vec<f64> = r.to_vec();
    let walls: Vec<WallContactSpec> = match &walls_json {
        Some(t) => {
            serde_json::from_str(t).map_err(|e| PyValueError::new_err(format!("walls: {e}")))?
        }
        None => Vec::new(),
    };
    let target: Option<TargetSpec> = match &target_json {
        Some(t) => Some(
            serde_json::from_str(t).map_err(|e| PyValueError::new_err(format!("target: {e}")))?,
        ),
        None => None,
    };
    let kind = match target_kind.as_deref() {
        None | Some("auto") => ImportTarget::Auto,
        Some("pressure") => ImportTarget::Pressure,
        Some("isotropic") => ImportTarget::Isotropic,
        Some("total_force") => ImportTarget::TotalForce,
        Some(o) => {
            return Err(PyValueError::new_err(format!(
                "target '{o}' is not auto, pressure, isotropic, total_force or a dict"
            )))
        }
    };
    let path = PathBuf::from(if name.is_empty() {
        "arrays"
    } else {
        name.as_str()
    });
    let Some(contacts) = contacts else {
        // Detect the contacts as `fne import` does.
        let boundary = match (&lbox, walls_box) {
            (Some(l), true) => Boundary::Box {
                lo: vec![0.0; d],
                hi: l.clone(),
                walls: vec![(true, true); d],
            },
            (Some(l), false) => Boundary::Periodic(l.clone()),
            (None, _) => Boundary::Free,
        };
        let raw = RawParticles {
            dimension: d,
            positions,
            radii,
            boundary,
            lines: Vec::new(),
            box_line: 0,
            source: name.clone(),
        };
        let s = ImportSettings {
            tolerance: contact_tolerance.unwrap_or(import::DEFAULT_IMPORT_TOLERANCE),
            overlapping_only,
            remove_rattlers: remove_rattlers && walls.is_empty(),
            target: kind,
            name: name.clone(),
        };
        let mut im = import::build(&raw, &s, &path).map_err(|e| py_err(py, e))?;
        im.file.walls.extend(walls);
        if let Some(t) = target {
            im.file.target = t;
        }
        Packing::from_file(im.file.clone(), &path).map_err(|e| py_err(py, e))?;
        return Ok((to_json(&im.file)?, Some(to_json(&im.report)?)));
    };
    let c = contacts.as_array();
    if c.ncols() != 2 {
        return Err(PyValueError::new_err(format!(
            "contacts must have shape (M, 2) (pairs i, j), got ({}, {})",
            c.nrows(),
            c.ncols()
        )));
    }
    let sh = shifts.as_ref().map(|s| s.as_array());
    if let Some(s) = &sh {
        if s.nrows() != c.nrows() || s.ncols() != d {
            return Err(PyValueError::new_err(format!(
                "shifts must have shape ({}, {d}), got ({}, {})",
                c.nrows(),
                s.nrows(),
                s.ncols()
            )));
        }
    }
    if let Some(l) = &labels {
        if l.len() != c.nrows() {
            return Err(PyValueError::new_err(format!(
                "labels has {} entries for {} contacts",
                l.len(),
                c.nrows()
            )));
        }
    }
    let mut specs = Vec::with_capacity(c.nrows());
    for (k, row) in c.outer_iter().enumerate() {
        let (i, j) = (row[0], row[1]);
        if i < 0 || j < 0 || i as usize >= n || j as usize >= n {
            return Err(PyValueError::new_err(format!(
                "contacts[{k}] = ({i}, {j}) names a particle outside 0..{n}"
            )));
        }
        specs.push(ContactSpec {
            i: i as usize,
            j: j as usize,
            shift: sh.as_ref().map(|s| s.row(k).to_vec()),
            label: labels.as_ref().and_then(|l| l[k].clone()),
        });
    }
    let nc = specs.len() + walls.len();
    let target = match target {
        Some(t) => t,
        None => match (kind, lbox.is_some()) {
            (ImportTarget::Auto | ImportTarget::Pressure, true) => TargetSpec::Stress {
                pressure: Some(1.0),
                anisotropy: None,
                shear: None,
                angle_deg: None,
                tensor: None,
                volume: None,
            },
            (ImportTarget::Isotropic, true) => TargetSpec::isotropic(1.0),
            _ => TargetSpec::TotalForce {
                total: nc.max(1) as f64,
            },
        },
    };
    let file = PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name,
        dimension: d,
        periodic_box: if walls_box { None } else { lbox },
        contact_tolerance,
        particles: positions
            .into_iter()
            .zip(radii)
            .map(|(position, radius)| ParticleSpec { position, radius })
            .collect(),
        contacts: specs,
        detect_contacts: None,
        walls,
        target,
    };
    Packing::from_file(file.clone(), &path).map_err(|e| py_err(py, e))?;
    Ok((to_json(&file)?, None))
}

/// Read a packing file or a LAMMPS / XYZ / CSV file (`format`: "fne", "lammps", "xyz",
/// "csv"); `options` is a JSON object of the readers' settings. Packing JSON and the import
/// report (JSON, None for fne files).
#[pyfunction]
fn read_packing(
    py: Python<'_>,
    path: &str,
    format: &str,
    options: &str,
) -> PyResult<(String, Option<String>)> {
    let p = Path::new(path);
    if format == "fne" {
        let packing_text = std::fs::read_to_string(p).map_err(|source| {
            py_err(
                py,
                FneError::Io {
                    path: p.to_path_buf(),
                    source,
                },
            )
        })?;
        return Ok((packing_canonical(py, &packing_text, path)?, None));
    }
    let o: serde_json::Value = serde_json::from_str(options).map_err(json_err)?;
    let st = |k: &str| o.get(k).and_then(|v| v.as_str()).map(str::to_string);
    let num = |k: &str| o.get(k).and_then(|v| v.as_f64());
    let lbox: Option<Vec<f64>> = o
        .get("box")
        .and_then(|v| v.as_array())
        .map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
    let raw = match format {
        "lammps" => {
            let s = import::lammps::LammpsSettings {
                radius_column: st("radius_column"),
                diameter_column: st("diameter_column"),
                timestep: o.get("timestep").and_then(|v| v.as_u64()),
                dimension: o
                    .get("dimension")
                    .and_then(|v| v.as_u64())
                    .map(|d| d as usize),
                periodic_box: lbox,
            };
            import::lammps::read(p, &s).map_err(|e| py_err(py, e))?.0
        }
        "xyz" => {
            let s = import::xyz::XyzSettings {
                radius_column: st("radius_column"),
                diameter_column: st("diameter_column"),
                frame: o.get("frame").and_then(|v| v.as_u64()).map(|d| d as usize),
                dimension: o
                    .get("dimension")
                    .and_then(|v| v.as_u64())
                    .map(|d| d as usize),
                periodic_box: lbox,
            };
            import::xyz::read(p, &s).map_err(|e| py_err(py, e))?.0
        }
        "csv" => {
            let s = import::csv::CsvSettings {
                radius_column: st("radius_column"),
                diameter_column: st("diameter_column"),
                periodic_box: lbox,
            };
            import::csv::read(p, &s).map_err(|e| py_err(py, e))?
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "format '{other}' is not fne, lammps, xyz or csv"
            )))
        }
    };
    let s = ImportSettings {
        tolerance: num("tolerance").unwrap_or(import::DEFAULT_IMPORT_TOLERANCE),
        overlapping_only: o
            .get("overlapping")
            .and_then(|v| v.as_bool())
            .unwrap_or(false),
        remove_rattlers: o
            .get("remove_rattlers")
            .and_then(|v| v.as_bool())
            .unwrap_or(true),
        target: match st("target").as_deref() {
            Some("pressure") => ImportTarget::Pressure,
            Some("isotropic") => ImportTarget::Isotropic,
            Some("total_force") => ImportTarget::TotalForce,
            _ => ImportTarget::Auto,
        },
        name: st("name").unwrap_or_default(),
    };
    let im = import::build(&raw, &s, p).map_err(|e| py_err(py, e))?;
    Ok((to_json(&im.file)?, Some(to_json(&im.report)?)))
}

/// Settings from a JSON object of overrides (field names of `SampleSettings`) over the
/// defaults; unknown names are a SettingError.
fn settings_from(py: Python<'_>, overrides: &str) -> PyResult<SampleSettings> {
    let mut v = serde_json::to_value(SampleSettings::sample_defaults()).map_err(json_err)?;
    let o: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(overrides).map_err(json_err)?;
    let obj = v
        .as_object_mut()
        .ok_or_else(|| PyValueError::new_err("settings are not an object"))?;
    for (k, x) in o {
        if !obj.contains_key(&k) && k != "sweep_moves" {
            return Err(py_err(
                py,
                FneError::setting(&k, "unknown setting (see help(fne.sample))"),
            ));
        }
        obj.insert(k, x);
    }
    let s: SampleSettings = serde_json::from_value(v)
        .map_err(|e| py_err(py, FneError::setting("settings", e.to_string())))?;
    s.validate().map_err(|e| py_err(py, e))?;
    Ok(s)
}

fn packing_of(py: Python<'_>, text: &str, name: &str) -> PyResult<Packing> {
    Packing::from_json_str(text, Path::new(name)).map_err(|e| py_err(py, e))
}

/// Sample a packing (see `fne.sample`): summary JSON, classes JSON, the trace (chains x draws
/// x k, or None) and its index JSON.
#[pyfunction]
#[pyo3(signature = (packing_json, name, settings_json, trace=None, out=None))]
#[allow(clippy::type_complexity)]
fn sample<'py>(
    py: Python<'py>,
    packing_json: &str,
    name: &str,
    settings_json: &str,
    trace: Option<String>,
    out: Option<String>,
) -> PyResult<(
    String,
    String,
    Option<Bound<'py, PyArray3<f64>>>,
    Option<String>,
)> {
    let settings = settings_from(py, settings_json)?;
    let spec = trace
        .as_deref()
        .map(TraceSpec::parse)
        .transpose()
        .map_err(|e| py_err(py, e))?;
    let packing = packing_of(py, packing_json, name)?;
    // the output dir is claimed as `fne sample` claims it (refused if it holds a run or
    // result, or if another fne is writing it; locked until the files are written) before
    // anything is computed; on an error the guard removes a directory it created
    let guard = match &out {
        Some(o) => {
            Some(OutputDir::create(Path::new(o), OutputKind::Run).map_err(|e| py_err(py, e))?)
        }
        None => None,
    };
    let setup = py
        .detach(|| {
            ForceNetwork::from_packing(&packing).and_then(|net| fne::prepare(net, &settings))
        })
        .map_err(|e| py_err(py, e))?;
    let recorder = match &spec {
        Some(s) => {
            Some(TraceRecorder::new(&setup, s, 0, settings.chains).map_err(|e| py_err(py, e))?)
        }
        None => None,
    };
    let mut run = RunState::new(&setup, &settings);
    // burn-in by segments (the automatic rule can take many windows), Ctrl-C between them
    while !run.burned_in {
        let segment = run.burn_in_segment();
        py.detach(|| run.burn_in_step(&setup, segment))
            .map_err(|e| py_err(py, e))?;
        py.check_signals()?;
    }
    while !run.is_complete() {
        // segments as the run driver cuts them: about 1 % of the run
        let segment = (run.samples_done().max(settings.samples_per_chain) / 100).max(1);
        py.detach(|| run.advance_traced(&setup, segment, recorder.as_ref()))
            .map_err(|e| py_err(py, e))?;
        py.check_signals()?;
    }
    let results = run.results(&setup).map_err(|e| py_err(py, e))?;
    if let Some(dir) = &guard {
        let d = dir.path();
        fne::run::driver::write_results(&setup, &settings, &run, d, name)
            .map_err(|e| py_err(py, e))?;
        if let Some(r) = &recorder {
            r.write(d).map_err(|e| py_err(py, e))?;
        }
    }
    drop(guard);
    let mut summary = fne::run::report::summary(&setup, &settings, &results, name);
    summary.chain_range = (run.first_chain, run.first_chain + run.chains.len());
    let summary_json = to_json(&summary)?;
    let classes_json = serde_json::to_string(&results.classes).map_err(json_err)?;
    let (arr, index) = match &recorder {
        Some(r) => {
            let (data, shape) = r.to_array();
            let a = Array3::from_shape_vec((shape[0], shape[1], shape[2]), data)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            (
                Some(PyArray3::from_owned_array(py, a)),
                Some(serde_json::to_string(&r.index()).map_err(json_err)?),
            )
        }
        None => (None, None),
    };
    Ok((summary_json, classes_json, arr, index))
}

/// Exact biaxial failure thresholds (see `fne.threshold`): JSON of the thresholds and, with
/// `bisect`, the bisection cross-check.
#[pyfunction]
#[pyo3(signature = (packing_json, name, angle=None, bisect=false, out=None))]
fn threshold(
    py: Python<'_>,
    packing_json: &str,
    name: &str,
    angle: Option<f64>,
    bisect: bool,
    out: Option<String>,
) -> PyResult<String> {
    use fne::studies::threshold as th;
    let packing = packing_of(py, packing_json, name)?;
    let settings = th::ThresholdSettings::default();
    // the output dir is claimed (refused if it holds a result, locked) before any LP
    let guard = match &out {
        Some(o) => Some(
            OutputDir::create(Path::new(o), OutputKind::Threshold).map_err(|e| py_err(py, e))?,
        ),
        None => None,
    };
    let (t, b) = py
        .detach(|| -> fne::Result<_> {
            let t = th::threshold(&packing, angle, &settings)?;
            let b = if bisect {
                Some(th::bisect(&packing, angle, &settings)?)
            } else {
                None
            };
            Ok((t, b))
        })
        .map_err(|e| py_err(py, e))?;
    if let Some(o) = &guard {
        th::write_threshold_outputs(o, Path::new(name), &packing, &t, b.as_ref())
            .map_err(|e| py_err(py, e))?;
    }
    to_json(&serde_json::json!({"threshold": t, "bisection": b}))
}

/// What an option of `fne.scan` / `fne.random_matrices` must be.
#[derive(Clone, Copy)]
enum Opt {
    /// a non-negative integer
    Count,
    /// a finite number
    Number,
    /// True or False
    Flag,
    /// a string
    Name,
    /// a non-empty list of strings
    Names,
}

/// Refuse option names the command does not have and values of the wrong type (as the CLI's
/// argument parser refuses them): a SettingError naming the option and what it must be.
fn check_options(
    py: Python<'_>,
    o: &serde_json::Value,
    command: &str,
    known: &[(&str, Opt)],
) -> PyResult<()> {
    let Some(map) = o.as_object() else {
        return Err(PyValueError::new_err("options are not a dict"));
    };
    for (k, v) in map {
        let Some((_, kind)) = known.iter().find(|(n, _)| n == k) else {
            let names: Vec<&str> = known.iter().map(|(n, _)| *n).collect();
            return Err(py_err(
                py,
                FneError::setting(
                    k,
                    format!(
                        "unknown option of {command} (options: {})",
                        names.join(", ")
                    ),
                ),
            ));
        };
        let (ok, want) = match kind {
            Opt::Count => (v.as_u64().is_some(), "a non-negative integer"),
            Opt::Number => (v.as_f64().is_some_and(f64::is_finite), "a finite number"),
            Opt::Flag => (v.is_boolean(), "True or False"),
            Opt::Name => (v.is_string(), "a name"),
            Opt::Names => (
                v.as_array()
                    .is_some_and(|a| !a.is_empty() && a.iter().all(|x| x.is_string())),
                "a non-empty list of names",
            ),
        };
        if !ok {
            return Err(py_err(
                py,
                FneError::setting(k, format!("must be {want}, got {v}")),
            ));
        }
    }
    Ok(())
}

/// The ensemble versus the anisotropy and ln Omega (see `fne.scan`); writes `out` as `fne
/// scan` does and returns the points and the curve as JSON.
#[pyfunction]
#[pyo3(signature = (packing_json, name, out, options))]
fn scan(
    py: Python<'_>,
    packing_json: &str,
    name: &str,
    out: &str,
    options: &str,
) -> PyResult<String> {
    use fne::studies::scan::{fixed_tau_points, omega_curve, Anisotropy, ScanSettings};
    let o: serde_json::Value = serde_json::from_str(options).map_err(json_err)?;
    {
        use Opt::*;
        let known = [
            ("from", Number),
            ("to", Number),
            ("steps", Count),
            ("windows", Count),
            ("bins_per_window", Count),
            ("max_windows", Count),
            ("shared_fraction", Number),
            ("min_shared", Count),
            ("fixed_windows", Flag),
            ("samples", Count),
            ("chains", Count),
            ("seed", Count),
            ("burn_in", Count),
        ];
        check_options(py, &o, "fne.scan", &known)?;
    }
    let f = |k: &str| o.get(k).and_then(|v| v.as_f64());
    let u = |k: &str, d: u64| o.get(k).and_then(|v| v.as_u64()).unwrap_or(d);
    let packing = packing_of(py, packing_json, name)?;
    let an = Anisotropy::of(&packing).map_err(|e| py_err(py, e))?;
    let (tmin, tmax) = an.range().map_err(|e| py_err(py, e))?;
    let from = f("from").unwrap_or(tmin);
    let to = f("to").unwrap_or(tmax);
    if from.is_nan() || to.is_nan() || from >= to {
        return Err(py_err(
            py,
            FneError::setting("from/to", format!("need from < to, got {from} and {to}")),
        ));
    }
    let sample = SampleSettings {
        samples_per_chain: u("samples", 5000),
        chains: u("chains", 4) as usize,
        seed: u("seed", 1),
        burn_in_sweeps: u("burn_in", 100),
        burn_in_rule: fne::run::BurnInRule::Fixed,
        ..Default::default()
    };
    sample.validate().map_err(|e| py_err(py, e))?;
    let windows = u("windows", 10) as usize;
    // the checks of `fne scan` (src/cli/scan.rs), before the output dir is claimed
    if u("steps", 9) == 0 {
        return Err(py_err(
            py,
            FneError::setting(
                "steps",
                "needs at least 1 fixed-tau ensemble (the scan samples `steps` anisotropies)",
            ),
        ));
    }
    if o.get("max_windows").and_then(|v| v.as_u64()) == Some(0) {
        return Err(py_err(
            py,
            FneError::setting(
                "max_windows",
                "must be at least 1 (leave it out for 4 x windows)",
            ),
        ));
    }
    let settings = ScanSettings {
        from,
        to,
        steps: u("steps", 9) as usize,
        windows,
        bins_per_window: u("bins_per_window", 8) as usize,
        max_windows: o
            .get("max_windows")
            .and_then(|v| v.as_u64())
            .map(|x| x as usize)
            .unwrap_or(fne::studies::scan::DEFAULT_MAX_WINDOWS_FACTOR * windows.max(1)),
        shared_fraction: f("shared_fraction")
            .unwrap_or(fne::studies::scan::DEFAULT_SHARED_FRACTION),
        min_shared: u("min_shared", fne::studies::scan::DEFAULT_MIN_SHARED),
        adaptive: !o
            .get("fixed_windows")
            .and_then(|v| v.as_bool())
            .unwrap_or(false),
        sample,
    };
    settings.validate().map_err(|e| py_err(py, e))?;
    let guard = OutputDir::create(Path::new(out), OutputKind::Scan).map_err(|e| py_err(py, e))?;
    let (points, curve) = py
        .detach(|| -> fne::Result<_> {
            let points = fixed_tau_points(&an, &packing, &settings);
            let curve = if windows > 0 {
                Some(omega_curve(&an, &settings)?)
            } else {
                None
            };
            Ok((points, curve))
        })
        .map_err(|e| py_err(py, e))?;
    fne::studies::scan::write_scan_outputs(
        &guard,
        Path::new(name),
        (tmin, tmax),
        &settings,
        &points,
        curve.as_ref(),
    )
    .map_err(|e| py_err(py, e))?;
    to_json(
        &serde_json::json!({"tau_min": tmin, "tau_max": tmax, "points": points, "omega": curve}),
    )
}

/// The packing against random constraint matrices (see `fne.random_matrices`); writes `out`
/// as `fne random` does and returns the comparisons as JSON.
#[pyfunction]
#[pyo3(signature = (packing_json, name, out, options))]
fn random_matrices(
    py: Python<'_>,
    packing_json: &str,
    name: &str,
    out: &str,
    options: &str,
) -> PyResult<String> {
    use fne::studies::random::{
        self, EntryLaw, RandomKind, RandomSettings, StressRowsMode, Template, XBinning,
    };
    let t0 = std::time::Instant::now();
    let o: serde_json::Value = serde_json::from_str(options).map_err(json_err)?;
    {
        use Opt::*;
        let known = [
            ("kind", Names),
            ("entries", Names),
            ("stress_rows", Name),
            ("realizations", Count),
            ("seed", Count),
            ("samples", Count),
            ("chains", Count),
            ("burn_in", Count),
            ("thin", Count),
            ("x_max", Number),
            ("x_bins", Count),
            ("fine_bins", Count),
        ];
        check_options(py, &o, "fne.random_matrices", &known)?;
    }
    let u = |k: &str, d: u64| o.get(k).and_then(|v| v.as_u64()).unwrap_or(d);
    let enum_list = |k: &str, d: &str| -> serde_json::Value {
        o.get(k)
            .cloned()
            .unwrap_or_else(|| serde_json::json!(d.split(',').collect::<Vec<_>>()))
    };
    let kinds: Vec<RandomKind> =
        serde_json::from_value(enum_list("kind", "directions,sparse,dense,none"))
            .map_err(|e| py_err(py, FneError::setting("kind", e.to_string())))?;
    let laws: Vec<EntryLaw> = serde_json::from_value(enum_list("entries", "uniform"))
        .map_err(|e| py_err(py, FneError::setting("entries", e.to_string())))?;
    let rows: StressRowsMode = serde_json::from_value(
        o.get("stress_rows")
            .cloned()
            .unwrap_or(serde_json::json!("keep")),
    )
    .map_err(|e| py_err(py, FneError::setting("stress_rows", e.to_string())))?;
    let packing = packing_of(py, packing_json, name)?;
    let template = Template::new(packing).map_err(|e| py_err(py, e))?;
    let settings = RandomSettings {
        sample: SampleSettings {
            samples_per_chain: u("samples", 4000),
            chains: u("chains", 2) as usize,
            burn_in_sweeps: u("burn_in", 200),
            burn_in_rule: fne::run::BurnInRule::Fixed,
            thin_sweeps: u("thin", 1),
            ..Default::default()
        },
        realizations: u("realizations", 10) as usize,
        seed: u("seed", 1),
        binning: XBinning {
            x_max: o.get("x_max").and_then(|v| v.as_f64()).unwrap_or(6.0),
            n_bins: u("x_bins", 60) as usize,
        },
        fine_bins: u("fine_bins", 1200) as usize,
        ..Default::default()
    };
    settings.validate().map_err(|e| py_err(py, e))?;
    let dir = OutputDir::create(Path::new(out), OutputKind::Random).map_err(|e| py_err(py, e))?;
    let specs = random::ensembles(&kinds, &laws, rows);
    let study = py
        .detach(|| random::run_study(&template, &specs, &settings, |_| {}))
        .map_err(|e| py_err(py, e))?;
    random::write_random_outputs(
        &dir,
        Path::new(name),
        &template,
        &settings,
        &study,
        t0.elapsed().as_secs_f64(),
    )
    .map_err(|e| py_err(py, e))?;
    to_json(&study.comparisons)
}

/// The compiled core of `fne` (use the `fne` package, not this module).
#[pymodule]
fn _fne(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(packing_canonical, m)?)?;
    m.add_function(wrap_pyfunction!(packing_from_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(read_packing, m)?)?;
    m.add_function(wrap_pyfunction!(sample, m)?)?;
    m.add_function(wrap_pyfunction!(threshold, m)?)?;
    m.add_function(wrap_pyfunction!(scan, m)?)?;
    m.add_function(wrap_pyfunction!(random_matrices, m)?)?;
    m.add("DEFAULT_IMPORT_TOLERANCE", import::DEFAULT_IMPORT_TOLERANCE)?;
    m.add("FNE_VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
