//! Chain traces for outside diagnostics (`fne sample --trace SPEC`, the Python module's
//! `.trace()` and `to_arviz()`): the per-draw values of chosen forces and of each class's
//! moments — the class mean `(1/k) Σ_{i in class} f_i` and second moment `(1/k) Σ f_i²` of
//! one draw, exactly the series fne's own R-hat and ESS are computed on — for every chain.
//!
//! A [`TraceRecorder`] is handed to [`crate::run::RunState::advance_traced`]; it costs nothing
//! when absent. Written as `trace.npy` (float64, C order, shape chains x draws x k, NumPy
//! format 1.0) and `trace.json` (the column names and what they are).

use crate::error::{FneError, Result};
use crate::io::write_atomic;
use crate::run::Setup;
use std::path::Path;
use std::sync::{Mutex, MutexGuard};

/// Which forces a trace records (the class moments are always recorded).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TraceSpec {
    /// Every force.
    All,
    /// This many forces, evenly spaced in force index (`round(j (n - 1) / (count - 1))`).
    Count(usize),
    /// These force indices (0-based), in this order.
    List(Vec<usize>),
}

impl TraceSpec {
    /// Parse `all`, a count (`8`) or a comma-separated list of indices (`0,5,17`; a single
    /// index is written with a trailing comma, `5,`).
    pub fn parse(text: &str) -> Result<TraceSpec> {
        let t = text.trim();
        let bad = || {
            FneError::setting(
                "trace",
                format!("'{text}' is not 'all', a count (e.g. 8) or a list of force indices (e.g. 0,5,17)"),
            )
        };
        if t == "all" {
            return Ok(TraceSpec::All);
        }
        if t.contains(',') {
            let v: std::result::Result<Vec<usize>, _> = t
                .split(',')
                .filter(|s| !s.trim().is_empty())
                .map(|s| s.trim().parse::<usize>())
                .collect();
            return v.map(TraceSpec::List).map_err(|_| bad());
        }
        t.parse::<usize>().map(TraceSpec::Count).map_err(|_| bad())
    }

    /// The force indices of a network of `n` forces; an index out of range is an error.
    pub fn forces(&self, n: usize) -> Result<Vec<usize>> {
        match self {
            TraceSpec::All => Ok((0..n).collect()),
            TraceSpec::Count(0) => Ok(Vec::new()),
            TraceSpec::Count(c) if *c >= n => Ok((0..n).collect()),
            TraceSpec::Count(1) => Ok(vec![0]),
            TraceSpec::Count(c) => Ok((0..*c)
                .map(|j| ((j * (n - 1)) as f64 / (*c - 1) as f64).round() as usize)
                .collect()),
            TraceSpec::List(v) => {
                if let Some(&i) = v.iter().find(|&&i| i >= n) {
                    return Err(FneError::setting(
                        "trace",
                        format!(
                            "force {i} does not exist (the network has {n} forces, 0..{})",
                            n.saturating_sub(1)
                        ),
                    ));
                }
                Ok(v.clone())
            }
        }
    }
}

/// Per-draw values of chosen forces and of the class moments, per chain.
#[derive(Debug)]
pub struct TraceRecorder {
    /// Recorded force indices.
    pub forces: Vec<usize>,
    /// Names of the force classes (`all` first), as in the results.
    pub class_names: Vec<String>,
    /// Members of each class.
    members: Vec<Vec<usize>>,
    /// Global index of the first chain.
    pub first_chain: usize,
    /// One row-major buffer per chain: draws x k values.
    chains: Vec<Mutex<Vec<f64>>>,
}

impl TraceRecorder {
    /// A recorder for `chains` chains (global indices from `first_chain`) of `setup`.
    pub fn new(
        setup: &Setup,
        spec: &TraceSpec,
        first_chain: usize,
        chains: usize,
    ) -> Result<TraceRecorder> {
        Ok(TraceRecorder {
            forces: spec.forces(setup.network.n_forces())?,
            class_names: setup.classes.names.clone(),
            members: setup.classes.members.clone(),
            first_chain,
            chains: (0..chains).map(|_| Mutex::new(Vec::new())).collect(),
        })
    }

    /// Values per draw: the forces, then mean and second moment of each class.
    pub fn k(&self) -> usize {
        self.forces.len() + 2 * self.members.len()
    }

