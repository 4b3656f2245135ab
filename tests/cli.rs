//! End-to-end tests of the `gridsim` binary: `pf`, `info` and `convert`, their JSON and text output, exit
//! codes, and the error messages for bad input files; `health` against the real gridsim-server.
//!
//! Exit codes: 0 success, 1 power flow did not converge (a result, not a failure), 2 bad input.
//! A panic would be 101, which every test here rules out.

use crate::common;
use crate::server_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// Helpers

fn gridsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gridsim"))
        .args(args)
        .current_dir(common::repo_root())
        .env_remove("RUST_LOG")
        .output()
        .expect("cannot start the gridsim binary")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts the exit code, showing both streams when it differs.
fn assert_code(o: &Output, code: i32, what: &str) {
    assert_eq!(o.status.code(), Some(code), "{what}: exit status {:?}\n--- stdout:\n{}\n--- stderr:\n{}", o.status, stdout(o), stderr(o));
    assert!(!stderr(o).contains("panicked"), "{what}: panic in stderr:\n{}", stderr(o));
}

fn ieee9_raw() -> PathBuf {
    common::repo_root().join("cases/ieee9/ieee9.raw")
}

fn ieee9_dyr() -> PathBuf {
    common::repo_root().join("cases/ieee9/ieee9.dyr")
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
}

/// A fresh, empty folder under the system temp dir, unique per process and call.
fn temp_dir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos();
    let dir =
        std::env::temp_dir().join(format!("gridsim-cli-{tag}-{}-{}-{nanos}", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A temp folder, removed when the test passes and kept for inspection when it fails.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        Self(temp_dir(tag))
    }
    /// Writes `text` to `name` in the folder and returns its path.
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        // Keep the files of a failed test for inspection.
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

/// Replaces exactly one occurrence of `from` (panics if it is absent or ambiguous, so that an
/// edit of the case file cannot silently turn a test into a no-op).
fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "'{from}' must occur exactly once");
    text.replacen(from, to, 1)
}

/// 1-based number of the line that contains `needle` (exactly one must).
fn line_of(text: &str, needle: &str) -> usize {
    let hits: Vec<usize> = text.lines().enumerate().filter(|(_, l)| l.contains(needle)).map(|(k, _)| k + 1).collect();
    assert_eq!(hits.len(), 1, "'{needle}' must occur on exactly one line");
    hits[0]
}

fn parse_json(text: &str, what: &str) -> Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{what}: not JSON ({e}):\n{text}"))
}

/// The pinned fields of the pf JSON, checked for presence and type.
fn check_pf_schema(doc: &Value) {
    assert!(doc["converged"].is_boolean(), "converged: {}", doc["converged"]);
    assert!(doc["iterations"].is_u64(), "iterations: {}", doc["iterations"]);
    assert!(doc["max_mismatch_mva"].is_f64(), "max_mismatch_mva: {}", doc["max_mismatch_mva"]);
    let buses = doc["buses"].as_array().expect("buses is an array");
    for b in buses {
        assert!(b["number"].is_u64(), "bus number: {b}");
        assert!(b["vm"].is_f64(), "bus vm: {b}");
        assert!(b["va_deg"].is_f64(), "bus va_deg: {b}");
    }
    let gens = doc["generators"].as_array().expect("generators is an array");
    for g in gens {
        assert!(g["bus"].is_u64(), "generator bus: {g}");
        assert!(g["id"].is_string(), "generator id: {g}");
        assert!(g["p_mw"].is_f64(), "generator p_mw: {g}");
        assert!(g["q_mvar"].is_f64(), "generator q_mvar: {g}");
    }
}

/// `bus,vm_pu,va_deg` rows of the textbook solution.
fn textbook_solution() -> Vec<(u64, f64, f64)> {
    read(&common::repo_root().join("cases/ieee9/textbook_solution.csv"))
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').map(str::trim).collect();
            (f[0].parse().unwrap(), f[1].parse().unwrap(), f[2].parse().unwrap())
        })
        .collect()
}

fn check_ieee9_solution(doc: &Value) {
    check_pf_schema(doc);
    assert_eq!(doc["converged"], Value::Bool(true));
    assert!(doc["max_mismatch_mva"].as_f64().unwrap() <= 1e-4, "{}", doc["max_mismatch_mva"]);
    let buses = doc["buses"].as_array().unwrap();
    let expected = textbook_solution();
    assert_eq!(expected.len(), 9);
    assert_eq!(buses.len(), 9, "one JSON entry per RAW bus");
    for (number, vm, va) in expected {
        let b = buses.iter().find(|b| b["number"].as_u64() == Some(number)).unwrap_or_else(|| panic!("bus {number} missing"));
        let (got_vm, got_va) = (b["vm"].as_f64().unwrap(), b["va_deg"].as_f64().unwrap());
        assert!((got_vm - vm).abs() <= 1e-3, "bus {number}: vm {got_vm} vs textbook {vm}");
        assert!((got_va - va).abs() <= 0.05, "bus {number}: va {got_va} vs textbook {va}");
    }
    // [AF] Fig. 2.19: 71.6 MW / 27.0 Mvar, 163 MW / 6.7 Mvar, 85 MW / -10.9 Mvar.
    let gens = doc["generators"].as_array().unwrap();
    assert_eq!(gens.len(), 3);
    for (bus, p, q) in [(1u64, 71.6, 27.0), (2, 163.0, 6.7), (3, 85.0, -10.9)] {
        let g = gens.iter().find(|g| g["bus"].as_u64() == Some(bus)).unwrap_or_else(|| panic!("generator at bus {bus} missing"));
        assert_eq!(g["id"], Value::String("1".into()), "{g}");
        let (gp, gq) = (g["p_mw"].as_f64().unwrap(), g["q_mvar"].as_f64().unwrap());
        assert!((gp - p).abs() <= 0.1, "generator {bus}: P {gp} vs {p}");
        assert!((gq - q).abs() <= 0.1, "generator {bus}: Q {gq} vs {q}");
    }
}

