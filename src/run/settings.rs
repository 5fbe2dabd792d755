//! Settings of a sampling run ([`SampleSettings`]) and of the route choice ([`BasisKind`]):
//! every default in one place, and [`SampleSettings::validate`].
use crate::analysis::observe;
use crate::error::{FneError, Result};
use crate::lp::centre::CentreSettings;
use crate::lp::interior::InteriorSettings;
use crate::nullspace::patches::PatchSettings;
use crate::nullspace::projector::ProjectorSettings;
use crate::nullspace::wheels::LocalSettings;
use crate::nullspace::NullSpaceSettings;
use crate::run::burn_in::BurnInRule;
use crate::run::reflect::{Reflect, DEFAULT_SAMPLE_REFLECT};
use crate::run::Setup;
use crate::sample::rounding::Rounding;
use crate::sample::MoveKind;
use serde::{Deserialize, Serialize};

/// Which null-space route to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// Dense orthonormal basis from an SVD (small scenes).
    Dense,
    /// Sparse wheel basis of a triangulated packing ([`crate::nullspace::wheels`]), 12 non-zeros per
    /// direction; coordinate moves.
    Local,
    /// No stored basis: isotropic directions projected onto null(A) with a sparse Cholesky
    /// factor of A Aᵀ ([`crate::nullspace::projector`]); any packing, O(n + nnz L) per move.
    Projected,
    /// The verified wheels (particles whose spokes and ring are all present) plus a dense
    /// orthonormal complement in null(A) ([`crate::nullspace::mixed`]), built from the dense
    /// basis (SVD up to [`AUTO_DENSE_MAX_FORCES`] forces, else the projector's); coordinate
    /// moves.
    Mixed,
    /// Patch self-stresses (the null space of A on each ball of a few contact hops:
    /// [`crate::nullspace::patches`]) plus a dense orthonormal complement of their span, as
    /// the mixed basis; for disordered (jammed) packings, where no wheel closes; coordinate
    /// moves.
    Patches,
    /// Dense (SVD) up to [`AUTO_DENSE_MAX_FORCES`] forces, else local where the wheels are
    /// verified, else the projector above [`AUTO_PROJECTED_MIN_FORCES`] forces (with the
    /// dense basis built from it where it fits [`AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES`],
    /// and then the mixed basis where the verified wheels are at least
    /// [`AUTO_MIXED_MIN_WHEEL_FRACTION`] of the dimension), else dense (SVD).
    Auto,
}

/// Local route: whether to add the row-difference directions of
/// [`crate::nullspace::rows`] (load moved between parallel straight rows of bonds) to the
/// wheels and coarse hats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum RowMoves {
    /// Never (the library's default, and the serde default: checkpoints without the field
    /// mean this; `fne sample` and `fne.sample` default to [`DEFAULT_SAMPLE_ROW_MOVES`]).
    #[default]
    Off,
    /// On the local route when the packing has parallel rows ([`AUTO_ROW_MOVES_MIN_ANISOTROPY`]:
    /// for anisotropic stress targets).
    Auto,
    /// Always on the local route (an error on the other routes, or without rows).
    On,
}

impl RowMoves {
    /// Whether this is [`RowMoves::Off`] (summaries omit the field then).
    pub fn is_off(&self) -> bool {
        *self == RowMoves::Off
    }
}

/// Default `--row-moves` of `fne sample` and Python's `fne.sample`: auto. Measured
/// (docs/benchmarks.md, "Anisotropic stress on lattices: row moves"): at anisotropy 0.25 and
/// 0.5 on hex 32x32 and 64x64 the ESS per CPU second of the pooled <f^2> goes from 0.003-0.15
/// to 0.43-0.63 of the isotropic value; isotropic targets are unchanged (auto is off there).
pub const DEFAULT_SAMPLE_ROW_MOVES: RowMoves = RowMoves::Auto;

/// `--row-moves auto` adds the rows when the stress target's |anisotropy| (the
/// `anisotropy*pressure` row over the pressure row) is at least this.
pub const AUTO_ROW_MOVES_MIN_ANISOTROPY: f64 = 1e-9;

