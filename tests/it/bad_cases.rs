//! Bad input: the corpus `tests/bad_cases/*.json` (malformed JSON, wrong
//! types, unknown and missing fields, every validated field of
//! docs/cases.md out of its range, errors that need the specimen), an output
//! directory that cannot be written, and missing or unreadable case files.
//!
//! `tests/bad_cases/EXPECTED.md` lists, for every corpus file, the JSON path
//! and a fragment of the reason its message must contain, and whether
//! `dem-run check` sees it. Every bad case must give exit 2, that message,
//! no panic, and write nothing.
//!
//! Errors that only show once the specimen exists (`check` does not prepare
//! it, so it says `ok` for them; `run` refuses them before any step and
//! before the output directory is created):
//! * a bond whose fracture energy is below its elastic energy at onset
//!   (`model.damage`, checked per bond in `Scene::assemble`);
//! * a stiff bond (`material.stiff_bonds`) whose law snaps back with
//!   `snap_back: refuse` (`material.stiff_bonds.factor`, also per bond);
//! * an element whose quasi-static mass scaling would exceed
//!   `solver.quasi_static.max_mass_factor` (known once the bonds are);
//! * an empty element set (`specimen.sets`, known once the centroids are);
//! * more short bonds than the specimen has eligible ones
//!   (`specimen.edits.short_bonds.count`, known once the bonds are);
//! * a `specimen_file` that exists but is not a specimen file, or was
//!   prepared from another `specimen` (`specimen_file`, read by `run` only).

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use common::{case, dem_run, prepare_case, root, write_case};

/// One row of EXPECTED.md: a message `  <path>: <reason>` must be printed.
#[derive(Debug)]
struct Expected {
    path: String,
    reason: String,
}

/// What EXPECTED.md says of one corpus file.
#[derive(Debug, Default)]
struct Entry {
    messages: Vec<Expected>,
    /// Whether `dem-run check` refuses it too (else it needs the specimen).
    check_catches: bool,
}

fn corpus_dir() -> PathBuf {
    root().join("tests").join("bad_cases")
}

/// The `*.json` files of the corpus, sorted.
fn corpus_files() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(corpus_dir())
        .expect("tests/bad_cases exists")
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".json"))
        .collect();
    files.sort();
    files
}

fn unquote(cell: &str) -> String {
    let c = cell.trim();
    c.strip_prefix('`')
        .and_then(|c| c.strip_suffix('`'))
        .unwrap_or(c)
        .to_string()
}

/// The table of EXPECTED.md: `| \`file\` | \`path\` | reason | yes/no | note |`.
fn table() -> BTreeMap<String, Entry> {
    let text = std::fs::read_to_string(corpus_dir().join("EXPECTED.md")).unwrap();
    let mut t: BTreeMap<String, Entry> = BTreeMap::new();
    for line in text.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').collect();
        assert_eq!(cells.len(), 7, "EXPECTED.md: a row has 5 cells: {line}");
        let file = unquote(cells[1]);
        let check_catches = match cells[4].trim() {
            "yes" => true,
            "no" => false,
            other => panic!("EXPECTED.md: check must be yes or no, got {other:?}: {line}"),
        };
        let e = t.entry(file.clone()).or_default();
        if !e.messages.is_empty() {
            assert_eq!(
                e.check_catches, check_catches,
                "EXPECTED.md: the rows of {file} disagree on check"
            );
        }
        e.check_catches = check_catches;
        e.messages.push(Expected {
            path: unquote(cells[2]),
            reason: cells[3].trim().to_string(),
        });
    }
    t
}

/// Whether stderr has the message: a line `  <path>: ...<reason>...` (the
/// report of an invalid case), or `error: cannot read ...<reason>` for `-`.
fn has_message(stderr: &str, e: &Expected) -> bool {
    stderr.lines().any(|l| {
        if e.path == "-" {
            return l.starts_with("error: cannot read ") && l.contains(&e.reason);
        }
        let Some(l) = l.strip_prefix("  ") else {
            return false;
        };
        let rest = match e.path.strip_suffix("...") {
            Some(prefix) => l
                .strip_prefix(prefix)
                .and_then(|r| r.split_once(": ").map(|(_, r)| r)),
            None => l
                .strip_prefix(e.path.as_str())
                .and_then(|r| r.strip_prefix(": ")),
        };
        rest.is_some_and(|r| r.contains(&e.reason))
    })
}

