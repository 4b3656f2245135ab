//! Replays the fuzz targets' kept inputs without a fuzzer: every file of `fuzz/regressions/<target>/`
//! (inputs that once crashed, hung or exhausted memory, kept after the fix) and of
//! `fuzz/seeds/<target>/`, and the project's own case files as the seeds `scripts/fuzz.sh` starts
//! from, through the same library functions the fuzz targets call (`gridsim::fuzzing`). Any
//! panic fails the test and names the input.

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => {
            rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != "README.md")).collect()
        }
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

/// The project's case files a target reads: its seeds from `cases/`.
fn case_seeds(target: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(repo().join("cases")) else { return out };
    for dir in rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()) {
        for f in files_in(&dir) {
            let name = f.file_name().unwrap().to_string_lossy().to_lowercase();
            let wanted = match target {
                "raw" => name.ends_with(".raw"),
                "dyr" => name.ends_with(".dyr"),
                "events" => name.ends_with(".events.toml"),
                "scenario" => name == "scenario.toml",
                _ => false,
            };
            if wanted {
                out.push(f);
            }
        }
    }
    out
}

#[test]
fn kept_fuzz_inputs_do_not_crash() {
    let mut replayed = 0;
    for &(target, run) in gridsim::fuzzing::TARGETS {
        let mut inputs = files_in(&repo().join("fuzz/regressions").join(target));
        inputs.extend(files_in(&repo().join("fuzz/seeds").join(target)));
        inputs.extend(case_seeds(target));
        assert!(!inputs.is_empty(), "no input for fuzz target {target}: fuzz/seeds/{target}/ or cases/ must give it some");
        for path in inputs {
            let data = std::fs::read(&path).unwrap();
            let r = std::panic::catch_unwind(|| run(&data));
            assert!(r.is_ok(), "fuzz target {target} panicked on {}", path.display());
            replayed += 1;
        }
    }
    println!("{replayed} inputs replayed");
}