/// Largest polytope dimension for which moves default to isotropic directions.
pub const ISOTROPIC_MAX_DIMENSION: usize = 16;
/// `BasisKind::Auto` uses the dense basis up to this many forces.
pub const AUTO_DENSE_MAX_FORCES: usize = 500;
/// `BasisKind::Auto` uses the projector, where the local basis does not exist, above this
/// many forces, and stores the dense orthonormal basis built from it where that fits
/// ([`AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES`]): the same dense moves as the SVD's basis,
/// for a fraction of the setup. Measured (docs/benchmarks.md, "Setup that fits the scene"):
/// the projector route's whole setup is faster than the SVD route's at every size tried,
/// 30 to 2141 forces; the SVD route costs 0.2 s at 532 forces, 1.5 s at 1101, 9 s at 2141
/// (O(m n²)), the projector route 0.01, 0.03 and 0.08 s. The SVD is kept below (the
/// [`AUTO_DENSE_MAX_FORCES`] scenes), where it costs at most ~0.15 s and gives its rank
/// diagnostics (the singular-value gap).
pub const AUTO_PROJECTED_MIN_FORCES: usize = AUTO_DENSE_MAX_FORCES;

/// `--basis auto` on the projected route stores a dense orthonormal basis of null(A) built
/// from the projector (D projected Gaussian directions + Cholesky QR, no SVD) when
/// forces x dimension is at most this many entries (16 bytes each, the value and its
/// reciprocal: 2 GB). Coordinate moves along it cost O(n) (0.6 ns per force in cache, ~2.5
/// from memory) instead of O(nnz A + nnz L): at jammed 16384 (34996 x 2797 = 9.8e7 entries)
/// 88 us against 6.6 ms per move, for a setup of ~30-45 s (O(n D²), docs/benchmarks.md)
/// instead of 1 s. The dense route's rounding applies.
pub const AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES: usize = 125_000_000;

/// `BasisKind::Auto`, on the dense basis from the projector (above
/// [`AUTO_PROJECTED_MIN_FORCES`] forces, wheels that do not span), switches to the mixed
/// basis ([`BasisKind::Mixed`]) when the verified wheels number at least this fraction of the
/// dimension. Measured (docs/benchmarks.md, "Mixed basis on diluted lattices"): at 5 %
/// dilution of a 32x32 lattice (527 wheels for D = 869, fraction 0.61) the mixed route does
/// 13x less work (4 seeds: 3.9x less CPU-s, shorter automatic burn-in); on the shipped
/// diluted-16x16 (53 wheels for D = 178, 0.30) it does 6.3x more than the dense basis over 12
/// seeds, and at 10 % of 32x32 (226 for D = 716, 0.32) it was not shown better.
pub const AUTO_MIXED_MIN_WHEEL_FRACTION: f64 = 0.5;
/// `BasisKind::Auto` takes the mixed basis only up to this dimension: its two SVDs (the
/// wheels' coordinates with all left vectors, the span check) are O(D³) and sequential;
/// measured at D = 869 (1.8 s of setup, against 12.5 s for the dense route with its rounding),
/// not above. `--basis mixed` has no limit.
pub const AUTO_MIXED_MAX_DIMENSION: usize = 1024;

/// `BasisKind::Auto`, on the dense basis from the projector of a 2D packing with fewer verified
/// wheels than [`AUTO_PATCHES_MAX_WHEEL_FRACTION`] of the dimension (a jammed packing, not a
/// diluted lattice), takes the patch route ([`BasisKind::Patches`], default
/// [`crate::nullspace::patches::PatchSettings`]) from this many forces on, where it finds
/// patch self-stresses. Measured (docs/patches.md, "Session 11"; 1 chain, 20000 samples,
/// automatic burn-in, 4 seeds each): at jammed 1024 (2141 forces) the dense basis does 3.6x
/// less work (SE² x CPU-s of var(f/⟨f⟩)) and has 1.4x the class-mean ESS per CPU-s; at jammed
/// 2048 (4300 forces) the patch route does 19x less work, 4.7x the ESS per CPU-s; at jammed
/// 4096 (8698 forces) it reaches a class-mean ESS of 7.3 per CPU-s, the dense default of
/// session 8 0.003-0.03.
pub const AUTO_PATCHES_MIN_FORCES: usize = 3000;