    /// Names of the k columns: `f[12]`, ..., `mean[all]`, `m2[all]`, `mean[wall]`, ...
    pub fn columns(&self) -> Vec<String> {
        let mut v: Vec<String> = self.forces.iter().map(|i| format!("f[{i}]")).collect();
        for n in &self.class_names {
            v.push(format!("mean[{n}]"));
            v.push(format!("m2[{n}]"));
        }
        v
    }

    /// The buffer of local chain `c` (locked for the calling thread; each chain has its own).
    pub(crate) fn chain(&self, c: usize) -> Option<MutexGuard<'_, Vec<f64>>> {
        self.chains
            .get(c)
            .map(|m| m.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// Append one draw `f` to a chain's buffer.
    pub(crate) fn push(&self, buf: &mut Vec<f64>, f: &[f64]) {
        buf.extend(self.forces.iter().map(|&i| f[i]));
        for m in &self.members {
            let (mut s, mut s2) = (0.0, 0.0);
            for &i in m {
                s += f[i];
                s2 += f[i] * f[i];
            }
            let k = m.len().max(1) as f64;
            buf.push(s / k);
            buf.push(s2 / k);
        }
    }

    /// Draws recorded per chain (the smallest over chains).
    pub fn draws(&self) -> usize {
        let k = self.k().max(1);
        (0..self.chains.len())
            .filter_map(|c| self.chain(c).map(|b| b.len() / k))
            .min()
            .unwrap_or(0)
    }

    /// The trace as one row-major array and its shape (chains, draws, k).
    pub fn to_array(&self) -> (Vec<f64>, [usize; 3]) {
        let (d, k) = (self.draws(), self.k());
        let mut out = Vec::with_capacity(self.chains.len() * d * k);
        for c in 0..self.chains.len() {
            if let Some(b) = self.chain(c) {
                out.extend_from_slice(&b[..d * k]);
            }
        }
        (out, [self.chains.len(), d, k])
    }

    /// The JSON index of a trace file: shape, columns and what they hold.
    pub fn index(&self) -> serde_json::Value {
        let (_, shape) = self.to_array();
        serde_json::json!({
            "format": "fne-trace",
            "version": 1,
            "file": "trace.npy",
            "dtype": "float64",
            "shape": shape,
            "axes": ["chain", "draw", "column"],
            "first_chain": self.first_chain,
            "columns": self.columns(),
            "forces": self.forces,
            "classes": self.class_names,
            "note": "f[i]: force i after each recorded draw (force units of summary.json); mean[c], m2[c]: (1/k) sum and (1/k) sum of squares of the forces of class c in that draw, the series of summary.json's mean_diag and second_moment_diag"
        })
    }

    /// Write `trace.npy` and `trace.json` into `dir`.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let (data, shape) = self.to_array();
        write_atomic(&dir.join("trace.npy"), &npy_f64(&data, &shape))?;
        let index = serde_json::to_vec_pretty(&self.index()).map_err(|e| FneError::Write {
            path: dir.join("trace.json"),
            source: std::io::Error::other(e),
        })?;
        write_atomic(&dir.join("trace.json"), &index)
    }
}

/// `data` (row-major, `shape`) as a NumPy `.npy` file, format version 1.0, little-endian f64.
pub fn npy_f64(data: &[f64], shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|s| s.to_string()).collect();
    let tuple = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {tuple}, }}");
    // magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in data {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_choose_forces() {
        assert_eq!(TraceSpec::parse("all").unwrap(), TraceSpec::All);
        assert_eq!(
            TraceSpec::parse("3").unwrap().forces(9).unwrap(),
            vec![0, 4, 8]
        );
        assert_eq!(
            TraceSpec::parse("5,1").unwrap().forces(9).unwrap(),
            vec![5, 1]
        );
        assert_eq!(TraceSpec::parse("7,").unwrap(), TraceSpec::List(vec![7]));
        assert!(TraceSpec::parse("9,").unwrap().forces(9).is_err());
        assert!(TraceSpec::parse("x").is_err());
    }

    #[test]
    fn npy_header_is_aligned() {
        let b = npy_f64(&[1.0, 2.0], &[1, 1, 2]);
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(b.len(), 10 + hl + 16);
        assert!(std::str::from_utf8(&b[10..10 + hl])
            .unwrap()
            .contains("(1, 1, 2)"));
    }
}
