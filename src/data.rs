//! Where karman's bundled data lie (`data/`: species, propellants, materials, regression laws).

use std::path::PathBuf;

/// The data directory shipped with karman; the `KARMAN_DATA` environment variable overrides it.
pub fn data_root() -> PathBuf {
    std::env::var_os("KARMAN_DATA")
        .map(Into::into)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data"))
}

/// FNV-1a 64-bit hash of `parts` taken one after another (a content hash for file keys, not a
/// cryptographic one).
pub fn fnv1a_64(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in parts.iter().flat_map(|p| p.iter()) {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}