/// See [`AUTO_PATCHES_MIN_FORCES`]: jammed 2D packings have (almost) no wheels; bond-diluted
/// lattices at 10 % dilution keep ~0.4 x the dimension. There the patch columns are very
/// redundant (diluted 40x40 at 0.1: 7394 columns for dimension 1119, setup 31 s, 14.5 ms per
/// sweep against the dense basis's 6.6) although they mix far better (⟨f²⟩ ESS 708 against 36
/// in 20000 samples, one seed each); at 64x64 the setup would take minutes, so auto keeps the
/// dense basis for them.
pub const AUTO_PATCHES_MAX_WHEEL_FRACTION: f64 = 0.1;

/// Moves between resyncs on the projected route (each resync is one solve).
pub const PROJECTED_RESYNC_EVERY: u64 = 1000;

/// Default `--rounding` of `fne sample` and Python's `fne.sample`: auto (rounds the dense
/// route when the Dikin condition exceeds 10; measured 5x / 2.4x less work on jammed-256 /
/// jammed 1024, docs/benchmarks.md, "Mixing options on jammed packings").
pub const DEFAULT_SAMPLE_ROUNDING: Rounding = Rounding::Auto;

/// Default [`SampleSettings::samples_per_chain`] of a fixed-length run.
pub const DEFAULT_SAMPLES: u64 = 10_000;
/// Default [`SampleSettings::samples_per_chain`] with a target ESS (where the first check is).
pub const DEFAULT_SAMPLES_WITH_TARGET: u64 = 1000;
/// Default [`SampleSettings::chains`].
pub const DEFAULT_CHAINS: usize = 4;
/// Default [`SampleSettings::seed`].
pub const DEFAULT_SEED: u64 = 1;
/// Default [`SampleSettings::burn_in_sweeps`].
pub const DEFAULT_BURN_IN_SWEEPS: u64 = 200;
/// Default [`SampleSettings::thin_sweeps`].
pub const DEFAULT_THIN_SWEEPS: u64 = 1;
/// Default [`SampleSettings::n_bins`].
pub const DEFAULT_BINS: usize = 40;
/// Default [`SampleSettings::n_batches`].
pub const DEFAULT_BATCHES: usize = 20;
/// Default [`SampleSettings::coarse_levels`].
pub const DEFAULT_COARSE_LEVELS: usize = 8;
/// Default [`SampleSettings::exact_fmax_limit`].
pub const DEFAULT_EXACT_FMAX_LIMIT: usize = 400;

