//! Over-relaxation of coordinate moves ([`Reflect`], `--reflect`): with a probability P a
//! coordinate move reflects the point through its chord's midpoint instead of drawing a new
//! point on the chord ([`crate::sample::ChainSettings::reflect`]). The reflection keeps the
//! uniform law (an involution of the chord that preserves length); it is defined for
//! coordinate moves only.
use crate::error::{FneError, Result};
use crate::sample::MoveKind;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The probability `auto` takes for coordinate moves. Measured (docs/benchmarks.md,
/// "Over-relaxed coordinate moves" and "Mixing options on jammed packings"): 1.2-2.3x the
/// slowest force's ESS on hexagonal lattices at the same CPU time, and with rounding 1.5-1.7x
/// less work than rounding alone on jammed-256 and jammed 1024, with a 1.7-2.7x shorter
/// automatic burn-in; one seed each of 0.5, 0.95 and 0.98 on hex 64x64 showed no consistent
/// gain over 0.9.
pub const AUTO_REFLECT: f64 = 0.9;

/// Default `--reflect` of `fne sample` and Python's `fne.sample`: [`Reflect::Auto`]. The
/// library's [`crate::run::SampleSettings::default`] and the studies (scan, tail, random)
/// keep 0: their windows and tests were tuned without reflections.
pub const DEFAULT_SAMPLE_REFLECT: Reflect = Reflect::Auto;

/// Probability of an over-relaxed coordinate move. Serialised as `"auto"` or the number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reflect {
    /// [`AUTO_REFLECT`] with coordinate moves, 0 with isotropic moves.
    Auto,
    /// This probability, in [0, 1); above 0 an error with isotropic moves.
    Probability(f64),
}

impl Default for Reflect {
    /// No reflections: what runs stored before the setting existed, and the library's
    /// default, mean.
    fn default() -> Self {
        Reflect::Probability(0.0)
    }
}

impl Reflect {
    /// The probability the chains use with moves of kind `moves`; an error when a positive
    /// probability was asked for with isotropic moves.
    pub fn resolve(self, moves: MoveKind) -> Result<f64> {
        match (self, moves) {
            (Reflect::Auto, MoveKind::Coordinate) => Ok(AUTO_REFLECT),
            (Reflect::Auto, MoveKind::Isotropic) => Ok(0.0),
            (Reflect::Probability(p), MoveKind::Isotropic) if p > 0.0 => Err(FneError::setting(
                "reflect",
                "over-relaxed reflections apply to coordinate moves only, and this run uses isotropic moves (the default here): add --moves coordinate, or drop --reflect",
            )),
            (Reflect::Probability(p), _) => Ok(p),
        }
    }

    /// Reject a probability outside [0, 1).
    pub fn validate(self) -> Result<()> {
        match self {
            Reflect::Probability(p) if !(0.0..1.0).contains(&p) => Err(FneError::setting(
                "reflect",
                format!("{p} is not a probability in [0, 1) (or auto)"),
            )),
            _ => Ok(()),
        }
    }

    /// Whether this asks for reflections whatever the moves (a positive probability).
    pub fn is_positive(self) -> bool {
        matches!(self, Reflect::Probability(p) if p > 0.0)
    }
}

impl std::fmt::Display for Reflect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reflect::Auto => f.write_str("auto"),
            Reflect::Probability(p) => write!(f, "{p:?}"),
        }
    }
}

impl std::str::FromStr for Reflect {
    type Err = String;
    /// `auto` or a number (its range is checked by [`Reflect::validate`]).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Reflect::Auto);
        }
        s.trim()
            .parse::<f64>()
            .map(Reflect::Probability)
            .map_err(|_| format!("'{s}' is neither auto nor a probability in [0, 1)"))
    }
}

impl Serialize for Reflect {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Reflect::Auto => s.serialize_str("auto"),
            Reflect::Probability(p) => s.serialize_f64(*p),
        }
    }
}

impl<'de> Deserialize<'de> for Reflect {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Stored {
            Probability(f64),
            Word(String),
        }
        match Stored::deserialize(d)? {
            Stored::Probability(p) => Ok(Reflect::Probability(p)),
            Stored::Word(w) if w == "auto" => Ok(Reflect::Auto),
            Stored::Word(w) => Err(serde::de::Error::custom(format!(
                "reflect: '{w}' is neither \"auto\" nor a probability"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_reflects_coordinate_moves_only() {
        assert_eq!(Reflect::Auto.resolve(MoveKind::Coordinate).unwrap(), 0.9);
        assert_eq!(Reflect::Auto.resolve(MoveKind::Isotropic).unwrap(), 0.0);
        assert_eq!(
            Reflect::Probability(0.5)
                .resolve(MoveKind::Coordinate)
                .unwrap(),
            0.5
        );
        assert!(Reflect::Probability(0.5)
            .resolve(MoveKind::Isotropic)
            .is_err());
        assert_eq!(
            Reflect::Probability(0.0)
                .resolve(MoveKind::Isotropic)
                .unwrap(),
            0.0
        );
    }

    #[test]
    fn stored_as_auto_or_a_number_and_read_back() {
        for r in [
            Reflect::Auto,
            Reflect::Probability(0.0),
            Reflect::Probability(0.9),
        ] {
            let j = serde_json::to_string(&r).unwrap();
            assert_eq!(serde_json::from_str::<Reflect>(&j).unwrap(), r, "{j}");
            assert_eq!(r.to_string().parse::<Reflect>().unwrap(), r);
        }
        assert_eq!(serde_json::to_string(&Reflect::Auto).unwrap(), "\"auto\"");
        assert_eq!(
            serde_json::to_string(&Reflect::Probability(0.0)).unwrap(),
            "0.0"
        );
        assert!(serde_json::from_str::<Reflect>("\"always\"").is_err());
        assert!("often".parse::<Reflect>().is_err());
        assert!(Reflect::Probability(1.0).validate().is_err());
        assert!(Reflect::Probability(f64::NAN).validate().is_err());
        assert!(Reflect::Auto.validate().is_ok());
    }
}