/// What is wrong with the output of a refused bad case (empty: nothing).
fn refusal_problems(o: &Output, entry: &Entry) -> Vec<String> {
    let stderr = String::from_utf8_lossy(&o.stderr);
    let mut p = Vec::new();
    if o.status.code() != Some(2) {
        p.push(format!("exit {:?}, expected 2", o.status.code()));
    }
    if stderr.contains("panicked") {
        p.push("it panicked".into());
    }
    if !o.stdout.is_empty() {
        p.push(format!(
            "stdout is not empty: {}",
            String::from_utf8_lossy(&o.stdout)
        ));
    }
    for e in &entry.messages {
        if !has_message(&stderr, e) {
            p.push(format!("no message `{}: ...{}...`", e.path, e.reason));
        }
    }
    if !p.is_empty() {
        p.push(format!("stderr was:\n{stderr}"));
    }
    p
}

/// Every file of the directory, recursively, with its size.
fn listing(dir: &Path) -> Vec<(PathBuf, u64)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let md = e.metadata().unwrap();
        if md.is_dir() {
            v.extend(listing(&e.path()));
        } else {
            v.push((e.path(), md.len()));
        }
    }
    v.sort();
    v
}

fn fail_if_any(failures: Vec<String>, what: &str, n: usize) {
    assert!(
        failures.is_empty(),
        "{} of {n} bad cases failed {what}:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
fn the_table_lists_every_corpus_file() {
    let files = corpus_files();
    let t = table();
    assert!(files.len() >= 40, "only {} corpus files", files.len());
    for f in &files {
        assert!(t.contains_key(f), "{f} is not in EXPECTED.md");
    }
    for (f, e) in &t {
        assert!(
            files.contains(f),
            "EXPECTED.md names {f}, which is not in the corpus"
        );
        for m in &e.messages {
            assert!(
                !m.path.is_empty() && !m.reason.is_empty(),
                "EXPECTED.md: {f} has an empty path or reason"
            );
        }
    }
    // The classes of the issue are all there.
    for class in [
        "syntax_",
        "type_",
        "unknown_",
        "missing_",
        "material_e_mu_",
        "material_nu_",
        "damage_eps_ei_",
        "damage_g_fi_below_bond_elastic_energy",
        "damage_alpha_",
        "notch_deeper_than_half_width",
        "notch_wider_than_height",
        "packing_zero_elements",
        "loading_path_empty",
        "loading_strain_target_repeated",
    ] {
        assert!(
            files.iter().any(|f| f.starts_with(class)),
            "no corpus file for {class}"
        );
    }
}

#[test]
fn every_bad_case_is_refused_by_check_with_its_path_and_reason() {
    let t = table();
    let mut failures = Vec::new();
    for f in corpus_files() {
        let Some(entry) = t.get(&f) else {
            failures.push(format!("{f}: not in EXPECTED.md"));
            continue;
        };
        let path = corpus_dir().join(&f);
        let o = dem_run(&["check", path.to_str().unwrap()]);
        let problems = if entry.check_catches {
            refusal_problems(&o, entry)
        } else {
            // Needs the specimen: `check` cannot see it (yet). If it learns
            // to, set the check column of EXPECTED.md to yes.
            let stdout = String::from_utf8_lossy(&o.stdout);
            if o.status.code() == Some(0) && stdout.contains(": ok") {
                vec![]
            } else {
                vec![format!(
                    "check was expected to pass it (needs the specimen), got exit {:?}; \
                     if check now catches it, set `check` to yes in EXPECTED.md\nstderr:\n{}",
                    o.status.code(),
                    String::from_utf8_lossy(&o.stderr)
                )]
            }
        };
        if !problems.is_empty() {
            failures.push(format!("check {f}:\n  {}", problems.join("\n  ")));
        }
    }
    fail_if_any(failures, "dem-run check", t.len());
}

#[test]
fn every_bad_case_is_refused_by_run_as_by_check_and_nothing_is_written() {
    let t = table();
    let before = listing(&corpus_dir());
    let mut failures = Vec::new();
    for f in corpus_files() {
        let Some(entry) = t.get(&f) else {
            failures.push(format!("{f}: not in EXPECTED.md"));
            continue;
        };
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        let path = corpus_dir().join(&f);
        let o = dem_run(&[
            "run",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        let mut problems = refusal_problems(&o, entry);
        if out.exists() {
            problems.push(format!("{} was created", out.display()));
        }
        if entry.check_catches {
            let c = dem_run(&["check", path.to_str().unwrap()]);
            if c.stderr != o.stderr {
                problems.push(format!(
                    "check and run disagree:\ncheck:\n{}run:\n{}",
                    String::from_utf8_lossy(&c.stderr),
                    String::from_utf8_lossy(&o.stderr)
                ));
            }
        }
        let left = listing(tmp.path());
        if !left.is_empty() {
            problems.push(format!("files were left behind: {left:?}"));
        }
        if !problems.is_empty() {
            failures.push(format!("run {f}:\n  {}", problems.join("\n  ")));
        }
    }
    assert_eq!(
        listing(&corpus_dir()),
        before,
        "a run wrote into tests/bad_cases (a specimen file?)"
    );
    fail_if_any(failures, "dem-run run", t.len());
}

/// `run` of a valid case with `--out`: exit 2, `--out: ...<reason>`, nothing written.
fn assert_out_refused(out: &Path, reason: &str) {
    let c = root().join("cases/small/elastic_tension.json");
    let o = dem_run(&[
        "run",
        c.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "--out {}: {err}", out.display());
    assert!(!err.contains("panicked"), "{err}");
    let e = Expected {
        path: "--out".into(),
        reason: reason.into(),
    };
    assert!(has_message(&err, &e), "no `--out: ...{reason}` in\n{err}");
}

#[test]
fn an_output_directory_under_a_regular_file_is_refused() {
    // Fails for root too, unlike permission bits.
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("file");
    std::fs::write(&file, "not a directory").unwrap();
    assert_out_refused(&file.join("out"), "is not a directory");
    assert_out_refused(&file.join("a").join("b"), "is not a directory");
    // The regular file itself as the output directory.
    assert_out_refused(&file, "is not a directory");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "not a directory");
    assert_eq!(listing(tmp.path()).len(), 1, "{:?}", listing(tmp.path()));
}

#[cfg(unix)]
#[test]
fn a_read_only_output_directory_is_refused() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let ro = tmp.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    // Root writes through permission bits: then only the regular-file test
    // above can refuse the directory.
    let writable = std::fs::write(ro.join("probe"), "").is_ok();
    if writable {
        eprintln!("skipped: running as root, a 0o555 directory is writable");
    } else {
        assert_out_refused(&ro.join("out"), "is not writable");
        assert!(std::fs::read_dir(&ro).unwrap().next().is_none());
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_missing_or_unreadable_case_file_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let missing = tmp.path().join("no_such_case.json");
    // A directory in place of the case file.
    let dir = tmp.path().join("a_directory.json");
    std::fs::create_dir(&dir).unwrap();
    for case_path in [&missing, &dir] {
        let p = case_path.to_str().unwrap();
        for args in [
            vec!["check", p],
            vec!["run", p, "--out", out.to_str().unwrap(), "--quiet"],
        ] {
            let o = dem_run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(!err.contains("panicked"), "{err}");
            assert!(
                err.contains(&format!("error: cannot read {p}: ")),
                "{args:?}: {err}"
            );
            assert!(!out.exists(), "{args:?} created the output directory");
        }
    }
}

#[test]
fn a_specimen_file_from_another_specimen_is_refused_by_run() {
    let tmp = tempfile::tempdir().unwrap();
    let mut c = case("small/elastic_tension.json");
    c["specimen_file"] = "specimen.bin".into();
    let a = write_case(tmp.path(), "a.json", &c);
    prepare_case(&a, &tmp.path().join("prepared"));
    assert!(tmp.path().join("specimen.bin").exists(), "no specimen file");
    // Same specimen file, another seed.
    c["specimen"]["packing"]["seed"] = 2.into();
    let b = write_case(tmp.path(), "b.json", &c);
    let out = tmp.path().join("out");
    let o = dem_run(&[
        "run",
        b.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let e = Expected {
        path: "specimen_file".into(),
        reason: "was prepared from another `specimen` description".into(),
    };
    assert!(has_message(&err, &e), "{err}");
    assert!(!out.exists());
    // `check` reads an existing specimen file and gives the same message.
    let o = dem_run(&["check", b.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(has_message(&String::from_utf8_lossy(&o.stderr), &e));
}

#[test]
fn messages_are_matched_by_path_and_reason_not_anywhere() {
    // The matcher itself: the path must start the line, the reason follow it.
    let err = "error: x is invalid (2 problem(s)):\n  material.nu_mu: Poisson ratio must be in (0, 0.5), got 0.7\n  loading.path: the loading path has no segment\n";
    let m = |path: &str, reason: &str| {
        has_message(
            err,
            &Expected {
                path: path.into(),
                reason: reason.into(),
            },
        )
    };
    assert!(m("material.nu_mu", "got 0.7"));
    assert!(m("loading.path", "no segment"));
    assert!(m("material...", "Poisson"));
    assert!(!m("material", "Poisson"));
    assert!(!m("material.nu_mu", "no segment"));
    assert!(!m("loading", "no segment"));
    assert!(!m("-", "Poisson"));
}
