//! Packing geometry: the documented JSON file format (`docs/formats.md`; [`PackingFile`], in
//! `format.rs`), its validation (`validate.rs`: every problem names the file and the field),
//! and the resolved [`Packing`] with unit contact directions and branch lengths
//! (`contacts.rs`: declared or detected pairs, periodic images, walls); generators of
//! packings in [`generate`].
//!
//! Conventions (hold for every resolved packing):
//! - an interparticle contact `(i, j)` has unit direction `u` pointing from particle `i` to
//!   particle `j` (through the periodic image `shift` if given); a repulsive force `f >= 0`
//!   acts as `+f u` on `j` and `-f u` on `i`;
//! - a wall contact has unit `normal`, the direction in which the wall pushes the particle;
//! - branch length `r` of an interparticle contact is the centre-to-centre distance, of a wall
//!   contact the particle radius (centre to contact point). Lengths are in the file's units.
#![warn(missing_docs)]

mod contacts;
mod format;
pub mod generate;
pub mod import;
mod validate;

pub use contacts::{detect_contacts, min_image_shift, Contact, ContactKind, MIN_LENGTH};
pub use format::{
    ContactSpec, DetectSpec, PackingFile, ParticleSpec, TargetSpec, WallContactSpec,
    DEFAULT_CONTACT_TOLERANCE, DEFAULT_WALL_NAME, FORMAT_NAME, FORMAT_VERSION, MAX_PARTICLES,
};
pub use validate::RESERVED_LABEL_PREFIX;

use crate::error::{FneError, Result};
use contacts::Particles;
use std::path::Path;
use validate::FileErrors;

/// A validated packing: particles, resolved contacts and the force-scale target. Lengths are
/// in the file's length unit.
#[derive(Debug, Clone)]
pub struct Packing {
    /// Free text from the file, used in summaries.
    pub name: String,
    /// Spatial dimension d: 2 or 3.
    pub dimension: usize,
    /// Particle centres, d coordinates each.
    pub positions: Vec<Vec<f64>>,
    /// Particle radii, > 0.
    pub radii: Vec<f64>,
    /// Periodic box side lengths (d of them), if periodic.
    pub periodic_box: Option<Vec<f64>>,
    /// The contacts: the interparticle ones first (file or detection order), then the walls.
    /// Contact `k` is force `k`.
    pub contacts: Vec<Contact>,
    /// What fixes the force scale.
    pub target: TargetSpec,
}

impl Packing {
    /// Number of particles N.
    pub fn n_particles(&self) -> usize {
        self.radii.len()
    }

    /// Volume (area in 2D) of the periodic box, if any, in length^d.
    pub fn box_volume(&self) -> Option<f64> {
        self.periodic_box.as_ref().map(|l| l.iter().product())
    }

    /// Load and validate a packing file.
    pub fn load(path: &Path) -> Result<Packing> {
        let text = std::fs::read_to_string(path).map_err(|source| FneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text, path)
    }

    /// Parse and validate packing JSON; `path` is used only in error messages.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Packing> {
        let file: PackingFile = serde_json::from_str(text).map_err(|e| {
            let place = if e.line() > 0 {
                format!("line {}, column {}", e.line(), e.column())
            } else {
                "file".to_string()
            };
            // serde_json appends " at line L column C"; we already name the place.
            let msg = e.to_string();
            let problem = match msg.rfind(" at line ") {
                Some(k) => msg[..k].to_string(),
                None => msg,
            };
            FneError::geometry(path, place, problem)
        })?;
        Self::from_file(file, path)
    }

    /// Validate an in-memory packing file and resolve its contacts; `path` is used only in
    /// error messages. Checks in order: header, contact tolerance, periodic box, particles,
    /// interparticle contacts, wall contacts, at least one contact, target; the first problem
    /// is the error.
    pub fn from_file(file: PackingFile, path: &Path) -> Result<Packing> {
        let err = FileErrors::new(path);
        validate::header(&file, err)?;
        validate::labels(&file, err)?;
        let tolerance = validate::contact_tolerance(&file, err)?;
        let lbox = validate::periodic_box(&file, err)?;
        let (positions, radii) = validate::particles(&file, err)?;
        let parts = Particles {
            d: file.dimension,
            positions: &positions,
            radii: &radii,
            lbox: lbox.as_deref(),
        };
        let mut contacts = contacts::interparticle(&file, &parts, tolerance, err)?;
        contacts.extend(contacts::walls(&file.walls, &parts, err)?);
        if contacts.is_empty() {
            return Err(err.at("contacts", "the packing has no contacts"));
        }
        let walls_in_use: Vec<&str> = file.walls.iter().map(|w| w.wall.as_str()).collect();
        validate::target(
            &file.target,
            file.dimension,
            lbox.is_some(),
            &walls_in_use,
            err,
        )?;
        Ok(Packing {
            name: file.name,
            dimension: file.dimension,
            positions,
            radii,
            periodic_box: lbox,
            contacts,
            target: file.target,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_disks(extra: &str) -> String {
        format!(
            r#"{{"format":"fne-packing","version":1,"dimension":2,
            "particles":[{{"position":[0,0],"radius":0.5}},{{"position":[1,0],"radius":0.5}}],
            {extra}
            "target":{{"type":"total_force","total":1.0}}}}"#
        )
    }

    #[test]
    fn unknown_particle_in_contact_names_the_field() {
        let e = Packing::from_json_str(
            &two_disks(r#""contacts":[{"i":0,"j":5}],"#),
            Path::new("x.json"),
        )
        .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("x.json") && m.contains("contacts[0].j") && m.contains("does not exist"),
            "{m}"
        );
    }

    #[test]
    fn missing_field_names_line() {
        let text = r#"{"format":"fne-packing","version":1,"dimension":2,
"particles":[{"position":[0,0]}],"target":{"type":"total_force","total":1}}"#;
        let m = Packing::from_json_str(text, Path::new("y.json"))
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 2") && m.contains("radius"), "{m}");
    }

    #[test]
    fn duplicate_contact_is_rejected_in_either_order() {
        let e = Packing::from_json_str(
            &two_disks(r#""contacts":[{"i":0,"j":1},{"i":1,"j":0}],"#),
            Path::new("z"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("contacts[1]: duplicate"), "{e}");
    }

    #[test]
    fn contact_between_distant_particles_is_rejected() {
        let text = two_disks(r#""contacts":[{"i":0,"j":1}],"#).replace("[1,0]", "[1.5,0]");
        let e = Packing::from_json_str(&text, Path::new("z")).unwrap_err();
        assert!(e.to_string().contains("do not touch"), "{e}");
    }

    #[test]
    fn detected_contacts_match_declared_ones() {
        let p = Packing::from_json_str(
            &two_disks(r#""detect_contacts":{"tolerance":1e-9},"#),
            Path::new("z"),
        )
        .unwrap();
        assert_eq!(p.contacts.len(), 1);
        assert!((p.contacts[0].direction[0] - 1.0).abs() < 1e-15);
    }
}
