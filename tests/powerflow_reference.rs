//! Power flow against reference solutions: the IEEE 9-bus textbook solution, the solved voltages
//! stored in the ACTIVSg2000 RAW, and the PSS/E-solved validation cases.

use crate::common;

use std::collections::HashMap;

use gridsim::io::raw::read_raw;
use gridsim::powerflow::{solve, PowerFlowOptions, PowerFlowSolution};

/// Largest |ΔV| (pu) and |Δθ| (deg) against (bus, vm, va_deg) references; angles are compared
/// directly since every reference shares the swing bus's angle.
fn deviation(net: &gridsim::network::Network, s: &PowerFlowSolution, reference: &[(u32, f64, f64)]) -> (f64, u32, f64, u32) {
    let mut worst = (0.0, 0, 0.0, 0);
    for &(bus, vm, va) in reference {
        let i = net.bus_index(bus).unwrap_or_else(|| panic!("reference bus {bus} not in the case"));
        let dv = (s.vm[i] - vm).abs();
        let da = (s.va[i].to_degrees() - va).abs();
        if dv > worst.0 {
            worst.0 = dv;
            worst.1 = bus;
        }
        if da > worst.2 {
            worst.2 = da;
            worst.3 = bus;
        }
    }
    worst
}

#[test]
fn ieee9_matches_the_textbook_solution() {
    let root = common::repo_root();
    let net = read_raw(&root.join("cases/ieee9/ieee9.raw")).unwrap();
    let s = solve(&net, &PowerFlowOptions { flat_start: true, ..Default::default() }).unwrap();
    assert!(s.converged, "{:?}", s.message);
    let csv = std::fs::read_to_string(root.join("cases/ieee9/textbook_solution.csv")).unwrap();
    let reference: Vec<(u32, f64, f64)> = csv
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (f[0] as u32, f[1], f[2])
        })
        .collect();
    assert_eq!(reference.len(), 9);
    let (dv, bv, da, ba) = deviation(&net, &s, &reference);
    println!("ieee9 vs textbook: max |dV| {dv:.2e} pu (bus {bv}), max |dθ| {da:.2e} deg (bus {ba}), {} iterations", s.iterations);
    assert!(dv <= 1e-3, "|V| off by {dv} pu at bus {bv}");
    assert!(da <= 0.05, "angle off by {da} deg at bus {ba}");
    // Generator outputs of the textbook solution (Anderson & Fouad): 71.6 MW / 27.0 Mvar at the
    // swing, 6.7 and -10.9 Mvar at generators 2 and 3.
    let expect = [(71.6, 27.0), (163.0, 6.7), (85.0, -10.9)];
    for (k, (p, q)) in expect.iter().enumerate() {
        assert!((s.gen_p_mw[k] - p).abs() < 0.1, "gen {k} P {}", s.gen_p_mw[k]);
        assert!((s.gen_q_mvar[k] - q).abs() < 0.1, "gen {k} Q {}", s.gen_q_mvar[k]);
    }
}

#[test]
fn activsg2000_from_flat_start_reproduces_the_stored_solution() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case") else { return };
    let raw = dir.join("ACTIVSg2000.RAW");
    let net = read_raw(&raw).unwrap();
    let reference = common::stored_bus_voltages(&raw);
    assert_eq!(reference.len(), 2000);
    let s = solve(&net, &PowerFlowOptions { flat_start: true, ..Default::default() }).unwrap();
    assert!(s.converged, "{:?}", s.message);
    let (dv, bv, da, ba) = deviation(&net, &s, &reference);
    println!(
        "ACTIVSg2000 flat start: {} iterations, max |dV| {dv:.2e} pu (bus {bv}), max |dθ| {da:.2e} deg (bus {ba}), {} buses at Q limits",
        s.iterations,
        s.buses_at_q_limit.len()
    );
    assert!(dv <= 1e-3, "|V| off by {dv} pu at bus {bv}");
    assert!(da <= 0.05, "angle off by {da} deg at bus {ba}");
    assert!(s.max_mismatch_mva < 1e-3);

    // Without reactive limits the stored (limit-respecting) solution is not reproduced: the limits matter.
    let free = solve(&net, &PowerFlowOptions { flat_start: true, enforce_q_limits: false, ..Default::default() }).unwrap();
    assert!(free.converged);
    let (dv_free, ..) = deviation(&net, &free, &reference);
    assert!(dv_free > 1e-2, "ignoring Q limits should move voltages, moved {dv_free}");
}