/// Settings of a sampling run. Each default is a `DEFAULT_*` constant of this module.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SampleSettings {
    /// Recorded samples per chain; with `target_ess` the minimum (the first check). Default
    /// [`DEFAULT_SAMPLES`].
    pub samples_per_chain: u64,
    /// Independent chains. Default [`DEFAULT_CHAINS`].
    pub chains: usize,
    /// Seed of the run. Default [`DEFAULT_SEED`].
    pub seed: u64,
    /// Sweeps discarded at the start of each chain (a sweep is K moves, K the number of
    /// directions): the count of the fixed rule, the minimum of the automatic one. Default
    /// [`DEFAULT_BURN_IN_SWEEPS`].
    pub burn_in_sweeps: u64,
    /// How the burn-in ends: after exactly `burn_in_sweeps` sweeps, or by the automatic
    /// rule of [`crate::run::burn_in`] from `burn_in_sweeps` up to its cap. Default
    /// [`BurnInRule::auto`] (fixed for runs stored before the rule existed).
    #[serde(default)]
    pub burn_in_rule: BurnInRule,
    /// Sweeps between recorded samples. Default [`DEFAULT_THIN_SWEEPS`].
    pub thin_sweeps: u64,
    /// Move kind; default isotropic for orthonormal bases of dimension at most
    /// [`ISOTROPIC_MAX_DIMENSION`], coordinate otherwise.
    pub moves: Option<MoveKind>,
    /// Histogram bins per class. Default [`DEFAULT_BINS`].
    pub n_bins: usize,
    /// Batches per chain for standard errors. Default [`DEFAULT_BATCHES`].
    pub n_batches: usize,
    /// Null-space route. Default auto.
    pub basis: BasisKind,
    /// Compute each force's exact maximum by LP when the scene has at most this many forces
    /// (histograms then span [0, f_max]). Default [`DEFAULT_EXACT_FMAX_LIMIT`].
    pub exact_fmax_limit: usize,
    /// Histogram upper edge for every class, overriding the automatic choice (so that runs
    /// can be compared bin by bin). Default None.
    #[serde(default)]
    pub histogram_upper: Option<f64>,
    /// Local route: levels of coarse hat directions added to the wheels (radii 2, 4, 8, ...;
    /// [`crate::nullspace::multiscale`]); 0 gives wheels only. Default [`DEFAULT_COARSE_LEVELS`] (as many as the packing fits).
    #[serde(default = "default_coarse_levels")]
    pub coarse_levels: usize,
    /// Local route: row-difference directions ([`RowMoves`]). Default off here and in the
    /// studies; checkpoints written before the field existed read as off.
    #[serde(default, skip_serializing_if = "RowMoves::is_off")]
    pub row_moves: RowMoves,
    /// Over-relaxed (reflected) coordinate moves ([`Reflect`], [`ChainSettings::reflect`]).
    /// Default no reflections here and in the studies (scan, tail, random); `fne sample` and
    /// Python's `fne.sample` default to [`DEFAULT_SAMPLE_REFLECT`] (auto). Checkpoints
    /// written before the field existed read as none.
    #[serde(default)]
    pub reflect: Reflect,
    /// Dense route: rounding of the directions for thin polytopes ([`crate::sample::rounding`]).
    /// Default off here and in the studies (scan, tail, random); `fne sample` and Python's
    /// `fne.sample` default to [`DEFAULT_SAMPLE_ROUNDING`]. Checkpoints written before the
    /// field existed read as off.
    #[serde(default)]
    pub rounding: Rounding,
    /// Run control: stop when every ESS of [`EssReached`] is at least this, checked at
    /// [`RunState::check_points`]; `samples_per_chain` is then the minimum. Default None
    /// (exactly `samples_per_chain`).
    #[serde(default)]
    pub target_ess: Option<f64>,
    /// With `target_ess`: the most samples per chain. Default [`DEFAULT_MAX_SAMPLES`].
    #[serde(default = "default_max_samples")]
    pub max_samples_per_chain: u64,
    /// Moves per sweep, overriding K (the number of directions; for the projected route the
    /// dimension D). A sweep of D isotropic moves costs O(n D); this makes short runs of
    /// very large scenes possible. Default None.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_moves: Option<u64>,
    /// Tolerances and limits of the setup stages (null space, LPs, wheels, projector,
    /// analytic centre). Default: each stage's defaults; written to summaries and
    /// checkpoints only when changed.
    #[serde(default, skip_serializing_if = "NumericsSettings::is_default")]
    pub numerics: NumericsSettings,
}

/// The settings of the setup stages, passed through by [`crate::run::prepare`] so that
/// every tolerance can be set from the library. Each stage documents its defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NumericsSettings {
    /// Dense route: the SVD's rank decision.
    pub nullspace: NullSpaceSettings,
    /// LPs: interior point, implicit zeros, boundedness, exact force maxima.
    pub interior: InteriorSettings,
    /// Local route: the wheel basis and its span check.
    pub local: LocalSettings,
    /// Projected route: the sparse Cholesky projector.
    pub projector: ProjectorSettings,
    /// Projected route: the analytic-centre start.
    pub centre: CentreSettings,
    /// Patch route: the layout of the patches.
    pub patches: PatchSettings,
}

impl NumericsSettings {
    /// Whether every stage has its default settings.
    pub fn is_default(&self) -> bool {
        *self == NumericsSettings::default()
    }

    /// Validate every stage's settings.
    pub fn validate(&self) -> Result<()> {
        self.nullspace.validate()?;
        self.interior.validate()?;
        self.local.validate()?;
        self.projector.validate()?;
        self.centre.validate()?;
        self.patches.validate()
    }
}

fn default_coarse_levels() -> usize {
    DEFAULT_COARSE_LEVELS
}

/// Default [`SampleSettings::max_samples_per_chain`].
pub const DEFAULT_MAX_SAMPLES: u64 = 1_000_000;

