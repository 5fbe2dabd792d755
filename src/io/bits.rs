//! Bit-exact serde for f64 values in checkpoints: each value is stored as the u64 of its
//! IEEE-754 bits, so a resumed chain continues from exactly the state it was stopped in.

/// `#[serde(with = "crate::io::bits::scalar")]` for an f64.
pub mod scalar {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `x` as the u64 of its IEEE-754 bits.
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u64(x.to_bits())
    }

    /// Reads an f64 from the u64 of its IEEE-754 bits.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(f64::from_bits(u64::deserialize(d)?))
    }
}

/// `#[serde(with = "crate::io::bits::vec")]` for a `Vec<f64>`.
pub mod vec {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes each value as the u64 of its IEEE-754 bits.
    pub fn serialize<S: Serializer>(x: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(x.iter().map(|v| v.to_bits()))
    }

    /// Reads each value from the u64 of its IEEE-754 bits.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<u64>::deserialize(d)?
            .into_iter()
            .map(f64::from_bits)
            .collect())
    }
}