#[test]
fn activsg2000_warm_start_needs_few_iterations() {
    let Some(dir) = common::require_data(&common::activsg2000_dir(), "ACTIVSg2000 case") else { return };
    let net = read_raw(&dir.join("ACTIVSg2000.RAW")).unwrap();
    let s = solve(&net, &PowerFlowOptions::default()).unwrap();
    assert!(s.converged, "{:?}", s.message);
    // Generators at the stored solution's limits are found and held there.
    let limited: HashMap<u32, ()> = s.buses_at_q_limit.iter().map(|&b| (b, ())).collect();
    for g in net.generators.iter().filter(|g| g.in_service && limited.contains_key(&g.bus)) {
        let k = net.generator_index(g.bus, &g.id).unwrap();
        let q = s.gen_q_mvar[k];
        assert!((q - g.qmax_mvar).abs() < 1e-6 || (q - g.qmin_mvar).abs() < 1e-6, "gen {} {} at {q}", g.bus, g.id);
    }
    assert!(s.iterations <= 12, "warm start took {} iterations", s.iterations);
}

/// Shared validation RAWs whose stored solution gridsim does not reproduce yet, with what is known.
/// Each must still be outside the tolerance (the test fails when one comes within it).
const KNOWN_DEVIATIONS: &[(&str, &str)] = &[(
    "RENA/ThreeBusRenewable.raw",
    "voltages within 3e-7 pu but angles off by up to 0.81 deg at bus 101: the RAW's stored angles are \
     not a solution of its own data (at them bus 103 injects 27.9 MW instead of its PG of 40 MW and bus \
     101 draws 41.9 MW instead of 30); gridsim's solution meets the data, and the PSS/E trace starts \
     from it (Q of gen 103 0.0995231 pu in the trace, 0.0995226 solved; REGCA1 traces, issue 15)",
)];

#[test]
fn psse_validation_cases_reproduce_their_solved_voltages() {
    let Some(dir) = common::require_data(&common::shared_dir().join("validation/psse"), "PSS/E validation cases") else { return };
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let case_dir = entry.unwrap().path();
        if !case_dir.is_dir() {
            continue;
        }
        for file in std::fs::read_dir(&case_dir).unwrap() {
            let raw = file.unwrap().path();
            if raw.extension().map(|e| e.eq_ignore_ascii_case("raw")) != Some(true) {
                continue;
            }
            // A case whose RAW, as copied, is not the system PSS/E solved has a derived
            // `<name>_psid.raw` that rebuilds it (MANIFEST.md: CSVGN1's copied RAW lacks the SVC
            // that holds bus 3 at 1.015 pu, yet stores the voltages solved with it); that one is
            // checked instead.
            let stem = raw.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
            if !stem.ends_with("_psid") && case_dir.join(format!("{stem}_psid.raw")).is_file() {
                println!("{}: checked as its derived {stem}_psid.raw", raw.display());
                continue;
            }
            let net = read_raw(&raw).unwrap_or_else(|e| panic!("{e}"));
            let s = solve(&net, &PowerFlowOptions { flat_start: true, ..Default::default() }).unwrap();
            assert!(s.converged, "{}: {:?}", raw.display(), s.message);
            let (dv, bv, da, ba) = deviation(&net, &s, &common::stored_bus_voltages(&raw));
            println!("{}: max |dV| {dv:.2e} (bus {bv}), max |dθ| {da:.2e} deg (bus {ba})", raw.display());
            let within = dv <= 1e-4 && da <= 1e-2;
            let known = KNOWN_DEVIATIONS.iter().find(|(f, _)| raw.ends_with(f));
            match (within, known) {
                (true, None) => {}
                (false, None) => panic!("{}: dV {dv} at {bv}, dθ {da} at {ba}", raw.display()),
                (false, Some((_, why))) => println!("  KNOWN DEVIATION: {why}"),
                (true, Some(_)) => panic!("{}: now within tolerance: remove it from KNOWN_DEVIATIONS", raw.display()),
            }
            checked += 1;
        }
    }
    assert!(checked >= 8, "expected the shared PSS/E cases, found {checked}");
}
