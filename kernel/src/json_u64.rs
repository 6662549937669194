//! 64-bit integers (seeds) in JSON that every reader gets right: a JSON number above 2^53 is
//! rounded by readers that parse numbers as doubles (jq, JavaScript, pandas), so such a value is
//! written as a decimal string, and a smaller one stays a number (so existing files and the
//! common small seeds read as before). Reading accepts both forms. Use with
//! `#[serde(with = "curio::json_u64")]`.

use serde::de::{self, Visitor};
use serde::{Deserializer, Serializer};

/// The largest integer every double-based JSON reader holds exactly: 2^53.
pub const MAX_EXACT: u64 = 1 << 53;

/// Writes `v` as a number up to [`MAX_EXACT`] and as a decimal string above it.
pub fn serialize<S: Serializer>(v: &u64, s: S) -> Result<S::Ok, S::Error> {
    if *v <= MAX_EXACT { s.serialize_u64(*v) } else { s.serialize_str(&v.to_string()) }
}

/// Reads a non-negative integer written as a JSON number or as a decimal string.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    d.deserialize_any(U64Visitor)
}

struct U64Visitor;

impl Visitor<'_> for U64Visitor {
    type Value = u64;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a non-negative 64-bit integer, as a number or a decimal string")
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
        Ok(v)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
        u64::try_from(v).map_err(|_| E::custom(format!("{v} is negative")))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<u64, E> {
        v.parse().map_err(|_| E::custom(format!("'{v}' is not a non-negative 64-bit integer")))
    }
}

#[cfg(test)]
mod tests {
    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Seeded {
        #[serde(with = "super")]
        seed: u64,
    }

    #[test]
    fn regression_seeds_above_2_pow_53_are_written_as_strings_and_both_forms_read() {
        let big = Seeded { seed: u64::MAX - 1 };
        let text = serde_json::to_string(&big).unwrap();
        assert_eq!(text, format!("{{\"seed\":\"{}\"}}", u64::MAX - 1));
        assert_eq!(serde_json::from_str::<Seeded>(&text).unwrap(), big);
        let edge = Seeded { seed: super::MAX_EXACT };
        assert_eq!(serde_json::to_string(&edge).unwrap(), format!("{{\"seed\":{}}}", super::MAX_EXACT));
        assert_eq!(serde_json::from_str::<Seeded>("{\"seed\":18446744073709551614}").unwrap(), big, "old files: numbers");
        assert!(serde_json::from_str::<Seeded>("{\"seed\":-1}").is_err());
        assert!(serde_json::from_str::<Seeded>("{\"seed\":\"x\"}").is_err());
        assert!(serde_json::from_str::<Seeded>("{\"seed\":1.5}").is_err());
    }
}
