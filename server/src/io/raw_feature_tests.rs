//! Impedance correction tables, zero-impedance lines and islands without a swing bus, on the
//! 9-bus case (cases/ieee9/ieee9.raw and its revision 35 layout), with hand-computed values.

use super::*;
use crate::powerflow::{solve, PowerFlowOptions};

fn case_text(rel: &str) -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)).unwrap()
}

fn v33() -> String {
    case_text("cases/ieee9/ieee9.raw")
}

fn v35() -> String {
    case_text("cases/ieee9/revisions/ieee9_v35.raw")
}

fn parse(text: &str) -> Network {
    parse_raw(text, "t.raw").unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> String {
    match parse_raw(text, "t.raw") {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

/// `text` with fields of the first line starting with `start` replaced ((index, value) pairs).
fn set_fields(text: &str, start: &str, fields: &[(usize, &str)]) -> String {
    let mut done = false;
    let mut out: Vec<String> = Vec::new();
    for l in text.lines() {
        if !done && l.starts_with(start) {
            done = true;
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            for &(k, v) in fields {
                f[k] = v.to_string();
            }
            out.push(f.join(","));
        } else {
            out.push(l.to_string());
        }
    }
    assert!(done, "no line starts with {start:?}");
    out.join("\n") + "\n"
}

fn with_tables(text: &str, tables: &str) -> String {
    text.replacen("0 / END OF IMPEDANCE CORRECTION DATA", &format!("{tables}0 / END OF IMPEDANCE CORRECTION DATA"), 1)
}

const TOL: f64 = 1e-14;

fn t27(net: &Network) -> &Transformer {
    net.transformers.iter().find(|t| t.w1.bus == 2 && t.w2.bus == 7).unwrap()
}

#[test]
fn ratio_table_is_interpolated_at_the_winding_ratio() {
    // T2-7: X = 0.0625 pu, WINDV1 = 1.025 (CW = 1), TAB1 = 1. Table 1: (0.9, 1.10), (1.0, 1.00),
    // (1.1, 0.95). At 1.025: F = 1.00 + (0.95 - 1.00)·(1.025 - 1.0)/(1.1 - 1.0) = 0.9875, so
    // X = 0.0625·0.9875 = 0.06171875 pu.
    let text = set_fields(&v33(), "1.000000, 18.000", &[(0, "1.025000"), (13, " 1")]);
    let net = parse(&with_tables(&text, "1, 0.90, 1.10, 1.00, 1.00, 1.10, 0.95\n"));
    let t = t27(&net);
    assert!((t.x_pu - 0.06171875).abs() < TOL, "X {}", t.x_pu);
    assert_eq!(t.r_pu, 0.0);
    assert_eq!(t.w1.ratio, 1.025);
    // The others keep their impedance.
    assert_eq!(net.transformers.iter().filter(|t| t.x_pu == 0.0576 || t.x_pu == 0.0586).count(), 2);

    // The power flow is that of the same case with X set by hand.
    let by_hand = set_fields(&v33(), "1.000000, 18.000", &[(0, "1.025000")]);
    let by_hand = parse(&set_fields(&by_hand, " 0.00000E+0, 6.25000E-2", &[(1, " 0.06171875")]));
    assert_eq!(t27(&by_hand).x_pu, 0.06171875);
    let opts = PowerFlowOptions { flat_start: true, ..Default::default() };
    let (a, b) = (solve(&net, &opts).unwrap(), solve(&by_hand, &opts).unwrap());
    assert!(a.converged && b.converged);
    let dv = a.vm.iter().zip(&b.vm).chain(a.va.iter().zip(&b.va)).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(dv < 1e-12, "{dv}");
    // A change of X moves the solution (the test can fail).
    let plain = parse(&v33().replace("1.000000, 18.000", "1.025000, 18.000"));
    let c = solve(&plain, &opts).unwrap();
    assert!(c.va.iter().zip(&a.va).any(|(x, y)| (x - y).abs() > 1e-4));
}

#[test]
fn angle_table_and_end_points() {
    // First T below 0.5: a phase-shift table. (-30, 1.2), (0, 1.0), (30, 1.3); at ANG1 = 15°
    // F = 1.15; at 45° (beyond the table) the last factor 1.3 holds.
    let table = "1, -30.0, 1.2, 0.0, 1.0, 30.0, 1.3\n";
    for (ang, f) in [("  15.000", 1.15), ("  45.000", 1.3), (" -40.000", 1.2)] {
        let text = set_fields(&v33(), "1.000000, 18.000", &[(2, ang), (13, " 1")]);
        let t = t27(&parse(&with_tables(&text, table))).clone();
        assert!((t.x_pu - 0.0625 * f).abs() < TOL, "ANG1 {ang}: X {} vs {}", t.x_pu, 0.0625 * f);
    }
    // A ratio table below its first point holds the first factor.
    let text = set_fields(&v33(), "1.000000, 18.000", &[(0, "0.800000"), (13, " 2")]);
    let t = t27(&parse(&with_tables(&text, "2, 0.9, 1.1, 1.1, 0.9\n"))).clone();
    assert!((t.x_pu - 0.0625 * 1.1).abs() < TOL);
}

#[test]
fn revision_35_complex_factors_over_several_lines() {
    // R1-2 = 0.001, X1-2 = 0.0625, WINDV1 = 1.025. Table 1: (0.9, 1.1 + j0), (1.0, 1.0 + j0),
    // (1.1, 0.95 + j0.02), closed by 0, 0, 0 on the second line. At 1.025: F = 0.9875 + j0.005;
    // Z = (0.001 + j0.0625)(0.9875 + j0.005) = 0.000675 + j0.06172375.
    let text = set_fields(&v35(), "1.000000, 18.000", &[(0, "1.025000"), (23, " 1")]);
    let text = set_fields(&text, " 0.00000E+0, 6.25000E-02", &[(0, " 0.001")]);
    let net = parse(&with_tables(&text, "1, 0.90, 1.10, 0.00, 1.00, 1.00, 0.00\n   1.10, 0.95, 0.02, 0.0, 0.0, 0.0\n"));
    let t = t27(&net);
    assert!((t.r_pu - 0.000675).abs() < TOL, "R {}", t.r_pu);
    assert!((t.x_pu - 0.06172375).abs() < TOL, "X {}", t.x_pu);
}

#[test]
fn impedance_table_errors_name_the_line_and_field() {
    // A winding naming a table that is not there.
    let text = set_fields(&v33(), "1.000000, 18.000", &[(13, " 7")]);
    let line = text.lines().position(|l| l.starts_with("1.000000, 18.000")).unwrap() + 1;
    let e = err(&text);
    assert!(
        e.contains(&format!("t.raw:{line}:")) && e.contains("transformer record") && e.contains("field TAB1") && e.contains("table 7"),
        "{e}"
    );
    // T not ascending, a bad number, a single point.
    let t = with_tables(&v33(), "1, 1.0, 1.0, 0.9, 1.1\n");
    let line = t.lines().position(|l| l.starts_with("1, 1.0, 1.0")).unwrap() + 1;
    let e = err(&t);
    assert!(
        e.contains(&format!("t.raw:{line}:"))
            && e.contains("impedance correction table record")
            && e.contains("field T2")
            && e.contains("ascending"),
        "{e}"
    );
    let e = err(&with_tables(&v33(), "1, 0.9, 1.1, 1.0, x\n"));
    assert!(e.contains("field F2") && e.contains("'x'"), "{e}");
    let e = err(&with_tables(&v33(), "1, 0.9, 1.1\n"));
    assert!(e.contains("at least 2"), "{e}");
    // Revision 35: a table that never closes, and a bad imaginary part on its second line.
    let e = err(&with_tables(&v35(), "1, 0.90, 1.10, 0.00, 1.00, 1.00, 0.00\n"));
    assert!(e.contains("closing point 0, 0, 0"), "{e}");
    let t = with_tables(&v35(), "1, 0.90, 1.10, 0.00, 1.00, 1.00, 0.00\n 1.10, 0.95, i, 0, 0, 0\n");
    let line = t.lines().position(|l| l.starts_with(" 1.10, 0.95, i")).unwrap() + 1;
    let e = err(&t);
    assert!(e.contains(&format!("t.raw:{line}:")) && e.contains("field Im(F3)"), "{e}");
}

/// The 9-bus case with a bus 10 that holds bus 5's load, joined to bus 5 by `jumper` (a branch
/// record from bus 5 to bus 10).
fn with_bus_10(jumper: &str) -> String {
    v33()
        .replacen(
            "0 / END OF BUS DATA",
            "    10,'BUS 10', 230.0000,1,   1,   1,   1,1.00000,   0.0000,1.10000,0.90000,1.10000,0.90000\n0 / END OF BUS DATA",
            1,
        )
        .replacen("     5,'1 ',1,   1,   1,   125.000", "    10,'1 ',1,   1,   1,   125.000", 1)
        .replacen("0 / END OF BRANCH DATA", &format!("{jumper}\n0 / END OF BRANCH DATA"), 1)
}

fn max_dev(a: &crate::powerflow::PowerFlowSolution, b: &crate::powerflow::PowerFlowSolution, n: usize) -> f64 {
    (0..n).map(|i| (a.vm[i] - b.vm[i]).abs().max((a.va[i] - b.va[i]).abs())).fold(0.0, f64::max)
}

#[test]
fn zero_impedance_lines_merge_their_buses() {
    let opts = PowerFlowOptions { flat_start: true, ..Default::default() };
    let reference = solve(&parse(&v33()), &opts).unwrap();
    // R = X = 0, and X = THRSHZ = 0.0001 (at the threshold: also a jumper), with charging.
    for (jumper, charging) in [
        ("     5,    10,'1 ', 0.0, 0.0, 0.0, 0,0,0, 0,0,0,0, 1,1, 0.0, 1,1.0", false),
        ("     5,    10,'Z ', 0.0, 1.0E-4, 0.002, 0,0,0, 0,0,0,0, 1,1, 0.0, 1,1.0", true),
    ] {
        let net = parse(&with_bus_10(jumper));
        assert_eq!((net.lines.len(), net.jumpers.len()), (6, 1));
        assert_eq!(net.merged_buses, vec![(10, 5)]);
        let (p5, p10) = (net.buses.iter().position(|b| b.number == 5).unwrap(), net.buses.iter().position(|b| b.number == 10).unwrap());
        assert_eq!(net.bus_index(10), Some(p5), "bus 10 looks up bus 5");
        assert!(net.is_merged(p10) && !net.is_merged(p5));
        assert_eq!(net.warnings.len(), 1);
        let w = &net.warnings[0];
        assert!(w.contains("1 zero-impedance line(s)") && w.contains("10 into 5"), "{w}");
        assert_eq!(w.contains("charging and line shunts of 1"), charging, "{w}");
        // The load at bus 10 is served at bus 5: the solution is the 9-bus one, and bus 10
        // reports bus 5's voltage.
        let s = solve(&net, &opts).unwrap();
        assert!(s.converged, "{:?}", s.message);
        let d = max_dev(&s, &reference, 9);
        assert!(d < 1e-10, "{d}");
        assert_eq!((s.vm[p10], s.va[p10]), (s.vm[p5], s.va[p5]));
    }
    // Above THRSHZ a branch stays a branch (a 0.00011 pu line solves nearly the same way).
    let net = parse(&with_bus_10("     5,    10,'1 ', 0.0, 1.1E-4, 0.0, 0,0,0, 0,0,0,0, 1,1, 0.0, 1,1.0"));
    assert_eq!((net.lines.len(), net.jumpers.len(), net.merged_buses.len()), (7, 0, 0));
    assert!(net.warnings.is_empty());
    let s = solve(&net, &opts).unwrap();
    assert!(s.converged && max_dev(&s, &reference, 9) < 1e-3 && max_dev(&s, &reference, 9) > 1e-12);
    // Out of service, a jumper joins nothing: bus 10 is an island without a swing bus.
    let net = parse(&with_bus_10("     5,    10,'1 ', 0.0, 0.0, 0.0, 0,0,0, 0,0,0,0, 0,1, 0.0, 1,1.0"));
    assert!(net.merged_buses.is_empty() && net.jumpers.len() == 1);
    assert_eq!(net.buses[net.bus_index(10).unwrap()].kind, BusType::Isolated);
}

#[test]
fn jumpers_follow_thrshz_and_switching_devices() {
    // Revision 35: THRSHZ = 0 turns jumpers off; a switching device (X = 0.0001 by default) is a
    // jumper under the default threshold.
    let base = v35()
        .replacen(
            "0 / END OF BUS DATA",
            "    10,'BUS 10', 230.0000,1,   1,   1,   1,1.00000,   0.0000,1.10000,0.90000,1.10000,0.90000\n0 / END OF BUS DATA",
            1,
        )
        .replacen(
            "0 / END OF SYSTEM SWITCHING DEVICE DATA",
            "     5,    10,'1 ',,,,,,,,,,,,,,1,1,1,2,'BRK 5-10'\n0 / END OF SYSTEM SWITCHING DEVICE DATA",
            1,
        );
    let net = parse(&base);
    assert_eq!(net.merged_buses, vec![(10, 5)]);
    assert_eq!(net.jumpers[0].name, "BRK 5-10");
    assert_eq!(net.jumpers[0].x_pu, DEFAULT_THRSHZ);
    let net = parse(&base.replacen("THRSHZ=0.0001", "THRSHZ=0.0", 1));
    assert!(net.merged_buses.is_empty() && net.jumpers.is_empty());
    assert!(net.lines.iter().any(|l| l.name == "BRK 5-10"));
}

#[test]
fn a_swing_bus_is_the_representative_and_a_generator_bus_keeps_its_role() {
    // Bus 11 (load) joined to bus 1 (swing) and bus 12 (load bus with a 10 MW unit) joined to bus 2.
    let text = v33()
        .replacen(
            "0 / END OF BUS DATA",
            "    11,'BUS 11', 16.5000,1,   1,   1,   1,1.00000,   0.0000\n    12,'BUS 12', 18.0000,2,   1,   1,   1,1.00000,   0.0000\n0 / END OF BUS DATA",
            1,
        )
        .replacen("0 / END OF GENERATOR DATA", "    12,'1 ',10.0,0.0,50.0,-50.0,1.025,0,100.0\n0 / END OF GENERATOR DATA", 1)
        .replacen("0 / END OF BRANCH DATA", "    11,     1,'1 ', 0.0, 0.0, 0.0\n    12,     2,'1 ', 0.0, 0.0, 0.0\n0 / END OF BRANCH DATA", 1);
    let net = parse(&text);
    assert_eq!(net.merged_buses, vec![(11, 1), (12, 2)]);
    let s = solve(&net, &PowerFlowOptions { flat_start: true, ..Default::default() }).unwrap();
    assert!(s.converged, "{:?}", s.message);
    let i12 = net.buses.iter().position(|b| b.number == 12).unwrap();
    assert!((s.vm[i12] - 1.025).abs() < 1e-12, "{}", s.vm[i12]);
    // The 10 MW unit at bus 12 now injects at bus 2: bus 2's plant serves 173 MW in all.
    let g12 = net.generators.iter().position(|g| g.bus == 12).unwrap();
    assert_eq!(s.gen_p_mw[g12], 10.0);
}

#[test]
fn islands_without_a_swing_bus_are_de_energised_with_a_warning() {
    let opts = PowerFlowOptions { flat_start: true, ..Default::default() };
    let reference = solve(&parse(&v33()), &opts).unwrap();
    // Buses 20 and 21 (a generator bus with its unit and a load) joined by a line, no swing bus.
    let text = v33()
        .replacen(
            "0 / END OF BUS DATA",
            "    20,'BUS 20', 230.0000,2,   1,   1,   1,1.00000,   0.0000\n    21,'BUS 21', 230.0000,1,   1,   1,   1,1.00000,   0.0000\n0 / END OF BUS DATA",
            1,
        )
        .replacen("0 / END OF LOAD DATA", "    21,'1 ',1,1,1,20.0,5.0\n0 / END OF LOAD DATA", 1)
        .replacen("0 / END OF GENERATOR DATA", "    20,'1 ',20.0,0.0,50.0,-50.0,1.0,0,100.0\n0 / END OF GENERATOR DATA", 1)
        .replacen("0 / END OF BRANCH DATA", "    20,    21,'1 ', 0.01, 0.1, 0.0\n0 / END OF BRANCH DATA", 1);
    let net = parse(&text);
    for b in [20, 21] {
        assert_eq!(net.buses[net.bus_index(b).unwrap()].kind, BusType::Isolated, "bus {b}");
    }
    assert_eq!(net.warnings.len(), 1, "{:?}", net.warnings);
    let w = &net.warnings[0];
    assert!(w.contains("1 island(s) without a swing bus") && w.contains("de-energised") && w.contains("20, 21"), "{w}");
    let s = solve(&net, &opts).unwrap();
    assert!(s.converged, "{:?}", s.message);
    assert!(max_dev(&s, &reference, 9) < 1e-10);
    let g20 = net.generators.iter().position(|g| g.bus == 20).unwrap();
    assert_eq!(s.gen_p_mw[g20], 0.0, "a unit of a de-energised island produces nothing");

    // A transformer out of service leaves its generator bus alone; a table it names need not exist.
    let text = set_fields(&v33(), "1.000000, 18.000", &[(13, " 7")]);
    let net = parse(&set_fields(&text, "     2,     7,     0,", &[(11, "0")]));
    assert_eq!(net.buses[net.bus_index(2).unwrap()].kind, BusType::Isolated);
    assert!(net.warnings[0].contains("buses 2"), "{:?}", net.warnings);

    // With no swing bus anywhere there is nothing to solve: still an error at the bus record.
    let e = err(&v33().replacen("     1,'BUS 1',  16.5000,3,", "     1,'BUS 1',  16.5000,2,", 1));
    assert!(e.contains("t.raw:4:") && e.contains("bus record") && e.contains("no swing bus"), "{e}");
}

#[test]
fn several_swing_buses_in_one_island_are_allowed() {
    // Bus 2 becomes a second swing bus: it holds its stored angle (9.28°) and voltage.
    let net = parse(&v33().replacen("     2,'BUS 2',  18.0000,2,", "     2,'BUS 2',  18.0000,3,", 1));
    assert!(net.warnings.is_empty(), "{:?}", net.warnings);
    let s = solve(&net, &PowerFlowOptions { flat_start: true, ..Default::default() }).unwrap();
    assert!(s.converged, "{:?}", s.message);
    let i2 = net.bus_index(2).unwrap();
    assert!((s.va[i2].to_degrees() - 9.28).abs() < 1e-12 && (s.vm[i2] - 1.025).abs() < 1e-12);
    assert!(s.va[net.bus_index(1).unwrap()].abs() < 1e-12);
}

#[test]
fn a_dynamic_simulation_starts_from_merged_and_de_energised_buses() {
    // Bus 10 (with bus 5's load) on a jumper to bus 5, and a swing-less island 20-21 with a unit.
    let text = with_bus_10("     5,    10,'1 ', 0.0, 0.0, 0.0")
        .replacen(
            "0 / END OF BUS DATA",
            "    20,'BUS 20', 230.0000,2,   1,   1,   1,1.00000,   0.0000\n    21,'BUS 21', 230.0000,1,   1,   1,   1,1.00000,   0.0000\n0 / END OF BUS DATA",
            1,
        )
        .replacen("0 / END OF GENERATOR DATA", "    20,'1 ',20.0,0.0,50.0,-50.0,1.0,0,100.0\n0 / END OF GENERATOR DATA", 1)
        .replacen("0 / END OF BRANCH DATA", "    20,    21,'1 ', 0.01, 0.1, 0.0\n0 / END OF BRANCH DATA", 1);
    let net = parse(&text);
    let pf = solve(&net, &PowerFlowOptions::default()).unwrap();
    let dyr_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/ieee9/ieee9.dyr");
    let dyr = crate::io::dyr::read_dyr(&dyr_path, &crate::io::dyr::DyrOptions::default()).unwrap();
    let sim = crate::dynamics::Simulation::new(&net, &dyr, &pf, crate::dynamics::SimOptions::default()).unwrap();
    assert!(sim.init_report.network_mismatch_pu < 1e-8, "t = 0 mismatch {}", sim.init_report.network_mismatch_pu);
}