// ---------------------------------------------------------------------------------------------
// pf

#[test]
fn pf_ieee9_json_to_stdout_matches_textbook() {
    let raw = ieee9_raw();
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start", "--json", "-"]);
    assert_code(&o, 0, "pf ieee9 --json -");
    // All of stdout is the JSON document; the summary went to stderr.
    let doc = parse_json(&stdout(&o), "stdout of pf --json -");
    check_ieee9_solution(&doc);
    let err = stderr(&o);
    assert!(err.contains("converged") && err.contains("ieee9.raw"), "summary on stderr:\n{err}");
}

#[test]
fn pf_ieee9_json_to_file_prints_summary_on_stdout() {
    let dir = TempDir::new("pf-file");
    let target = dir.0.join("solution.json");
    let raw = ieee9_raw();
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start", "--json", path_str(&target)]);
    assert_code(&o, 0, "pf ieee9 --json FILE");
    let out = stdout(&o);
    assert!(out.contains("converged") && out.contains("iterations"), "summary on stdout:\n{out}");
    assert!(!out.trim_start().starts_with('{'), "no JSON on stdout in file mode:\n{out}");
    check_ieee9_solution(&parse_json(&read(&target), "JSON file"));
}

#[test]
fn pf_repeat_reports_best_and_median() {
    let raw = ieee9_raw();
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start", "--repeat", "4"]);
    assert_code(&o, 0, "pf --repeat 4");
    let out = stdout(&o);
    let ms = |key: &str| -> f64 {
        let rest = out.split(key).nth(1).unwrap_or_else(|| panic!("no '{key}' in the summary:\n{out}"));
        rest.trim_start().split(' ').next().unwrap().parse().unwrap_or_else(|e| panic!("{key}: {e}:\n{out}"))
    };
    let (best, median) = (ms("solve best"), ms("median"));
    assert!(best > 0.0 && best <= median, "best {best} ms, median {median} ms:\n{out}");
    assert!(out.contains("ms of 4"), "{out}");
    // One solve: one time.
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start"]);
    let out = stdout(&o);
    assert!(out.contains(", solve ") && !out.contains("median"), "{out}");
}

#[test]
fn simulate_help_describes_its_files_and_the_events_format() {
    let o = gridsim(&["simulate", "--help"]);
    assert_code(&o, 0, "simulate --help");
    let help = stdout(&o);
    // --raw and --dyr have help text, and the events file is described with an example that parses.
    for part in [
        "--raw <RAW>\n          PSS/E RAW file",
        "--dyr <DYR>\n          PSS/E DYR file",
        "[[event]]",
        "change_load",
        "trip_branch",
        "bus_fault",
        "set_vref",
    ] {
        assert!(help.contains(part), "'{part}' missing from simulate --help:\n{help}");
    }
    let example: String = help
        .split("Example")
        .nth(1)
        .expect("an example")
        .lines()
        .skip(1)
        .take_while(|l| l.trim().is_empty() || l.trim_start().starts_with(['[', 't', 'k', 'b', 'x', 'd']))
        .map(|l| format!("{}\n", l.trim()))
        .collect();
    let dir = TempDir::new("events-help");
    let events = dir.write("example.events.toml", &example);
    let o = gridsim(&[
        "simulate",
        "--raw",
        path_str(&ieee9_raw()),
        "--dyr",
        path_str(&ieee9_dyr()),
        "--events",
        path_str(&events),
        "--t-end",
        "5.1",
    ]);
    assert_code(&o, 0, &format!("the help's events example:\n{example}"));
}

#[test]
fn pf_ieee9_from_stored_voltages_converges_at_once() {
    // The RAW holds the solved voltages: starting from them the case is solved in at most one step.
    let raw = ieee9_raw();
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--json", "-"]);
    assert_code(&o, 0, "pf ieee9 (stored start)");
    let doc = parse_json(&stdout(&o), "stdout");
    check_ieee9_solution(&doc);
    assert!(doc["iterations"].as_u64().unwrap() <= 2, "iterations {}", doc["iterations"]);
}

#[test]
fn pf_activsg2000_flat_start() {
    let dir = common::activsg2000_dir();
    let Some(raw) = common::require_data(&dir.join("ACTIVSg2000.RAW"), "ACTIVSg2000 RAW") else { return };
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start", "--json", "-"]);
    assert_code(&o, 0, "pf ACTIVSg2000");
    let doc = parse_json(&stdout(&o), "stdout of pf --json -");
    check_pf_schema(&doc);
    assert_eq!(doc["converged"], Value::Bool(true));
    let buses = doc["buses"].as_array().unwrap();
    assert_eq!(buses.len(), 2000);
    // Exactly the RAW's bus numbers (no three-winding star points, no duplicates).
    let mut got: Vec<u64> = buses.iter().map(|b| b["number"].as_u64().unwrap()).collect();
    got.sort_unstable();
    let mut want: Vec<u64> = common::stored_bus_voltages(&raw).iter().map(|&(n, _, _)| n as u64).collect();
    want.sort_unstable();
    assert_eq!(got, want);
    for b in buses {
        let vm = b["vm"].as_f64().unwrap();
        assert!((0.8..1.2).contains(&vm), "implausible solved voltage {b}");
    }
    assert_eq!(doc["generators"].as_array().unwrap().len(), 544);
}

