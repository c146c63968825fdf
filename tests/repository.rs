//! The repository itself: no path of a particular machine, no copies of public repositories'
//! files, and a library that does not depend on its command-line interface (issue 20, items
//! 21-23).

use crate::common;
use std::path::{Path, PathBuf};

/// Every text file of the repository's own folders and top-level files (not `target/`,
/// `.git/`, run folders, or the test command's Python environment and caches).
fn text_files() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<(PathBuf, String)>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            // (`.git` is a file in a linked worktree, naming where the repository lies)
            if name == ".git" {
                continue;
            }
            if p.is_dir() {
                if !matches!(
                    name.as_str(),
                    "target" | "runs" | ".venv" | "__pycache__" | ".pytest_cache"
                ) {
                    walk(&p, out);
                }
            } else if let Ok(text) = std::fs::read_to_string(&p) {
                out.push((p, text));
            }
        }
    }
    let mut out = Vec::new();
    walk(&common::repo(""), &mut out);
    out
}

/// What a committed file must not name: the absolute paths of this machine (the folder the
/// checkout lies in, where the reference data lies beside it, and the user's home; a folder at
/// the file-system root is left out), the home folders of other systems, and the file names
/// of the seed paper's copy beside the repository (the paper is cited by title and authors).
fn machine_paths() -> Vec<String> {
    let parent = common::repo("..").canonicalize().unwrap();
    let home = std::env::var("HOME").map(std::path::PathBuf::from).ok();
    let mut markers: Vec<String> = [Some(parent), home]
        .into_iter()
        .flatten()
        .filter(|p| p.parent().is_some())
        .map(|p| format!("{}/", p.display()))
        .collect();
    markers.extend(["/home/", "/Users/", "C:\\"].map(String::from));
    if let Ok(seed) = std::fs::read_dir(common::repo("../shared/seed")) {
        markers.extend(
            seed.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned()),
        );
    }
    markers
}

#[test]
fn no_machine_paths_in_the_repository() {
    let markers = machine_paths();
    let mut found = Vec::new();
    for (path, text) in text_files() {
        if path.ends_with("tests/repository.rs") {
            continue; // the other systems' home folders above
        }
        for (i, line) in text.lines().enumerate() {
            if let Some(m) = markers.iter().find(|m| line.contains(m.as_str())) {
                found.push(format!("{}:{}: {m}", path.display(), i + 1));
            }
        }
    }
    assert!(found.is_empty(), "machine paths:\n{}", found.join("\n"));
}

#[test]
fn public_reference_decks_are_not_committed() {
    // The Phoenix-1B PyROPS deck and its RASAero table are read from the reference data beside
    // the repository (../shared/reference/data/phoenix1b_pyrops/), never copied into it.
    for (path, _) in text_files() {
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(
            !name.contains("pyrops") && !name.contains("rasaero"),
            "{} is a copy of a public repository's file",
            path.display()
        );
    }
}

#[test]
fn the_library_does_not_use_the_command_line_interface() {
    let mut found = Vec::new();
    for (path, text) in text_files() {
        let rel = path.strip_prefix(common::repo("")).unwrap();
        if !rel.starts_with("src") || rel.starts_with("src/cli") || rel.ends_with("main.rs") {
            continue;
        }
        for (i, line) in text.lines().enumerate() {
            if line.contains("crate::cli") || line.contains("super::cli") {
                found.push(format!("{}:{}", rel.display(), i + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "library modules using cli: {}",
        found.join(", ")
    );
}
