//! File cache of performance tables (docs/models/thermo.md, "Table cache"): a table is stored under
//! a content hash of everything that determines it (the species and propellant data, the
//! propellant pair, the grid ranges, the byte layout and the karman build), written atomically,
//! and rebuilt when absent, stale or damaged. The cache only saves time: a table read back is
//! bit-identical to the one built, and a cache that cannot be read or written is passed by.

use super::table::{BYTES_FORMAT, PerformanceTable};
use std::path::{Path, PathBuf};

/// Environment variable naming the cache directory; empty or `off` disables the cache.
pub const CACHE_ENV: &str = "KARMAN_CACHE_DIR";

/// The cache directory: `$KARMAN_CACHE_DIR`, else `$XDG_CACHE_HOME/karman`, else
/// `$HOME/.cache/karman`; `None` when disabled or no home is known.
pub fn cache_dir() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty());
    if let Some(dir) = std::env::var_os(CACHE_ENV) {
        return (!dir.is_empty() && dir != "off").then(|| dir.into());
    }
    var("XDG_CACHE_HOME")
        .map(|d| PathBuf::from(d).join("karman"))
        .or_else(|| var("HOME").map(|h| PathBuf::from(h).join(".cache").join("karman")))
}

/// The karman build as bytes: the package version and the running executable's size and
/// modification time, so that a rebuilt karman (whose solver may have changed) never reads a
/// table of an older build.
fn build_id() -> Vec<u8> {
    let mut id = env!("CARGO_PKG_VERSION").as_bytes().to_vec();
    id.extend_from_slice(&BYTES_FORMAT.to_le_bytes());
    if let Some(m) = std::env::current_exe()
        .ok()
        .and_then(|p| std::fs::metadata(p).ok())
    {
        id.extend_from_slice(&m.len().to_le_bytes());
        if let Some(t) = m
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        {
            id.extend_from_slice(&t.as_nanos().to_le_bytes());
        }
    }
    id
}

/// The cache key of a table built from `inputs` by this karman build.
pub fn key(inputs: &[&[u8]]) -> u64 {
    let id = build_id();
    let mut parts = vec![id.as_slice()];
    // (each part's length too, so that moving bytes between parts changes the key)
    let lens: Vec<[u8; 8]> = inputs
        .iter()
        .map(|p| (p.len() as u64).to_le_bytes())
        .collect();
    for (p, n) in inputs.iter().zip(&lens) {
        parts.push(n);
        parts.push(p);
    }
    crate::data::fnv1a_64(&parts)
}

/// The file of key `key` in `dir`.
pub fn file_of(dir: &Path, key: u64) -> PathBuf {
    dir.join(format!("thermo-table-{key:016x}.bin"))
}

/// The table of `inputs` from the cache in `dir` (`None`: no cache), else `build()`'s, which is
/// then stored. Whether the table came from the cache is returned beside it.
pub fn table<E>(
    dir: Option<&Path>,
    inputs: &[&[u8]],
    build: impl FnOnce() -> Result<PerformanceTable, E>,
) -> Result<(PerformanceTable, bool), E> {
    let Some(dir) = dir else {
        return build().map(|t| (t, false));
    };
    let key = key(inputs);
    let file = file_of(dir, key);
    if let Some(t) = std::fs::read(&file)
        .ok()
        .and_then(|b| PerformanceTable::from_bytes(&b, key))
    {
        return Ok((t, true));
    }
    let t = build()?;
    // (a cache that cannot be written costs only the next build)
    let _ = store(&file, &t.to_bytes(key));
    Ok((t, false))
}

/// Write `bytes` to `file` atomically: a temporary file of this process in the same directory,
/// renamed over it.
fn store(file: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = file.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let tmp = file.with_extension(format!("tmp.{}.{nanos}", std::process::id()));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, file).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}