#[test]
fn pf_non_convergence_is_a_result_not_a_panic() {
    // The 9-bus case with every load multiplied by 20 has no solution.
    let text = read(&ieee9_raw());
    let text = replace_once(&text, "   125.000,    50.000,", "  2500.000,  1000.000,");
    let text = replace_once(&text, "    90.000,    30.000,", "  1800.000,   600.000,");
    let text = replace_once(&text, "   100.000,    35.000,", "  2000.000,   700.000,");
    let dir = TempDir::new("pf-heavy");
    let raw = dir.write("heavy.raw", &text);

    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start", "--json", "-"]);
    assert_code(&o, 1, "pf of an unsolvable case");
    let doc = parse_json(&stdout(&o), "stdout of a non-converged pf");
    check_pf_schema(&doc);
    assert_eq!(doc["converged"], Value::Bool(false));
    let message = doc["message"].as_str().unwrap_or_else(|| panic!("a message is expected: {}", doc["message"]));
    assert!(!message.trim().is_empty());
    assert!(stderr(&o).contains("NOT converged"), "summary:\n{}", stderr(&o));

    // Same in file mode: exit 1, the file is still written.
    let target = dir.0.join("heavy.json");
    let o = gridsim(&["pf", "--raw", path_str(&raw), "--flat-start", "--json", path_str(&target)]);
    assert_code(&o, 1, "pf of an unsolvable case, JSON to a file");
    assert_eq!(parse_json(&read(&target), "JSON file")["converged"], Value::Bool(false));
    assert!(stdout(&o).contains("NOT converged"), "summary:\n{}", stdout(&o));
}

// ---------------------------------------------------------------------------------------------
// info

/// The tokens after `key` on the first stdout line that starts (after blanks) with `key`.
fn info_value(out: &str, key: &str) -> String {
    out.lines()
        .map(str::trim_start)
        .find_map(|l| l.strip_prefix(key).filter(|rest| rest.starts_with(' ') || rest.starts_with(':')))
        .map(|rest| rest.trim_start_matches(':').trim().to_string())
        .unwrap_or_else(|| panic!("no line '{key} ...' in:\n{out}"))
}

#[test]
fn info_ieee9_counts() {
    let (raw, dyr) = (ieee9_raw(), ieee9_dyr());
    let o = gridsim(&["info", "--raw", path_str(&raw), "--dyr", path_str(&dyr)]);
    assert_code(&o, 0, "info ieee9");
    let out = stdout(&o);
    assert!(info_value(&out, "buses").starts_with("9 "), "{out}");
    assert_eq!(info_value(&out, "generators"), "3");
    assert_eq!(info_value(&out, "loads"), "3");
    assert_eq!(info_value(&out, "lines"), "6");
    assert_eq!(info_value(&out, "2-winding transf."), "3");
    assert_eq!(info_value(&out, "GENSAL"), "1");
    assert_eq!(info_value(&out, "GENROU"), "2");
    assert_eq!(info_value(&out, "IEEET1"), "3");
    assert_eq!(info_value(&out, "IEESGO"), "3");
    assert_eq!(info_value(&out, "in-service generators without a machine model"), "0");
}

#[test]
fn info_ieee9_without_dyr() {
    let raw = ieee9_raw();
    let o = gridsim(&["info", "--raw", path_str(&raw)]);
    assert_code(&o, 0, "info ieee9 (RAW only)");
    let out = stdout(&o);
    assert!(out.contains("revision 33"), "{out}");
    assert_eq!(info_value(&out, "generators"), "3");
    assert!(!out.contains("GENROU"), "{out}");
}

#[test]
fn info_activsg2000_counts() {
    let dir = common::activsg2000_dir();
    let Some(raw) = common::require_data(&dir.join("ACTIVSg2000.RAW"), "ACTIVSg2000 RAW") else { return };
    let Some(dyr) = common::require_data(&dir.join("ACTIVSg2000.dyr"), "ACTIVSg2000 DYR") else { return };
    let o = gridsim(&["info", "--raw", path_str(&raw), "--dyr", path_str(&dyr)]);
    assert_code(&o, 0, "info ACTIVSg2000");
    let out = stdout(&o);
    assert!(info_value(&out, "buses").starts_with("2000 "), "{out}");
    assert_eq!(info_value(&out, "generators"), "544 (432 in service)");
    assert_eq!(info_value(&out, "GENROU"), "410");
    assert_eq!(info_value(&out, "GGOV1"), "367");
    assert_eq!(info_value(&out, "in-service generators without a machine model"), "98");
}

/// `--dyr` is repeatable as in `simulate`: the 9-bus DYR split in two files gives the counts of
/// the whole file (per file and in all); a second file that gives a machine a second exciter is
/// an error naming both files' lines.
#[test]
fn info_counts_over_several_dyr_files() {
    let dir = TempDir::new("info-dyrs");
    let whole = read(&ieee9_dyr());
    let exciter_of_gen3 = "     3 'IEEET1' 1    0.0000       20.000       0.20000       5.0000      -5.0000\n     1.0000       0.31400      0.63000E-01  0.35000      0.0000       1.5000\n     0.40180E-01  2.5000       0.19028    /\n";
    assert!(whole.contains(exciter_of_gen3));
    let first = dir.write("machines.dyr", &whole.replacen(exciter_of_gen3, "", 1));
    let second = dir.write("exciter3.dyr", exciter_of_gen3);
    let o = gridsim(&["info", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&first), "--dyr", path_str(&second)]);
    assert_code(&o, 0, "info with two DYR files");
    let out = stdout(&o);
    assert!(out.contains(&format!("{}: 8 dynamic records", first.display())), "{out}");
    assert!(out.contains(&format!("{}: 1 dynamic records", second.display())), "{out}");
    assert_eq!(info_value(&out, "all 2 DYR files"), "9 dynamic records");
    assert_eq!(info_value(&out, "IEEET1"), "3");
    assert_eq!(info_value(&out, "GENROU"), "2");
    assert_eq!(info_value(&out, "in-service generators without a machine model"), "0");
    // The whole file and then its gen-3 exciter again: a second exciter for 3 '1'.
    let line = line_of(&whole, "     3 'IEEET1'");
    let err = expect_input_error(
        &["info", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&ieee9_dyr()), "--dyr", path_str(&second)],
        "a second exciter",
    );
    assert_mentions(&err, &[&format!("{}:1:", second.display()), &format!("{}:{line}", ieee9_dyr().display()), "IEEET1"]);
}