/// Most histogram bins per class ([`SampleSettings::n_bins`], `--bins`).
pub const MAX_BINS: usize = 1_000_000;
/// Most batches ([`SampleSettings::n_batches`], `--batches`): each chain keeps up to twice as
/// many batch slots of histogram counts and per-force sums.
pub const MAX_BATCHES: usize = 10_000;
/// Most chains ([`SampleSettings::chains`]).
pub const MAX_CHAINS: usize = 65_536;
/// Most bytes the state of a run may take ([`SampleSettings::state_bytes`]: the chains and
/// their observations, held in memory and written to every checkpoint): 4 GiB.
pub const MAX_RUN_STATE_BYTES: u128 = 4 << 30;

fn default_max_samples() -> u64 {
    DEFAULT_MAX_SAMPLES
}

impl Default for SampleSettings {
    fn default() -> Self {
        SampleSettings {
            samples_per_chain: DEFAULT_SAMPLES,
            chains: DEFAULT_CHAINS,
            seed: DEFAULT_SEED,
            burn_in_sweeps: DEFAULT_BURN_IN_SWEEPS,
            burn_in_rule: BurnInRule::auto(),
            thin_sweeps: DEFAULT_THIN_SWEEPS,
            moves: None,
            n_bins: DEFAULT_BINS,
            n_batches: DEFAULT_BATCHES,
            basis: BasisKind::Auto,
            exact_fmax_limit: DEFAULT_EXACT_FMAX_LIMIT,
            histogram_upper: None,
            coarse_levels: default_coarse_levels(),
            row_moves: RowMoves::Off,
            rounding: Rounding::Off,
            reflect: Reflect::Probability(0.0),
            target_ess: None,
            max_samples_per_chain: DEFAULT_MAX_SAMPLES,
            sweep_moves: None,
            numerics: NumericsSettings::default(),
        }
    }
}

impl SampleSettings {
    /// The defaults of `fne sample` and Python's `fne.sample`: [`SampleSettings::default`]
    /// with [`DEFAULT_SAMPLE_ROUNDING`], [`DEFAULT_SAMPLE_REFLECT`] and
    /// [`DEFAULT_SAMPLE_ROW_MOVES`] (the library and the studies keep rounding off, no
    /// reflections and no row moves).
    pub fn sample_defaults() -> SampleSettings {
        SampleSettings {
            rounding: DEFAULT_SAMPLE_ROUNDING,
            reflect: DEFAULT_SAMPLE_REFLECT,
            row_moves: DEFAULT_SAMPLE_ROW_MOVES,
            ..SampleSettings::default()
        }
    }

