//! Where karman's bundled data lie (`data/`: species, propellants, materials, regression laws).

use crate::error::Error;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The data directory shipped with karman; the `KARMAN_DATA` environment variable overrides it.
pub fn data_root() -> PathBuf {
    std::env::var_os("KARMAN_DATA")
        .map(Into::into)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data"))
}

/// A bundled data file's contents as `read` parses them, read once per process and path from
/// the list in `slot` (the bundled files do not change while karman runs; an evaluation loop
/// would otherwise re-read and re-parse them per design). Errors are not kept.
pub fn read_once<T: Clone>(
    slot: &Mutex<Vec<(PathBuf, T)>>,
    path: PathBuf,
    read: impl FnOnce(&Path) -> Result<T, Error>,
) -> Result<T, Error> {
    let found = slot
        .lock()
        .ok()
        .and_then(|l| l.iter().find(|(p, _)| *p == path).map(|(_, v)| v.clone()));
    if let Some(v) = found {
        return Ok(v);
    }
    let v = read(&path)?;
    if let Ok(mut l) = slot.lock() {
        l.push((path, v.clone()));
    }
    Ok(v)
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