#[test]
fn info_activsg2000_with_its_renewables() {
    let dir = common::activsg2000_dir();
    let Some(raw) = common::require_data(&dir.join("ACTIVSg2000.RAW"), "ACTIVSg2000 RAW") else { return };
    let Some(dyr) = common::require_data(&dir.join("ACTIVSg2000.dyr"), "ACTIVSg2000 DYR") else { return };
    let renewables = common::repo_root().join("cases/ACTIVSg2000/renewables.dyr");
    let o = gridsim(&["info", "--raw", path_str(&raw), "--dyr", path_str(&dyr), "--dyr", path_str(&renewables)]);
    assert_code(&o, 0, "info ACTIVSg2000 with renewables.dyr");
    let out = stdout(&o);
    // 98 units, each REGCA1 + REECA1 (81 wind) or REECB1 (17 solar) + REPCA1: 294 records.
    assert!(out.contains(&format!("{}: 294 dynamic records", renewables.display())), "{out}");
    assert_eq!(info_value(&out, "REGCA1"), "98");
    assert_eq!(info_value(&out, "REECA1"), "81");
    assert_eq!(info_value(&out, "REECB1"), "17");
    assert_eq!(info_value(&out, "REPCA1"), "98");
    assert_eq!(info_value(&out, "GENROU"), "410");
    assert_eq!(info_value(&out, "in-service generators without a machine model"), "0");
}

// ---------------------------------------------------------------------------------------------
// Bad input: exit 2, and stderr names file:line, the record type and the field.

/// Runs `gridsim args`, expects exit 2 and returns stderr.
fn expect_input_error(args: &[&str], what: &str) -> String {
    let o = gridsim(args);
    assert_code(&o, 2, what);
    let err = stderr(&o);
    assert!(err.starts_with("error: "), "{what}: {err}");
    err
}

/// `name:line:` as the messages print it (the file name; the folder may or may not be shown).
fn at(path: &Path, line: usize) -> String {
    format!("{}:{line}:", path.file_name().unwrap().to_str().unwrap())
}

fn assert_mentions(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "'{p}' missing in: {err}");
    }
}

/// Writes an edited RAW into a fresh temp folder; returns the folder (keep it alive) and the path.
fn bad_raw(tag: &str, text: &str) -> (TempDir, PathBuf) {
    let dir = TempDir::new(tag);
    let p = dir.write(&format!("{tag}.raw"), text);
    (dir, p)
}

fn pf_error(raw: &Path, what: &str) -> String {
    expect_input_error(&["pf", "--raw", path_str(raw)], what)
}

#[test]
fn bad_raw_non_numeric_branch_field() {
    let text =
        replace_once(&read(&ieee9_raw()), "     4,     6,'1 ', 1.70000E-2, 9.20000E-2", "     4,     6,'1 ', 1.70000E-2, 9.2x000E-2");
    let line = line_of(&text, "9.2x000E-2");
    let (_d, raw) = bad_raw("nonnumeric", &text);
    let err = pf_error(&raw, "non-numeric branch field");
    assert_mentions(&err, &[&at(&raw, line), "branch record", "field X", "9.2x000E-2"]);
}

#[test]
fn bad_raw_branch_to_unknown_bus() {
    let text = replace_once(&read(&ieee9_raw()), "     6,     9,'1 '", "     6,    99,'1 '");
    let line = line_of(&text, "     6,    99,'1 '");
    let (_d, raw) = bad_raw("unknownbus", &text);
    let err = pf_error(&raw, "branch to an unknown bus");
    assert_mentions(&err, &[&at(&raw, line), "branch record", "field J", "bus 99"]);
}

#[test]
fn bad_raw_duplicate_bus_number() {
    let text = replace_once(&read(&ieee9_raw()), "     5,'BUS 5'", "     4,'BUS 5'");
    let line = line_of(&text, "'BUS 5'");
    let first = line_of(&text, "'BUS 4'");
    let (_d, raw) = bad_raw("duplicatebus", &text);
    let err = pf_error(&raw, "duplicate bus number");
    assert_mentions(&err, &[&at(&raw, line), "bus record", "field I", "bus 4", &format!("line {first}")]);
}

#[test]
fn bad_raw_truncated_in_generator_section() {
    // Keep the file up to and including the first generator record, cutting the second one in half.
    let full = read(&ieee9_raw());
    let second = full.find("     2,'1 ',   163.000").expect("second generator record");
    let text = format!("{}     2,'1 ',   163.0", &full[..second]);
    let last_line = text.lines().count();
    let (_d, raw) = bad_raw("truncated", &text);
    let err = pf_error(&raw, "truncated file");
    assert_mentions(&err, &[&at(&raw, last_line), "generator", "ends inside"]);
}

#[test]
fn bad_raw_no_swing_bus() {
    let text = replace_once(&read(&ieee9_raw()), "     1,'BUS 1',  16.5000,3,", "     1,'BUS 1',  16.5000,2,");
    let line = line_of(&text, "'BUS 1'");
    let (_d, raw) = bad_raw("noswing", &text);
    let err = pf_error(&raw, "no swing bus");
    assert_mentions(&err, &[&at(&raw, line), "bus record", "IDE", "no swing bus"]);
}

#[test]
fn bad_raw_missing_file() {
    let dir = TempDir::new("missing");
    let raw = dir.0.join("does-not-exist.raw");
    let err = pf_error(&raw, "missing RAW file");
    assert_mentions(&err, &[&raw.display().to_string(), "cannot read"]);
    let dyr = dir.0.join("does-not-exist.dyr");
    let err = expect_input_error(&["info", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&dyr)], "missing DYR file");
    assert_mentions(&err, &[&dyr.display().to_string()]);
}

