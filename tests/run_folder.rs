//! Run folders and checkpoints (docs/study.md section 4), through the `karman` binary: a folder
//! belongs to one run (a new run into another run's folder is refused unless `--force`, a
//! second process is refused by the lock, a stale lock is taken over), `--resume` takes the
//! run's own settings and refuses a checkpoint that is not the run's or is corrupt, identical
//! runs write identical bytes, `refine` checks its flags and keeps a folder's refined designs
//! unless `--force`, and every CSV column name is unique. Small GAs (population 8-16): each test
//! takes seconds.

use crate::common::{karman_bin, repo};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const PARAFFIN: &str = "problems/sounding-100km-paraffin.toml";

/// A finished `karman` command.
struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

impl std::fmt::Display for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "exit {}\n--- stdout\n{}\n--- stderr\n{}",
            self.code, self.stdout, self.stderr
        )
    }
}

fn karman(args: &[&str]) -> Run {
    let out = Command::new(karman_bin()).args(args).output().unwrap();
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into(),
        stderr: String::from_utf8_lossy(&out.stderr).into(),
    }
}

fn paraffin() -> String {
    repo(PARAFFIN).display().to_string()
}

/// A fresh, empty temporary folder.
fn fresh(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-runs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `karman optimise` of the paraffin study into `out` with `extra` flags.
fn optimise(out: &Path, extra: &[&str]) -> Run {
    let (file, out) = (paraffin(), s(out));
    let mut args = vec!["optimise", &file, "--out", &out, "--quiet"];
    args.extend_from_slice(extra);
    karman(&args)
}

fn ga(seed: u64, population: usize, generations: usize) -> Vec<String> {
    vec![
        "--seed".into(),
        seed.to_string(),
        "--population".into(),
        population.to_string(),
        "--generations".into(),
        generations.to_string(),
    ]
}

fn optimise_ga(
    out: &Path,
    seed: u64,
    population: usize,
    generations: usize,
    extra: &[&str],
) -> Run {
    let g = ga(seed, population, generations);
    let mut args: Vec<&str> = g.iter().map(String::as_str).collect();
    args.extend_from_slice(extra);
    optimise(out, &args)
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> Value {
    serde_json::from_slice(&bytes(p)).unwrap()
}

fn write_json(p: &Path, v: &Value) {
    std::fs::write(p, serde_json::to_string(v).unwrap()).unwrap();
}

fn copy_folder(from: &Path, to: &Path) {
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// The run files a finished GA writes, compared byte for byte between folders.
const GA_FILES: [&str; 6] = [
    "manifest.json",
    "checkpoint.json",
    "population.json",
    "population.csv",
    "front.json",
    "front.csv",
];

/// The issue's first reproduction: a new run into a folder holding another run's files is
/// refused and leaves them untouched; `--force` removes karman's files of the old run (nothing
/// else) and then writes exactly what the same run into an empty folder writes.
#[test]
fn a_new_run_into_another_runs_folder_is_refused_unless_forced() {
    let (r, clean) = (fresh("other-r"), fresh("other-clean"));
    let first = optimise_ga(&r, 2, 8, 1, &[]);
    assert_eq!(first.code, 0, "{first}");
    let seed2 = bytes(&r.join("population.json"));
    std::fs::write(r.join("notes.txt"), "not karman's").unwrap();
    let again = optimise_ga(&r, 1, 8, 1, &[]);
    assert_eq!(again.code, 2, "{again}");
    assert!(
        again.stderr.contains("another run") && again.stderr.contains("--force"),
        "{again}"
    );
    assert_eq!(
        bytes(&r.join("population.json")),
        seed2,
        "old run untouched"
    );
    assert_eq!(json(&r.join("manifest.json"))["seed"], 2);
    // `study` follows the same rule (refused before any work)
    let (file, out) = (paraffin(), s(&r));
    let study = karman(&["study", &file, "--out", &out, "--seed", "1", "--quiet"]);
    assert_eq!(study.code, 2, "{study}");
    assert!(
        study.stderr.contains("another run") && study.stderr.contains("--force"),
        "{study}"
    );
    assert_eq!(
        bytes(&r.join("population.json")),
        seed2,
        "old run untouched"
    );
    let forced = optimise_ga(&r, 1, 8, 1, &["--force"]);
    assert_eq!(forced.code, 0, "{forced}");
    assert_eq!(json(&r.join("manifest.json"))["seed"], 1);
    assert_eq!(bytes(&r.join("notes.txt")), b"not karman's");
    assert_eq!(optimise_ga(&clean, 1, 8, 1, &[]).code, 0);
    for f in GA_FILES {
        assert!(bytes(&r.join(f)) == bytes(&clean.join(f)), "{f}");
    }
    assert!(!r.join("karman.lock").exists(), "lock released");
    for d in [r, clean] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The state the issue's kill left behind (a seed-1 manifest over a seed-2 checkpoint):
/// `--resume` refuses the checkpoint, naming it and the seed, instead of finishing the old run.
#[test]
fn resume_refuses_a_checkpoint_of_another_run() {
    let (r, q) = (fresh("stale-r"), fresh("stale-q"));
    assert_eq!(optimise_ga(&r, 2, 8, 1, &[]).code, 0);
    assert_eq!(optimise_ga(&q, 1, 8, 1, &[]).code, 0);
    std::fs::copy(q.join("manifest.json"), r.join("manifest.json")).unwrap();
    let stale = bytes(&r.join("population.json"));
    let resumed = optimise_ga(&r, 1, 8, 1, &["--resume"]);
    assert_eq!(resumed.code, 2, "{resumed}");
    assert!(
        resumed.stderr.contains(&s(&r.join("checkpoint.json")))
            && resumed.stderr.contains("`options.seed`"),
        "{resumed}"
    );
    assert_eq!(bytes(&r.join("population.json")), stale);
    for d in [r, q] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Corrupt checkpoints: each is refused with the checkpoint's path and the offending key
/// (today an empty population panics and the others resume to a different front).
#[test]
fn corrupt_checkpoints_are_refused_with_their_path_and_key() {
    let base = fresh("corrupt-base");
    assert_eq!(optimise_ga(&base, 3, 8, 2, &[]).code, 0);
    let cp = json(&base.join("checkpoint.json"));
    type Edit = fn(&mut Value);
    let cases: [(&str, &str, Edit); 8] = [
        ("empty", "`population`", |v| {
            v["population"] = Value::Array(vec![])
        }),
        ("nan", "`population[0].z`", |v| {
            v["population"][0]["z"][0] = f64::NAN.to_bits().into()
        }),
        ("huge-z", "`population[0].z`", |v| {
            v["population"][0]["z"][0] = 1e300f64.to_bits().into()
        }),
        ("negative-z", "`population[3].z`", |v| {
            v["population"][3]["z"][1] = (-1.0f64).to_bits().into()
        }),
        ("seven", "`population`", |v| {
            v["population"].as_array_mut().unwrap().pop();
        }),
        ("generation", "`generation`", |v| {
            v["generation"] = 1_000_000_000u64.into()
        }),
        ("seed", "`options.seed`", |v| {
            v["options"]["seed"] = 4.into()
        }),
        ("problem", "`options.label`", |v| {
            v["options"]["label"] = "0".into()
        }),
    ];
    for (name, key, edit) in cases {
        let d = fresh(&format!("corrupt-{name}"));
        copy_folder(&base, &d);
        let mut v = cp.clone();
        edit(&mut v);
        write_json(&d.join("checkpoint.json"), &v);
        let before = bytes(&d.join("population.json"));
        let r = optimise_ga(&d, 3, 8, 2, &["--resume"]);
        assert_eq!(r.code, 2, "{name}: {r}");
        assert!(
            r.stderr.contains(&s(&d.join("checkpoint.json"))) && r.stderr.contains(key),
            "{name}: {r}"
        );
        assert_eq!(bytes(&d.join("population.json")), before, "{name}");
        let _ = std::fs::remove_dir_all(d);
    }
    let _ = std::fs::remove_dir_all(base);
}

/// `--resume` alone continues the run to its own generation count with its own seed and
/// population (a 3-generation run stopped after generation 1 ends bit-identical to one never
/// stopped); a flag that contradicts the run is refused.
#[test]
fn resume_continues_the_run_with_its_own_settings() {
    let (u, c) = (fresh("own-u"), fresh("own-c"));
    assert_eq!(optimise_ga(&u, 3, 8, 3, &[]).code, 0);
    // a 3-generation run killed after generation 1: its first generation is a 1-generation
    // run's, its manifest and checkpoint plan 3
    assert_eq!(optimise_ga(&c, 3, 8, 1, &[]).code, 0);
    for f in [
        "population.json",
        "population.csv",
        "front.json",
        "front.csv",
    ] {
        std::fs::remove_file(c.join(f)).unwrap();
    }
    let mut m = json(&c.join("manifest.json"));
    m["generations"] = 3.into();
    std::fs::write(
        c.join("manifest.json"),
        serde_json::to_string_pretty(&m).unwrap(),
    )
    .unwrap();
    let mut cp = json(&c.join("checkpoint.json"));
    cp["options"]["generations"] = 3.into();
    write_json(&c.join("checkpoint.json"), &cp);
    let seed = optimise(&c, &["--resume", "--seed", "4"]);
    assert_eq!(seed.code, 2, "{seed}");
    assert!(seed.stderr.contains("--seed"), "{seed}");
    let fewer = optimise(&c, &["--resume", "--generations", "0"]);
    assert_eq!(fewer.code, 2, "{fewer}");
    assert!(fewer.stderr.contains("--generations"), "{fewer}");
    let both = optimise(&c, &["--resume", "--force"]);
    assert_eq!(both.code, 2, "{both}");
    let r = optimise(&c, &["--resume"]);
    assert_eq!(r.code, 0, "{r}");
    assert!(r.stdout.contains("NSGA-II: 3 generations"), "{r}");
    for f in GA_FILES {
        assert!(bytes(&u.join(f)) == bytes(&c.join(f)), "{f}");
    }
    for d in [u, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The same run in two folders writes the same bytes (the checkpoint holds no path).
#[test]
fn identical_runs_in_two_folders_write_identical_files() {
    let (a, b) = (fresh("same-a"), fresh("same-b"));
    assert_eq!(optimise_ga(&a, 5, 8, 2, &[]).code, 0);
    assert_eq!(optimise_ga(&b, 5, 8, 2, &[]).code, 0);
    for f in GA_FILES {
        assert!(bytes(&a.join(f)) == bytes(&b.join(f)), "{f} differs");
    }
    let cp = String::from_utf8(bytes(&a.join("checkpoint.json"))).unwrap();
    assert!(!cp.contains(&s(&a)), "the checkpoint names its folder");
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The issue's reproduction as a user meets it: a forced run into an old run's folder killed
/// (SIGKILL) mid-run, then `--resume` alone: it ends on the uninterrupted run's files, and a
/// lock left by the killed process is taken over with a message.
#[test]
fn a_killed_run_resumes_to_the_uninterrupted_result() {
    let (r, u) = (fresh("killed-r"), fresh("killed-u"));
    assert_eq!(optimise_ga(&r, 2, 16, 1, &[]).code, 0);
    assert_eq!(optimise_ga(&u, 1, 16, 12, &[]).code, 0);
    let (file, out) = (paraffin(), s(&r));
    let g = ga(1, 16, 12);
    let mut args = vec!["optimise", &file, "--out", &out, "--quiet", "--force"];
    args.extend(g.iter().map(String::as_str));
    let mut child = Command::new(karman_bin())
        .args(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    loop {
        let started = r.join("checkpoint.json").exists()
            && std::fs::read(r.join("manifest.json"))
                .is_ok_and(|m| String::from_utf8_lossy(&m).contains("\"seed\": 1,"));
        let ended = child.try_wait().unwrap().is_some();
        if started || ended || t0.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let _ = child.kill();
    child.wait().unwrap();
    let locked = r.join("karman.lock").exists();
    let resumed = optimise(&r, &["--resume"]);
    assert_eq!(resumed.code, 0, "{resumed}");
    if locked {
        assert!(resumed.stderr.contains("stale lock"), "{resumed}");
    }
    for f in GA_FILES {
        assert!(bytes(&u.join(f)) == bytes(&r.join(f)), "{f}");
    }
    for d in [r, u] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// A folder locked by a live process is refused, naming the lock and its pid; a lock whose
/// process is dead is taken over with a message and released at the end.
#[test]
fn a_locked_folder_is_refused_and_a_stale_lock_taken_over() {
    let r = fresh("lock");
    let mut holder = Command::new("sleep").arg("30").spawn().unwrap();
    let pid = holder.id();
    std::fs::write(r.join("karman.lock"), format!("{pid}\n")).unwrap();
    let busy = optimise_ga(&r, 1, 8, 1, &[]);
    assert_eq!(busy.code, 2, "{busy}");
    assert!(
        busy.stderr.contains("karman.lock") && busy.stderr.contains(&pid.to_string()),
        "{busy}"
    );
    assert!(!r.join("manifest.json").exists());
    holder.kill().unwrap();
    holder.wait().unwrap();
    let took = optimise_ga(&r, 1, 8, 1, &[]);
    assert_eq!(took.code, 0, "{took}");
    assert!(
        took.stderr.contains("stale lock") && took.stderr.contains(&pid.to_string()),
        "{took}"
    );
    assert!(!r.join("karman.lock").exists(), "lock released");
    let _ = std::fs::remove_dir_all(r);
}

/// `refine` refuses payload targets that are not finite or outside the payload variable's
/// bounds, and SQP settings outside their ranges, naming the flag and the range, before any
/// work (today `--payloads nan` writes a refined.json of nulls).
#[test]
fn refine_checks_its_flags() {
    let r = fresh("refine-flags");
    assert_eq!(optimise_ga(&r, 2, 8, 1, &[]).code, 0);
    let (file, from) = (paraffin(), s(&r));
    let cases: [(&[&str], &str, &str); 8] = [
        (&["--payloads", "nan"], "--payloads", "[0, 25]"),
        (&["--payloads", "1e300"], "--payloads", "[0, 25]"),
        (&["--payloads", "5,-1"], "--payloads", "[0, 25]"),
        (
            &["--payloads", "10", "--tolerance", "0"],
            "--tolerance",
            "(0, ",
        ),
        (
            &["--payloads", "10", "--tolerance", "nan"],
            "--tolerance",
            "(0, ",
        ),
        (
            &["--payloads", "10", "--tolerance", "inf"],
            "--tolerance",
            "(0, ",
        ),
        (
            &["--payloads", "10", "--tolerance=-1e-6"],
            "--tolerance",
            "(0, ",
        ),
        (
            &["--payloads", "10", "--max-iterations", "0"],
            "--max-iterations",
            ">= 1",
        ),
    ];
    for (flags, flag, range) in cases {
        let mut args = vec!["refine", &file, "--from", &from];
        args.extend_from_slice(flags);
        let out = karman(&args);
        assert_eq!(out.code, 2, "{flags:?}: {out}");
        assert!(
            out.stderr.contains(flag) && out.stderr.contains(range),
            "{flags:?}: {out}"
        );
        assert!(!r.join("refined.json").exists(), "{flags:?}");
    }
    let _ = std::fs::remove_dir_all(r);
}

/// A second `refine` does not replace the folder's refined designs unless `--force`; every
/// CSV karman writes into the folder has unique column names (refined.csv had two
/// `burn_time`: the variable and the response).
#[test]
fn refine_keeps_refined_designs_unless_forced_and_csv_columns_are_unique() {
    let r = fresh("refine-keep");
    assert_eq!(optimise_ga(&r, 2, 8, 1, &[]).code, 0);
    let (file, from) = (paraffin(), s(&r));
    let refine = |extra: &[&str]| {
        let mut args = vec!["refine", &file, "--from", &from, "--max-iterations", "2"];
        args.extend_from_slice(extra);
        karman(&args)
    };
    let first = refine(&["--payloads", "10"]);
    assert_eq!(first.code, 0, "{first}");
    let ten = bytes(&r.join("refined.json"));
    let second = refine(&["--payloads", "12"]);
    assert_eq!(second.code, 2, "{second}");
    assert!(
        second.stderr.contains("refined.json") && second.stderr.contains("--force"),
        "{second}"
    );
    assert_eq!(bytes(&r.join("refined.json")), ten);
    let forced = refine(&["--payloads", "12", "--force"]);
    assert_eq!(forced.code, 0, "{forced}");
    let set = json(&r.join("refined.json"));
    assert_eq!(set["designs"][0]["seed"][0], 12.0, "{set}");
    // (issue 20 item 12) the refine summary and the run's report print statuses as words;
    // two SQP iterations end short of a certificate, so the uncertified statuses appear
    let report = karman(&["report", "constraints", &from]);
    assert_eq!(report.code, 0, "{report}");
    // (issue 23 section 1) after the raw rows, the ranked activity; two iterations refine
    // nothing, and that is said
    assert!(
        report
            .stdout
            .contains("no ranked activity: no design was refined or improved"),
        "{report}"
    );
    let report_md = String::from_utf8(bytes(&r.join("report.md"))).unwrap();
    for (what, text) in [
        ("refine", first.stdout.as_str()),
        ("refine --force", forced.stdout.as_str()),
        ("report", report.stdout.as_str()),
        ("report.md", report_md.as_str()),
    ] {
        for name in [
            "KeptSeed",
            "MaxIterations",
            "LineSearchFailure",
            "QpFailure",
            "EvaluationFailure",
            "InvalidInput",
        ] {
            assert!(!text.contains(name), "{what}: `{name}` in:\n{text}");
        }
    }
    for f in ["population.csv", "front.csv", "refined.csv"] {
        let text = String::from_utf8(bytes(&r.join(f))).unwrap();
        let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let mut seen = std::collections::HashSet::new();
        for c in &head {
            assert!(seen.insert(*c), "{f}: column `{c}` twice in {head:?}");
        }
    }
    let _ = std::fs::remove_dir_all(r);
}
