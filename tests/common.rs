//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// Path of a file in the repository.
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A file of the public reference data kept beside the repository
/// (`../shared/reference/data/`, see README), or `None`, with a message that the test that
/// needs it is skipped, when that folder is absent.
pub fn reference_data(path: &str) -> Option<PathBuf> {
    let p = repo("../shared/reference/data").join(path);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (public reference data)", p.display());
        None
    }
}

/// This test process's folder for temporary files, `karman-tests-PID` in the system's temporary
/// folder (tests make theirs below it). Made once per process; making it removes the folders
/// of earlier test processes that are no longer running (where `/proc` tells), so that runs do
/// not pile up files.
pub fn test_root() -> PathBuf {
    static ROOT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    ROOT.get_or_init(|| {
        let tmp = std::env::temp_dir();
        let proc = std::path::Path::new("/proc");
        if proc.join("self").exists()
            && let Ok(entries) = std::fs::read_dir(&tmp)
        {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if let Some(pid) = name.strip_prefix("karman-tests-")
                    && pid.parse::<u32>().is_ok()
                    && !proc.join(pid).exists()
                {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let root = tmp.join(format!("karman-tests-{}", std::process::id()));
        std::fs::create_dir_all(&root).expect("create the tests' temporary folder");
        root
    })
    .clone()
}

/// Path of the karman binary built for these tests.
pub fn karman_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_karman"))
}

/// `karman args` run to its end.
pub fn karman(args: &[&str]) -> std::process::Output {
    std::process::Command::new(karman_bin())
        .args(args)
        .output()
        .expect("run karman")
}

/// `karman check-gradients FILE --design DESIGN --format json`: its exit code and its JSON
/// (panics with the standard error when the output is not JSON).
pub fn check_gradients(file: &str, design: &str) -> (Option<i32>, serde_json::Value) {
    let path = repo(file);
    let o = karman(&[
        "check-gradients",
        path.to_str().unwrap(),
        "--design",
        design,
        "--format",
        "json",
    ]);
    let v = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "{file}: not JSON ({e}): {}",
            String::from_utf8_lossy(&o.stderr)
        )
    });
    (o.status.code(), v)
}

/// Relative difference `|a - b| / |b|`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