#[test]
fn bad_dyr_unknown_model_fails_unless_skipped() {
    let text = read(&ieee9_dyr());
    let first_exciter = line_of(&text, "     1 'IEEET1'");
    let text = text.replace("'IEEET1'", "'XYZEXC'");
    let dir = TempDir::new("unknownmodel");
    let dyr = dir.write("unknown.dyr", &text);
    let raw = ieee9_raw();

    let err = expect_input_error(&["info", "--raw", path_str(&raw), "--dyr", path_str(&dyr)], "unknown DYR model");
    // The DYR's path (not only its name), the model, and how to go on without it.
    assert_mentions(&err, &[&format!("{}:{first_exciter}:", dyr.display()), "XYZEXC", "--skip-unknown-models"]);
    assert!(!err.contains("did you mean"), "XYZEXC is no typo of a known model: {err}");
    // A typo of a known model name gets the nearest one.
    let typo = dir.write("typo.dyr", &read(&ieee9_dyr()).replacen("'IEEET1'", "'IEET1'", 1));
    let err =
        expect_input_error(&["simulate", "--raw", path_str(&raw), "--dyr", path_str(&typo), "--t-end", "0"], "typo in a DYR model name");
    assert_mentions(&err, &[&format!("{}:{first_exciter}:", typo.display()), "'IEET1'", "did you mean 'IEEET1'?", "--skip-unknown-models"]);

    let o = gridsim(&["info", "--raw", path_str(&raw), "--dyr", path_str(&dyr), "--skip-unknown-models"]);
    assert_code(&o, 0, "unknown DYR model with --skip-unknown-models");
    let out = stdout(&o);
    let skipped: Vec<&str> = out.lines().filter(|l| l.contains("skipped") && l.contains("XYZEXC")).collect();
    assert_eq!(skipped.len(), 3, "three skipped exciter records reported:\n{out}");
    assert!(skipped[0].contains(&format!("unknown.dyr:{first_exciter}")), "{}", skipped[0]);
    assert_eq!(info_value(&out, "GENROU"), "2");
    assert_eq!(info_value(&out, "IEESGO"), "3");
    assert!(!out.lines().any(|l| l.trim_start().starts_with("IEEET1")), "{out}");
}

#[test]
fn bad_dyr_wrong_value_count() {
    // One value too many in the GENSAL record (12 CONs expected).
    let text = replace_once(&read(&ieee9_dyr()), "     0.38000    /\n     2 'GENROU'", "     0.38000  0.5  /\n     2 'GENROU'");
    let line = line_of(&text, "'GENSAL'");
    let dir = TempDir::new("dyrcount");
    let dyr = dir.write("count.dyr", &text);
    let err = expect_input_error(&["info", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&dyr)], "DYR value count");
    assert_mentions(&err, &[&at(&dyr, line), "GENSAL", "expected 12", "found 13"]);
}

#[test]
fn bad_dyr_machine_not_in_raw() {
    let text = replace_once(&read(&ieee9_dyr()), "     2 'GENROU' 1 ", "     2 'GENROU' 7 ");
    let line = line_of(&text, "'GENROU' 7");
    let dir = TempDir::new("dyrmachine");
    let dyr = dir.write("machine.dyr", &text);
    let err = expect_input_error(&["info", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&dyr)], "DYR machine not in RAW");
    assert_mentions(&err, &[&at(&dyr, line), "GENROU", "bus 2", "7"]);
}

/// The IEEE 9-bus DYR split in two: the machine records, then everything else (exciters and
/// governors), each keeping its own lines.
fn ieee9_dyr_split() -> (String, String) {
    let text = read(&ieee9_dyr());
    let records: Vec<&str> = text.split_inclusive('/').collect();
    let is_machine = |r: &str| r.contains("'GENSAL'") || r.contains("'GENROU'");
    let machines: String = records.iter().filter(|r| is_machine(r)).copied().collect();
    let controls: String = records.iter().filter(|r| !is_machine(r)).copied().collect();
    assert!(machines.matches('/').count() == 3 && controls.matches('/').count() >= 6, "split of ieee9.dyr");
    (machines, controls)
}

fn simulate_csv(dyrs: &[&Path], events: &Path, out: &Path) -> Output {
    let raw = ieee9_raw();
    let mut args = vec!["simulate", "--raw", path_str(&raw)];
    for d in dyrs {
        args.extend(["--dyr", path_str(d)]);
    }
    args.extend(["--events", path_str(events), "--t-end", "2", "--channel", "vm:5", "--channel", "efd:2:1", "--out", path_str(out)]);
    gridsim(&args)
}

#[test]
fn simulate_with_two_dyr_files_adds_the_second_files_records() {
    let dir = TempDir::new("twodyr");
    let (machines, controls) = ieee9_dyr_split();
    let a = dir.write("machines.dyr", &machines);
    let b = dir.write("controls.dyr", &controls);
    let events = dir.write("events.toml", "[[event]]\ntime = 0.5\nkind = \"change_load\"\nbus = 5\ndelta_q_mvar = 90.0\n");
    let (one, two, only_a) = (dir.0.join("one.csv"), dir.0.join("two.csv"), dir.0.join("a.csv"));
    assert_code(&simulate_csv(&[&ieee9_dyr()], &events, &one), 0, "simulate with ieee9.dyr");
    assert_code(&simulate_csv(&[&a, &b], &events, &two), 0, "simulate --dyr machines --dyr controls");
    assert_code(&simulate_csv(&[&a], &events, &only_a), 0, "simulate with the machines only");
    // The two halves give the same run as the whole file; the first half alone does not (no
    // AVR acts on the load step).
    assert_eq!(read(&one), read(&two), "split DYR differs from the whole file");
    assert_ne!(read(&one), read(&only_a), "the second DYR file had no effect");
}

