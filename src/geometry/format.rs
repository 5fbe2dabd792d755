//! The packing file as written on disk (`docs/formats.md`): serde mirrors of the JSON, with
//! the format name, version and size limit. Nothing here is checked; [`super::Packing`]
//! validates a file and resolves its contacts.

use serde::{Deserialize, Serialize};

/// The `format` string every packing file carries.
pub const FORMAT_NAME: &str = "fne-packing";
/// The format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Largest number of particles a file may declare (protects against absurd sizes).
pub const MAX_PARTICLES: usize = 10_000_000;
/// Relative contact tolerance of a file without `contact_tolerance`.
pub const DEFAULT_CONTACT_TOLERANCE: f64 = 1e-6;
/// Wall name of a wall contact without `wall`.
pub const DEFAULT_WALL_NAME: &str = "wall";

/// A packing file as written on disk (serde mirror of the JSON). Lengths are in the file's
/// own unit (the generators use the small diameter 1); forces come out in the unit fixed by
/// `target`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingFile {
    /// Must be `"fne-packing"` ([`FORMAT_NAME`]).
    pub format: String,
    /// Must be 1 ([`FORMAT_VERSION`]).
    pub version: u32,
    /// Free text, used in summaries.
    #[serde(default)]
    pub name: String,
    /// Spatial dimension d: 2 (disks) or 3 (spheres).
    pub dimension: usize,
    /// Periodic box side lengths (d of them, origin at 0), if the packing is periodic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub periodic_box: Option<Vec<f64>>,
    /// Relative tolerance of declared contacts, `| |x_j - x_i| - (r_i + r_j) | <= tol (r_i + r_j)`,
    /// in [0, 1); absent means [`DEFAULT_CONTACT_TOLERANCE`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_tolerance: Option<f64>,
    /// The particles; contacts refer to them by 0-based index in this list.
    pub particles: Vec<ParticleSpec>,
    /// Interparticle contacts. Either list them or set `detect_contacts`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactSpec>,
    /// Detect interparticle contacts from positions instead of listing them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detect_contacts: Option<DetectSpec>,
    /// Particle-wall contacts.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallContactSpec>,
    /// What fixes the force scale: a wall load, the total force, or the stress tensor.
    pub target: TargetSpec,
}

/// One particle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Centre position (d coordinates), in the file's length unit.
    pub position: Vec<f64>,
    /// Radius, > 0, in the file's length unit.
    pub radius: f64,
}

/// A declared interparticle contact.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Index of the first particle.
    pub i: usize,
    /// Index of the second particle.
    pub j: usize,
    /// Periodic image of `j`, in box lengths (integer multiples of the box sides added to its
    /// position); absent means the minimum image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift: Option<Vec<i64>>,
    /// Optional force class label (e.g. "typeI").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

/// Contact detection from positions.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DetectSpec {
    /// Relative gap in [0, 1): two particles touch when `|x_j - x_i| <= (1 + tolerance)(r_i + r_j)`.
    pub tolerance: f64,
}

/// A particle-wall contact.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallContactSpec {
    /// Index of the particle.
    pub particle: usize,
    /// Direction in which the wall pushes the particle (d components, normalised on load).
    pub normal: Vec<f64>,
    /// Name of the wall (e.g. "bottom"); wall-load targets refer to it. Absent means
    /// [`DEFAULT_WALL_NAME`].
    #[serde(default = "default_wall_name")]
    pub wall: String,
    /// Optional force class label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

fn default_wall_name() -> String {
    DEFAULT_WALL_NAME.to_string()
}

/// What fixes the force scale (Sec. 6.2.2). Forces come out in the unit this target sets.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TargetSpec {
    /// Boxed scene: the forces on the named wall sum to `total` (one scale row).
    WallLoad {
        /// Name of the loaded wall (a `wall` of the file's wall contacts).
        wall: String,
        /// Sum of the forces on that wall, > 0, in force units.
        total: f64,
    },
    /// The sum of all contact forces is `total` (one scale row).
    TotalForce {
        /// Sum of all contact forces, > 0, in force units.
        total: f64,
    },
    /// Stress tensor sigma = (1/V) sum_c f_c r_c u_c u_c^T, V the box volume (or `volume`).
    /// 2D: `pressure` p = (sxx + syy)/2, `anisotropy` (sxx - syy)/(sxx + syy), `shear` sxy,
    /// in axes rotated by `angle_deg` from the packing's x axis; a component that is absent is
    /// free (no row). 3D: `pressure` = trace/3, or the full `tensor` [xx, yy, zz, xy, xz, yz].
    Stress {
        /// Pressure trace(sigma)/d, > 0 (compressive), in force per length^(d-1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pressure: Option<f64>,
        /// 2D only: (s11 - s22)/(s11 + s22) in the rotated axes, dimensionless.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        anisotropy: Option<f64>,
        /// 2D only: s12 in the rotated axes, in the units of `pressure`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shear: Option<f64>,
        /// 2D only: rotation of the stress axes from the packing's x axis, in degrees
        /// (counter-clockwise); absent means 0.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        angle_deg: Option<f64>,
        /// 3D only: the full tensor [xx, yy, zz, xy, xz, yz] (six rows), trace > 0.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        tensor: Option<Vec<f64>>,
        /// Volume V (area in 2D) in length^d; absent means the periodic box volume.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        volume: Option<f64>,
    },
}

impl TargetSpec {
    /// Isotropic stress at pressure `pressure` (no anisotropy, no shear; the box volume).
    pub fn isotropic(pressure: f64) -> TargetSpec {
        TargetSpec::Stress {
            pressure: Some(pressure),
            anisotropy: Some(0.0),
            shear: Some(0.0),
            angle_deg: Some(0.0),
            tensor: None,
            volume: None,
        }
    }
}
