//! Paths shared by the cross-component tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The repository root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// `../shared` beside the repository (third-party data and PSS/E references).
pub fn shared_dir() -> PathBuf {
    std::env::var_os("GRIDSIM_SHARED_DIR").map(PathBuf::from).unwrap_or_else(|| repo_root().join("../shared"))
}

/// The ACTIVSg2000 case folder: `GRIDSIM_ACTIVSG2000_DIR`, else `../shared/cases/ACTIVSg2000`.
pub fn activsg2000_dir() -> PathBuf {
    std::env::var_os("GRIDSIM_ACTIVSG2000_DIR").map(PathBuf::from).unwrap_or_else(|| shared_dir().join("cases/ACTIVSg2000"))
}

/// Returns `path` if it exists. Otherwise the test is skipped with a message — except under CI
/// (`CI=true`), where missing reference data is a failure.
pub fn require_data(path: &Path, what: &str) -> Option<PathBuf> {
    if path.exists() {
        return Some(path.to_path_buf());
    }
    let msg = format!("{what} not found at {} (set GRIDSIM_ACTIVSG2000_DIR / GRIDSIM_SHARED_DIR)", path.display());
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("{msg}: required under CI");
    }
    eprintln!("SKIPPED: {msg}");
    None
}

/// Bus voltages stored in a RAW file's bus records (VM, VA), read independently of the engine's
/// reader: the first 9 comma-separated fields of each record up to the end of the bus section.
pub fn stored_bus_voltages(raw: &Path) -> Vec<(u32, f64, f64)> {
    let bytes = std::fs::read(raw).unwrap();
    let text: String = bytes.iter().map(|&b| b as char).collect();
    let mut out = Vec::new();
    for line in text.lines().skip(3) {
        let body = line.trim();
        if body.starts_with("0 ") || body == "0" || body.starts_with("0/") {
            break;
        }
        // Split on commas outside quotes.
        let mut fields = Vec::new();
        let (mut cur, mut quoted) = (String::new(), false);
        for c in body.chars() {
            match c {
                '\'' => quoted = !quoted,
                ',' if !quoted => fields.push(std::mem::take(&mut cur)),
                _ => cur.push(c),
            }
        }
        fields.push(cur);
        let num = |k: usize| fields[k].trim().parse::<f64>().unwrap();
        out.push((num(0) as u32, num(7), num(8)));
    }
    out
}