#[test]
fn simulate_with_a_model_in_two_dyr_files_names_both() {
    let dir = TempDir::new("dupdyr");
    let (machines, controls) = ieee9_dyr_split();
    // The second file gives machine 2 a machine model again (its GENROU record, unchanged).
    let genrou2 = read(&ieee9_dyr()).split_inclusive('/').find(|r| r.contains("2 'GENROU'")).unwrap().to_string();
    let first_line = line_of(&machines, "2 'GENROU'");
    let second = format!("{controls}\n{}", genrou2.trim_start_matches('\n'));
    let dup_line = line_of(&second, "2 'GENROU'");
    let a = dir.write("machines.dyr", &machines);
    let b = dir.write("more.dyr", &second);
    let err = expect_input_error(
        &["simulate", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&a), "--dyr", path_str(&b), "--t-end", "0"],
        "duplicate model across DYR files",
    );
    assert_mentions(&err, &[&at(&b, dup_line), "GENROU", "bus 2", &format!("{}:{first_line}", a.display())]);
    // Within one file the message stays as it was: the first record's line only.
    let one = dir.write("one.dyr", &format!("{machines}\n{}", genrou2.trim_start_matches('\n')));
    let err = expect_input_error(
        &["simulate", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&one), "--t-end", "0"],
        "duplicate model in one file",
    );
    assert_mentions(&err, &[&format!("(line {first_line})")]);
}

#[test]
fn simulate_errors_and_warnings_of_a_later_dyr_file_name_it() {
    let dir = TempDir::new("laterdyr");
    let (machines, controls) = ieee9_dyr_split();
    let a = dir.write("machines.dyr", &machines);
    let raw = ieee9_raw();
    // A record for a generator the RAW does not have, in the second file.
    let bad = replace_once(&controls, "     2 'IEEET1' 1 ", "     2 'IEEET1' 7 ");
    let line = line_of(&bad, "'IEEET1' 7");
    let b = dir.write("bad.dyr", &bad);
    let err = expect_input_error(
        &["simulate", "--raw", path_str(&raw), "--dyr", path_str(&a), "--dyr", path_str(&b), "--t-end", "0"],
        "unknown machine in the second DYR",
    );
    assert_mentions(&err, &[&at(&b, line), "IEEET1", "bus 2"]);
    // A skipped unknown model in the second file is reported with that file's name and line.
    let unknown = replace_once(&controls, "     3 'IEEET1' 1 ", "     3 'XYZEXC' 1 ");
    let line = line_of(&unknown, "'XYZEXC'");
    let c = dir.write("unknown.dyr", &unknown);
    let o = gridsim(&[
        "simulate",
        "--raw",
        path_str(&raw),
        "--dyr",
        path_str(&a),
        "--dyr",
        path_str(&c),
        "--t-end",
        "0",
        "--skip-unknown-models",
        "--channel",
        "vm:5",
    ]);
    assert_code(&o, 0, "skip unknown model in the second DYR");
    assert_mentions(&stderr(&o), &[&format!("{}:{line}: skipped unknown model XYZEXC", c.display())]);
}

// ---------------------------------------------------------------------------------------------
// simulate

#[test]
fn simulate_ieee9_writes_the_requested_channels_every_step() {
    let dir = TempDir::new("sim");
    let events = dir.write(
        "events.toml",
        "[[event]]\ntime = 1.0\nkind = \"change_load\"\nbus = 5\ndelta_q_mvar = 90.0\n\n[[event]]\ntime = 1.5\nkind = \"set_vref\"\nbus = 2\nid = \"1\"\nvalue = 1.2\n",
    );
    let out = dir.0.join("out.csv");
    let o = gridsim(&[
        "simulate",
        "--raw",
        path_str(&ieee9_raw()),
        "--dyr",
        path_str(&ieee9_dyr()),
        "--events",
        path_str(&events),
        "--t-end",
        "2",
        "--channel",
        "vm:5",
        "--channel",
        "angle:2:1",
        "--channel",
        "efd:2:1",
        "--channel",
        "flow_p:4:5:1",
        "--out",
        path_str(&out),
    ]);
    assert_code(&o, 0, "simulate");
    let csv = read(&out);
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "time,vm:5,angle:2:1,efd:2:1,flow_p:4:5:1");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 241, "t = 0 and one row per 1/120 s step to 2 s");
    assert!((rows[240][0] - 2.0).abs() < 1e-6);
    // Before the load step the voltage is the power-flow value; after it, it sags.
    assert!((rows[100][1] - 0.9956).abs() < 1e-3, "{}", rows[100][1]);
    assert!(rows[150][1] < rows[100][1] - 0.02);
    // The Vref step drives the field voltage up.
    assert!(rows[240][3] > rows[170][3] + 0.1, "EFD {} -> {}", rows[170][3], rows[240][3]);
    // Power flows from bus 4 into line 4-5 (textbook: about 40.9 MW).
    assert!((rows[0][4] - 40.9).abs() < 0.5, "flow {}", rows[0][4]);
}

#[test]
fn simulate_digits_sets_the_channel_decimals() {
    let dir = TempDir::new("sim-digits");
    let (raw, dyr) = (ieee9_raw(), ieee9_dyr());
    let run = |digits: Option<&str>, name: &str| {
        let out = dir.0.join(name);
        let mut args = vec!["simulate", "--raw", path_str(&raw), "--dyr", path_str(&dyr), "--t-end", "0.05"];
        args.extend(["--channel", "vm:5", "--channel", "angle:2:1", "--out", path_str(&out)]);
        if let Some(d) = digits {
            args.extend(["--digits", d]);
        }
        assert_code(&gridsim(&args), 0, name);
        read(&out).lines().skip(1).map(|l| l.split(',').map(str::to_owned).collect::<Vec<_>>()).collect::<Vec<_>>()
    };
    let decimals = |field: &str| field.split_once('.').map_or(0, |(_, d)| d.len());
    // Default 8 decimals; the time column keeps its 6.
    let default = run(None, "default.csv");
    assert!(default.iter().all(|r| decimals(&r[0]) == 6 && r[1..].iter().all(|f| decimals(f) == 8)), "{:?}", default[0]);
    // 17 decimals: the same values to the rounding of the shorter ones, and each f64 exact
    // enough to tell two runs apart bit for bit (|x| < 1e3 here).
    let exact = run(Some("17"), "exact.csv");
    assert_eq!(exact.len(), default.len());
    for (a, b) in exact.iter().zip(&default) {
        for (x, y) in a[1..].iter().zip(&b[1..]) {
            assert_eq!(decimals(x), 17);
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((x - y).abs() <= 5e-9, "{x} vs {y}");
        }
    }
    assert!(decimals(&run(Some("0"), "none.csv")[0][1]) == 0);
    // Out of range: refused by the argument parser, naming the flag.
    let o = gridsim(&["simulate", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&ieee9_dyr()), "--digits", "18"]);
    assert_code(&o, 2, "--digits 18");
    assert_mentions(&stderr(&o), &["--digits", "18"]);
}