    /// Reject settings that cannot work.
    pub fn validate(&self) -> Result<()> {
        self.numerics.validate()?;
        self.burn_in_rule.validate(self.burn_in_sweeps)?;
        if self.chains == 0 {
            return Err(FneError::setting("chains", "needs at least one chain"));
        }
        if self.chains > MAX_CHAINS {
            return Err(FneError::setting(
                "chains",
                format!("{} is more than the limit of {MAX_CHAINS}", self.chains),
            ));
        }
        if self.n_bins == 0 {
            return Err(FneError::setting("bins", "needs at least one bin"));
        }
        if self.n_bins > MAX_BINS {
            return Err(FneError::setting(
                "bins",
                format!(
                    "{} is more than the limit of {MAX_BINS} bins per class (every chain keeps the counts in up to 2 x --batches batch slots)",
                    self.n_bins
                ),
            ));
        }
        if self.n_batches < 2 {
            return Err(FneError::setting(
                "batches",
                "needs at least 2 batches for error bars",
            ));
        }
        if self.n_batches > MAX_BATCHES {
            return Err(FneError::setting(
                "batches",
                format!("{} is more than the limit of {MAX_BATCHES}", self.n_batches),
            ));
        }
        if self.reflect.is_positive() && self.moves == Some(MoveKind::Isotropic) {
            return Err(FneError::setting(
                "reflect",
                "over-relaxed reflections apply to coordinate moves only: use --moves coordinate (or --reflect 0 with isotropic moves)",
            ));
        }
        // the smallest network (one force, one class) bounds the size from below
        self.check_size(1, 1)?;
        if self.samples_per_chain < self.n_batches as u64 {
            return Err(FneError::setting(
                "samples",
                format!(
                    "{} samples per chain is fewer than the {} batches",
                    self.samples_per_chain, self.n_batches
                ),
            ));
        }
        if let Some(h) = self.histogram_upper {
            if !(h.is_finite() && h > 0.0) {
                return Err(FneError::setting(
                    "fmax",
                    "the histogram upper edge must be positive and finite",
                ));
            }
        }
        if self.thin_sweeps == 0 {
            return Err(FneError::setting("thin", "must be at least 1 sweep"));
        }
        self.reflect.validate()?;
        if self.sweep_moves == Some(0) {
            return Err(FneError::setting("sweep-moves", "must be at least 1 move"));
        }
        if let Some(x) = self.target_ess {
            let most = self.chains as f64 * (observe::TRACE_CAP / 4) as f64;
            if !(x.is_finite() && x > 0.0) {
                return Err(FneError::setting(
                    "target-ess",
                    "must be positive and finite",
                ));
            }
            if x > most {
                return Err(FneError::setting(
                    "target-ess",
                    format!(
                        "{x} is more than {most} ({} chains x {}), the most the rule can be sure to reach: the bulk ESS is measured on traces of at most {} points per chain; use more --chains",
                        self.chains,
                        observe::TRACE_CAP / 4,
                        observe::TRACE_CAP
                    ),
                ));
            }
            if self.max_samples_per_chain < self.samples_per_chain {
                return Err(FneError::setting(
                    "max-samples",
                    format!(
                        "{} is below the minimum of {} samples per chain (--samples)",
                        self.max_samples_per_chain, self.samples_per_chain
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Estimated bytes of the run's state for a network of `n_forces` forces in `n_classes`
    /// classes: in memory during the run and, within a few per cent, the size of its
    /// checkpoint.bin. Per chain: the forces and the chain's position (2 n), the histogram
    /// counts of every class in 1 + 2B copies (the totals and up to 2B batch slots), the
    /// class sums and batch means, two traces of [`observe::TRACE_CAP`] points per class, and
    /// the per-force batch sums (2B + 1 per force); 8 bytes each. Saturates instead of
    /// overflowing.
    pub fn state_bytes(&self, n_forces: usize, n_classes: usize) -> u128 {
        let (n, nc) = (n_forces as u128, n_classes as u128);
        let (nb, b2) = (self.n_bins as u128, 2 * self.n_batches as u128);
        let per_chain = 2 * n
            + nc * nb * (1 + b2)
            + nc * (b2 + 6)
            + 2 * nc * observe::TRACE_CAP as u128
            + n * (b2 + 1);
        8u128
            .saturating_mul(per_chain)
            .saturating_mul(self.chains as u128)
    }

    /// Refuse a run whose state ([`Self::state_bytes`]) exceeds [`MAX_RUN_STATE_BYTES`],
    /// before anything is sampled or written: the error names the settings that drive the
    /// size, the estimate and the limit.
    pub fn check_size(&self, n_forces: usize, n_classes: usize) -> Result<()> {
        let bytes = self.state_bytes(n_forces, n_classes);
        if bytes > MAX_RUN_STATE_BYTES {
            return Err(FneError::setting(
                "bins/batches/chains",
                format!(
                    "the run's state (chains, histograms of {} bins x {n_classes} classes in up to 2 x {} batch slots, per-force sums of {n_forces} forces, for {} chains) would take {:.3e} bytes in memory and in every checkpoint, more than the limit of {:.3e} bytes ({} GiB); use fewer --bins, --batches or --chains",
                    self.n_bins,
                    self.n_batches,
                    self.chains,
                    bytes as f64,
                    MAX_RUN_STATE_BYTES as f64,
                    MAX_RUN_STATE_BYTES >> 30
                ),
            ));
        }
        Ok(())
    }

    /// Moves per sweep on `setup`: `sweep_moves`, else the number of directions K.
    pub fn moves_per_sweep(&self, setup: &Setup) -> u64 {
        self.sweep_moves
            .unwrap_or(setup.polytope.n_directions() as u64)
    }
}