#[test]
fn simulate_refuses_unknown_channels_before_simulating() {
    for (spec, part) in [
        ("vm:77", "bus 77"),
        ("angle:5:1", "no in-service generator"),
        ("speed:2:9", "no in-service generator"),
        ("flow_p:4:9:1", "no branch"),
        ("volts:5", "unknown channel"),
    ] {
        let o = gridsim(&["simulate", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&ieee9_dyr()), "--channel", spec]);
        assert_code(&o, 2, spec);
        let err = stderr(&o);
        assert_mentions(&err, &[spec, part]);
        assert!(stdout(&o).is_empty(), "{spec}: nothing is simulated");
    }
}

#[test]
fn simulate_reports_bad_events_and_load_models() {
    let dir = TempDir::new("sim-bad");
    let events = dir.write("bad.toml", "[[event]]\ntime = 1.0\nkind = \"trip_branch\"\nfrom_bus = 4\nto_bus = 5\ncircut = \"1\"\n");
    let err = expect_input_error(
        &["simulate", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&ieee9_dyr()), "--events", path_str(&events)],
        "bad events",
    );
    assert_mentions(&err, &["bad.toml", "circut"]);
    let err = expect_input_error(
        &["simulate", "--raw", path_str(&ieee9_raw()), "--dyr", path_str(&ieee9_dyr()), "--load-model", "i,x"],
        "bad load model",
    );
    assert_mentions(&err, &["--load-model", "'x'"]);
    // An event naming equipment that does not exist ends the run with a clear error.
    let events = dir.write("trip.toml", "[[event]]\ntime = 0.1\nkind = \"trip_branch\"\nfrom_bus = 4\nto_bus = 8\n");
    let o = gridsim(&[
        "simulate",
        "--raw",
        path_str(&ieee9_raw()),
        "--dyr",
        path_str(&ieee9_dyr()),
        "--events",
        path_str(&events),
        "--t-end",
        "0.5",
    ]);
    assert_code(&o, 1, "unknown branch event");
    assert_mentions(&stderr(&o), &["branch", "4-8"]);
}

#[test]
fn simulate_fault_and_clearing_recovers() {
    let dir = TempDir::new("sim-fault");
    let events = dir.write(
        "fault.toml",
        "[[event]]\ntime = 0.5\nkind = \"bus_fault\"\nbus = 7\nx = 0.01\n\n[[event]]\ntime = 0.583\nkind = \"clear_fault\"\nbus = 7\n\n[[event]]\ntime = 0.583\nkind = \"trip_branch\"\nfrom_bus = 5\nto_bus = 7\n",
    );
    let o = gridsim(&[
        "simulate",
        "--raw",
        path_str(&ieee9_raw()),
        "--dyr",
        path_str(&ieee9_dyr()),
        "--events",
        path_str(&events),
        "--t-end",
        "5",
        "--channel",
        "vm:7",
        "--channel",
        "speed:2:1",
    ]);
    assert_code(&o, 0, "fault");
    let rows: Vec<Vec<f64>> = stdout(&o).lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let during = rows.iter().find(|r| r[0] > 0.52 && r[0] < 0.58).unwrap();
    assert!(during[1] < 0.3, "a near-bolted fault collapses the voltage: {}", during[1]);
    let last = rows.last().unwrap();
    assert!(last[1] > 0.9, "voltage recovers after clearing: {}", last[1]);
    assert!(last[2].abs() < 0.01, "the machine stays in step: speed deviation {}", last[2]);
}

// ---------------------------------------------------------------------------------------------
// `gridsim health`: the container images' HEALTHCHECK, against the real server binary.

#[test]
fn health_is_serving_on_a_live_server_and_fails_otherwise() {
    let mut server = server_support::TestServer::start(&[]);
    let target = server.addr.clone();

    let o = gridsim(&["health", "--target", &target]);
    assert_code(&o, 0, "health of a live server");
    assert_eq!(stdout(&o).trim(), "SERVING");
    // The API's own service, with a URL as the target.
    let o = gridsim(&["health", "--target", &server.url(), "--service", "gridsim.v1.GridSim"]);
    assert_code(&o, 0, "health of gridsim.v1.GridSim");
    assert_eq!(stdout(&o).trim(), "SERVING");
    // A service the server does not have: NOT_FOUND, unhealthy.
    let o = gridsim(&["health", "--target", &target, "--service", "no.such.Service"]);
    assert_code(&o, 1, "health of an unknown service");
    assert!(stderr(&o).contains("NotFound"), "{}", stderr(&o));

    // Stopped (SIGTERM): nothing listens there any more, and the check says so within its timeout.
    assert!(server.terminate().success());
    let t = std::time::Instant::now();
    let o = gridsim(&["health", "--target", &target, "--timeout", "2"]);
    assert_code(&o, 1, "health of a stopped server");
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
    assert!(stderr(&o).starts_with(&format!("error: {target}: ")), "{}", stderr(&o));
    assert!(t.elapsed() < std::time::Duration::from_secs(5), "{:?}", t.elapsed());

    let o = gridsim(&["health", "--target", &target, "--timeout", "0"]);
    assert_code(&o, 1, "a zero timeout");
    assert!(stderr(&o).contains("--timeout must be a positive"), "{}", stderr(&o));
}

// ---------------------------------------------------------------------------------------------
// convert: RAW revisions 33 to 35 written from the network as read

/// Runs `gridsim convert` of `raw` to `version` into `dir` and returns the file written.
fn convert(raw: &Path, version: u32, dir: &TempDir) -> PathBuf {
    let out = dir.0.join(format!("{}_v{version}.raw", raw.file_stem().unwrap().to_string_lossy()));
    let o = gridsim(&["convert", "--raw", path_str(raw), "--to-version", &version.to_string(), "--out", path_str(&out)]);
    assert_code(&o, 0, &format!("convert {} to {version}", raw.display()));
    assert!(stdout(&o).contains(&format!("written as revision {version}")), "{}", stdout(&o));
    let head = read(&out);
    let rev: Vec<&str> = head.lines().next().unwrap().split(',').map(str::trim).collect();
    assert_eq!(rev[2], version.to_string(), "REV field of the header written");
    out
}

/// Solves both cases (from their stored voltages) and returns the largest |ΔV| (pu) and |Δθ|
/// (rad) over the original's RAW buses, and the largest generator |ΔP|, |ΔQ| (MW, Mvar).
fn power_flow_difference(original: &Path, converted: &Path) -> (f64, f64, f64) {
    use gridsim::io::raw::read_raw;
    use gridsim::powerflow::{solve, PowerFlowOptions};
    let (a, b) = (read_raw(original).unwrap(), read_raw(converted).unwrap());
    let opts = PowerFlowOptions::default();
    let (sa, sb) = (solve(&a, &opts).unwrap(), solve(&b, &opts).unwrap());
    assert!(sa.converged && sb.converged, "{:?} / {:?}", sa.message, sb.message);
    assert_eq!(a.raw_buses().count(), b.raw_buses().count());
    let (mut dv, mut da) = (0.0f64, 0.0f64);
    for bus in a.raw_buses() {
        let i = a.bus_index(bus.number).unwrap();
        let j = b.bus_index(bus.number).unwrap_or_else(|| panic!("bus {} missing after conversion", bus.number));
        dv = dv.max((sa.vm[i] - sb.vm[j]).abs());
        da = da.max((sa.va[i] - sb.va[j]).abs());
    }
    assert_eq!(a.generators.len(), b.generators.len());
    let mut dg = 0.0f64;
    for (k, g) in a.generators.iter().enumerate() {
        let m = b.generator_index(g.bus, &g.id).unwrap();
        dg = dg.max((sa.gen_p_mw[k] - sb.gen_p_mw[m]).abs()).max((sa.gen_q_mvar[k] - sb.gen_q_mvar[m]).abs());
    }
    (dv, da, dg)
}

#[test]
fn convert_ieee9_to_35_and_34_solves_the_same() {
    let dir = TempDir::new("convert9");
    for version in [35, 34, 33] {
        let out = convert(&ieee9_raw(), version, &dir);
        let (dv, da, dg) = power_flow_difference(&ieee9_raw(), &out);
        println!("ieee9 -> v{version}: max |dV| {dv:.2e} pu, |dθ| {da:.2e} rad, generator {dg:.2e} MW/Mvar");
        assert!(dv <= 1e-10 && da <= 1e-10 && dg <= 1e-8, "v{version}: dV {dv}, dθ {da}, dgen {dg}");
        // The pf command's report of the converted case: the same 9-bus solution.
        let o = gridsim(&["pf", "--raw", path_str(&out), "--json", "-"]);
        assert_code(&o, 0, "pf of the converted case");
        check_ieee9_solution(&parse_json(&stdout(&o), "pf --json of the converted case"));
    }
}

#[test]
fn convert_ieee9_revisions_and_dc_cases_to_35_solve_the_same() {
    let dir = TempDir::new("convertrev");
    let folder = common::repo_root().join("cases/ieee9/revisions");
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(&folder).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|x| x == "raw")).collect();
    files.sort();
    assert_eq!(files.len(), 4, "v30, v31, v34, v35 files in {}", folder.display());
    // And the DC-line cases (two-terminal LCC and VSC lines).
    files.extend(
        ["ieee9_lcc.raw", "ieee9_lcc_taps.raw", "ieee9_lcc_modes.raw", "ieee9_vsc.raw"]
            .map(|f| common::repo_root().join("cases/ieee9/hvdc").join(f)),
    );
    for raw in &files {
        let out = convert(raw, 35, &dir);
        let (dv, da, dg) = power_flow_difference(raw, &out);
        println!("{} -> v35: max |dV| {dv:.2e} pu, |dθ| {da:.2e} rad, generator {dg:.2e} MW/Mvar", raw.display());
        assert!(dv <= 1e-10 && da <= 1e-10 && dg <= 1e-8, "{}: dV {dv}, dθ {da}, dgen {dg}", raw.display());
    }
}

#[test]
fn convert_activsg2000_to_35_solves_the_same() {
    let Some(raw) = common::require_data(&common::activsg2000_dir().join("ACTIVSg2000.RAW"), "ACTIVSg2000 RAW") else { return };
    let dir = TempDir::new("convert2000");
    let out = convert(&raw, 35, &dir);
    let (dv, da, dg) = power_flow_difference(&raw, &out);
    println!("ACTIVSg2000 -> v35: max |dV| {dv:.2e} pu, |dθ| {da:.2e} rad, generator {dg:.2e} MW/Mvar");
    assert!(dv <= 1e-8 && da <= 1e-8, "dV {dv} pu, dθ {da} rad");
    assert!(dg <= 1e-6, "generator outputs differ by {dg} MW/Mvar");
}

#[test]
fn convert_refuses_a_revision_it_cannot_write() {
    let dir = TempDir::new("convertbad");
    let out = dir.0.join("x.raw");
    let o = gridsim(&["convert", "--raw", path_str(&ieee9_raw()), "--to-version", "32", "--out", path_str(&out)]);
    assert_code(&o, 2, "convert to 32");
    assert!(stderr(&o).contains("RAW revision 32 cannot be written"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing is written on an error");
}
