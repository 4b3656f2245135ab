//! RAW revisions 30, 31, 34 and 35: the 9-bus case written in each layout
//! (cases/ieee9/revisions/, made by make_revisions.py there) reads to the same network and solves
//! to the same power flow as the revision 33 file; field errors name the file, line, record and
//! field in every layout.

use super::*;
use crate::powerflow::{solve, PowerFlowOptions};

fn case_path(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn revision_text(rev: u32) -> String {
    std::fs::read_to_string(case_path(&format!("cases/ieee9/revisions/ieee9_v{rev}.raw"))).unwrap()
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

/// `text` with field `field` (0-based, comma-separated) of the first line that starts with
/// `start` replaced by `value`; also returns that line's number.
fn with_field(text: &str, start: &str, field: usize, value: &str) -> (String, usize) {
    let mut line_no = 0;
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(n, l)| {
            if line_no == 0 && l.starts_with(start) {
                line_no = n + 1;
                let mut f: Vec<&str> = l.split(',').collect();
                assert!(field < f.len(), "line {l} has {} fields", f.len());
                f[field] = value;
                f.join(",")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(line_no > 0, "no line starts with {start:?}");
    (lines.join("\n") + "\n", line_no)
}

fn expect_field_error(text: &str, start: &str, field: usize, value: &str, record: &str, name: &str) {
    let (bad, line) = with_field(text, start, field, value);
    let e = err(&bad);
    assert!(
        e.contains(&format!("t.raw:{line}:")) && e.contains(&format!("{record} record")) && e.contains(&format!("field {name}")),
        "{start:?} field {field} = {value:?}: {e}"
    );
}

#[test]
fn every_revision_solves_to_the_revision_33_power_flow() {
    let v33 = read_raw(&case_path("cases/ieee9/ieee9.raw")).unwrap();
    let opts = PowerFlowOptions { flat_start: true, ..Default::default() };
    let s33 = solve(&v33, &opts).unwrap();
    assert!(s33.converged);
    for rev in [30, 31, 34, 35] {
        let net = read_raw(&case_path(&format!("cases/ieee9/revisions/ieee9_v{rev}.raw"))).unwrap();
        assert_eq!(net.version, rev);
        assert_eq!(net.buses.len(), v33.buses.len(), "v{rev} buses");
        assert_eq!((net.lines.len(), net.transformers.len(), net.generators.len(), net.loads.len()), (6, 3, 3, 3), "v{rev}");
        for (a, b) in net.buses.iter().zip(&v33.buses) {
            assert_eq!(
                (a.number, &a.name, a.kind, a.area, a.zone, a.owner),
                (b.number, &b.name, b.kind, b.area, b.zone, b.owner),
                "v{rev}"
            );
            assert_eq!((a.base_kv, a.vm, a.va_deg), (b.base_kv, b.vm, b.va_deg), "v{rev} bus {}", a.number);
        }
        for (a, b) in net.lines.iter().zip(&v33.lines) {
            assert_eq!(
                (a.from_bus, a.to_bus, a.r_pu, a.x_pu, a.b_pu, a.in_service),
                (b.from_bus, b.to_bus, b.r_pu, b.x_pu, b.b_pu, b.in_service),
                "v{rev}"
            );
        }
        for (a, b) in net.transformers.iter().zip(&v33.transformers) {
            assert_eq!(
                (a.w1.bus, a.w2.bus, a.w1.ratio, a.w2.ratio, a.x_pu, a.name.as_str()),
                (b.w1.bus, b.w2.bus, b.w1.ratio, b.w2.ratio, b.x_pu, b.name.as_str()),
                "v{rev}"
            );
        }
        for (a, b) in net.generators.iter().zip(&v33.generators) {
            assert_eq!(
                (a.bus, a.pg_mw, a.qmax_mvar, a.vs_pu, a.mbase_mva, a.zx_pu, a.in_service, a.pmax_mw),
                (b.bus, b.pg_mw, b.qmax_mvar, b.vs_pu, b.mbase_mva, b.zx_pu, b.in_service, b.pmax_mw),
                "v{rev}"
            );
        }
        for (a, b) in net.loads.iter().zip(&v33.loads) {
            assert_eq!(
                (a.bus, a.pl_mw, a.ql_mvar, a.in_service),
                (b.bus, b.pl_mw, b.ql_mvar, b.in_service),
                "v{rev} load (DGEN netted in 35)"
            );
        }
        // The switched shunt at bus 5 (BINIT = 0, one block of 10 Mvar), in the revision's layout.
        let sh = &net.switched_shunts[..];
        assert_eq!(sh.len(), 1, "v{rev}");
        assert_eq!((sh[0].bus, sh[0].id.as_str(), sh[0].mode, sh[0].in_service, sh[0].binit_mvar), (5, "1", 0, true, 0.0), "v{rev}");
        assert_eq!((sh[0].v_high_pu, sh[0].v_low_pu, sh[0].rmpct, sh[0].remote_bus), (1.05, 0.95, 100.0, 0), "v{rev}");
        assert_eq!(sh[0].blocks, vec![(1, 10.0)], "v{rev}");
        assert!(net.warnings.is_empty(), "v{rev}: {:?}", net.warnings);
        assert_eq!(net.zero_impedance_threshold_pu, DEFAULT_THRSHZ);

        let s = solve(&net, &opts).unwrap();
        assert!(s.converged, "v{rev}: {:?}", s.message);
        let dv = s.vm.iter().zip(&s33.vm).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let da = s.va.iter().zip(&s33.va).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let dq = s.gen_q_mvar.iter().zip(&s33.gen_q_mvar).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let dp = s.gen_p_mw.iter().zip(&s33.gen_p_mw).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!("v{rev} vs v33: max |dV| {dv:.1e} pu, max |dθ| {da:.1e} rad, max |dP| {dp:.1e} MW, max |dQ| {dq:.1e} Mvar");
        assert!(dv <= 1e-10 && da <= 1e-10 && dp <= 1e-8 && dq <= 1e-8, "v{rev}: dV {dv}, dθ {da}, dP {dp}, dQ {dq}");
    }
}

#[test]
fn revision_30_field_errors() {
    let t = revision_text(30);
    // Bus: I, NAME, BASKV, IDE, GL, BL, AREA, ZONE, VM, VA, OWNER.
    expect_field_error(&t, "     5,'BUS 5'", 4, "1.x", "bus", "GL");
    expect_field_error(&t, "     5,'BUS 5'", 5, "b", "bus", "BL");
    expect_field_error(&t, "     5,'BUS 5'", 6, "-1", "bus", "AREA");
    expect_field_error(&t, "     5,'BUS 5'", 8, "-1.0", "bus", "VM");
    expect_field_error(&t, "     5,'BUS 5'", 10, "x", "bus", "OWNER");
    // Load (no SCALE/INTRPT), generator (no WMOD/WPF), branch without MET.
    expect_field_error(&t, "     6,'1 ',1,", 11, "x", "load", "OWNER");
    expect_field_error(&t, "     2,'1 ',", 8, "-5", "generator", "MBASE");
    expect_field_error(&t, "     4,     6,", 13, "x", "branch", "ST");
    // Switched shunt after the VSC DC lines: I, MODSW, VSWHI, VSWLO, SWREM, RMPCT, RMIDNT, BINIT, N1, B1.
    expect_field_error(&t, "     5,0,1.05", 7, "q", "switched shunt", "BINIT");
    expect_field_error(&t, "     5,0,1.05", 4, "77", "switched shunt", "SWREM");
    expect_field_error(&t, "     5,0,1.05", 8, "1.5", "switched shunt", "N1");
}

#[test]
fn revision_30_bus_shunts_become_fixed_shunts() {
    let (t, line) = with_field(&revision_text(30), "     7,'BUS 7'", 4, "  3.000");
    let (t, _) = with_field(&t, "     7,'BUS 7'", 5, " -25.500");
    let net = parse(&t);
    assert_eq!(net.fixed_shunts.len(), 1);
    let f = &net.fixed_shunts[0];
    assert_eq!((f.bus, f.id.as_str(), f.in_service, f.gl_mw, f.bl_mvar, f.line), (7, "1", true, 3.0, -25.5, line));
}

#[test]
fn revision_31_field_errors() {
    let t = revision_text(31);
    // Bus: I, NAME, BASKV, IDE, AREA, ZONE, OWNER, VM, VA (no limits).
    expect_field_error(&t, "     5,'BUS 5'", 6, "-2", "bus", "OWNER");
    expect_field_error(&t, "     5,'BUS 5'", 7, "0.0", "bus", "VM");
    expect_field_error(&t, "     4,     6,", 13, "x", "branch", "ST");
    // Switched shunt after the FACTS devices, in the revision 30 layout.
    expect_field_error(&t, "     5,0,1.05", 5, "z", "switched shunt", "RMPCT");
    expect_field_error(&t, "     5,0,1.05", 9, "z", "switched shunt", "B1");
    // Transformer winding line: COD1 at field 6, as in 33.
    expect_field_error(&t, "1.000000, 16.500", 6, "c", "transformer", "COD1");
}

#[test]
fn revision_34_field_errors() {
    let t = revision_text(34);
    expect_field_error(&t, "GENERAL", 1, " THRSHZ=abc", "system-wide", "THRSHZ");
    expect_field_error(&t, "     5,'BUS 5'", 7, "x", "bus", "VM");
    expect_field_error(&t, "     6,'1 ',1,", 16, "2", "load", "DGENF");
    expect_field_error(&t, "     6,'1 ',1,", 14, "p", "load", "DGENP");
    expect_field_error(&t, "     2,'1 ',", 8, "0", "generator", "MBASE");
    // Branch: I, J, CKT, R, X, B, NAME, RATE1..RATE12, GI, BI, GJ, BJ, ST.
    expect_field_error(&t, "     4,     6,", 7, "r", "branch", "RATE1");
    expect_field_error(&t, "     4,     6,", 20, "x", "branch", "BI");
    expect_field_error(&t, "     4,     6,", 23, "x", "branch", "ST");
    // Winding line: RATE1-1..RATE1-12, COD1 at 15, CONT1 at 16, TAB1 at 22.
    expect_field_error(&t, "1.000000, 16.500", 15, "c", "transformer", "COD1");
    expect_field_error(&t, "1.000000, 16.500", 22, "t", "transformer", "TAB1");
    expect_field_error(&t, "     5,0,0,1,1.05", 9, "b", "switched shunt", "BINIT");
}

#[test]
fn revision_35_field_errors() {
    let t = revision_text(35);
    expect_field_error(&t, "     5,'1 ',1,", 16, "x", "load", "DGENF");
    // Generator: NREG after IREG, BASLOD after PB.
    expect_field_error(&t, "     2,'1 ',", 8, "n", "generator", "NREG");
    expect_field_error(&t, "     2,'1 ',", 9, "-1", "generator", "MBASE");
    expect_field_error(&t, "     2,'1 ',", 15, "s", "generator", "STAT");
    expect_field_error(&t, "     2,'1 ',", 19, "7", "generator", "BASLOD");
    expect_field_error(&t, "     2,'1 ',", 28, "w", "generator", "WMOD");
    expect_field_error(&t, "     4,     6,", 23, "x", "branch", "ST");
    // Winding line: NOD1 at 17 moves TAB1 to 23.
    expect_field_error(&t, "1.000000, 16.500", 23, "t", "transformer", "TAB1");
    // Switched shunt: I, ID, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREG, NREG, RMPCT, RMIDNT, BINIT, S1, N1, B1.
    expect_field_error(&t, "     5,'1 ',0,", 2, "m", "switched shunt", "MODSW");
    expect_field_error(&t, "     5,'1 ',0,", 7, "99", "switched shunt", "SWREG");
    expect_field_error(&t, "     5,'1 ',0,", 11, "b", "switched shunt", "BINIT");
    expect_field_error(&t, "     5,'1 ',0,", 12, "s", "switched shunt", "S1");
    expect_field_error(&t, "     5,'1 ',0,", 14, "b", "switched shunt", "B1");
}

#[test]
fn revision_35_switched_shunt_block_status_and_id() {
    let t = revision_text(35).replace(
        "     5,'1 ',0,0,1,1.05000,0.95000,     0,     0,100.0,'            ',    0.00,1,   1,   10.00",
        "     5,'SH',1,0,1,1.05000,0.95000,     0,     0,100.0,'            ',   20.00,0,   2,   10.00,1,   1,   20.00",
    );
    let s = &parse(&t).switched_shunts[0];
    assert_eq!((s.id.as_str(), s.mode, s.binit_mvar), ("SH", 1, 20.0));
    // Block 1 is out of service (S1 = 0): only block 2 can be switched.
    assert_eq!(s.blocks, vec![(1, 20.0)]);
}

#[test]
fn revision_35_switching_devices_are_branches_and_thrshz_is_read() {
    let t = revision_text(35)
        .replace(
            "0 / END OF SYSTEM SWITCHING DEVICE DATA",
            "     4,     5,'1 ', 0.00200,   100.00, 110.00, 120.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,     0,     1,     1,     2,'BRK 4-5'\n0 / END OF SYSTEM SWITCHING DEVICE DATA",
        )
        .replace("GENERAL, THRSHZ=0.0001,", "GENERAL, THRSHZ = 0.0005,");
    let net = parse(&t);
    assert_eq!(net.zero_impedance_threshold_pu, 0.0005);
    // The three-rating form some writers use: STAT after RATE3.
    let t3 = t.replace(
        "     4,     5,'1 ', 0.00200,   100.00, 110.00, 120.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,   0.00,     0,     1,     1,     2,'BRK 4-5'",
        "     4,     5,'1 ', 0.00200,   100.00, 110.00, 120.00,     0,     1,     1,     2,'BRK 4-5'",
    );
    let l = parse(&t3).lines.into_iter().find(|l| l.name == "BRK 4-5").expect("switching device");
    assert_eq!((l.x_pu, l.rate_a_mva, l.in_service), (0.002, 100.0, false));
    let l = net.lines.iter().find(|l| l.name == "BRK 4-5").expect("switching device");
    assert_eq!((l.from_bus, l.to_bus, l.r_pu, l.x_pu, l.rate_a_mva, l.in_service), (4, 5, 0.0, 0.002, 100.0, false));
    assert_eq!(net.lines[0].name, "LINE 4-5");
}

#[test]
fn revision_35_substation_data_is_skipped_with_a_warning() {
    let t = revision_text(35).replace(
        "0 / END OF SUBSTATION DATA",
        "1, 'SUB 1', 0.0, 0.0, 0.0\n@! NI, 'NAME', I, STATUS, VM, VA\n1, 'N1', 1, 1, 1.0, 0.0\n0 / END OF SUBSTATION NODE DATA\n0 / END OF SUBSTATION SWITCHING DEVICE DATA\n0 / END OF SUBSTATION EQUIPMENT TERMINAL DATA\n0 / END OF SUBSTATION DATA",
    );
    let net = parse(&t);
    assert_eq!(net.warnings.len(), 1, "{:?}", net.warnings);
    assert!(net.warnings[0].contains("substation data (2 records) skipped"), "{}", net.warnings[0]);
}

#[test]
fn revision_34_file_without_system_wide_data_is_read() {
    let t = revision_text(34);
    let start = t.find("GENERAL,").unwrap();
    let end = t.find("0 / END OF SYSTEM-WIDE DATA, BEGIN BUS DATA\n").unwrap() + "0 / END OF SYSTEM-WIDE DATA, BEGIN BUS DATA\n".len();
    let net = parse(&format!("{}{}", &t[..start], &t[end..]));
    assert_eq!(net.buses.len(), 9);
}

#[test]
fn revision_from_the_header_comment_when_rev_is_left_out() {
    let t = revision_text(30).replacen(
        "0,   100.00, 30, 0, 0, 60.00     / PSS(R)E-30 RAW",
        "0,   100.00     / PSS/E-30.3    WED, SEP 15 2021",
        1,
    );
    assert_eq!(parse(&t).version, 30);
    assert_eq!(revision_from_comment("0, 100 / PSS(tm)E-31 RAW"), Some(31));
    assert_eq!(revision_from_comment("0, 100 / no revision here"), None);
    for rev in ["29", "36"] {
        let e = err(&revision_text(35).replacen(", 35, 0, 0, 60.00", &format!(", {rev}, 0, 0, 60.00"), 1));
        assert!(e.contains(&format!("revision {rev} is not supported (supported: 30 to 35)")) && e.contains("t.raw:2"), "{e}");
    }
}

#[test]
fn a_short_revision_35_file_takes_the_defaults() {
    // Records cut short after their first fields, blank fields between commas, an empty
    // system-wide section and a blank second title line.
    let text = "0, 100.0, 35, 0, 0, 60.0 / short records
 two buses

0 / END OF SYSTEM-WIDE DATA, BEGIN BUS DATA
 10,'SOURCE', 138.0,3
 20,'SINK', 138.0,1
0 / END OF BUS DATA, BEGIN LOAD DATA
 20,'1 ',1,,,  30.0, 10.0
0 / END OF LOAD DATA, BEGIN FIXED SHUNT DATA
0 / END OF FIXED SHUNT DATA, BEGIN GENERATOR DATA
 10,'1 ', 30.0, 10.0
0 / END OF GENERATOR DATA, BEGIN BRANCH DATA
 10, 20,'1 ', 0.01, 0.05, 0.02
0 / END OF BRANCH DATA, BEGIN SYSTEM SWITCHING DEVICE DATA
0 / END OF SYSTEM SWITCHING DEVICE DATA, BEGIN TRANSFORMER DATA
0 / END OF TRANSFORMER DATA, BEGIN AREA DATA
0 / END OF AREA DATA, BEGIN TWO-TERMINAL DC DATA
0 / END OF TWO-TERMINAL DC DATA, BEGIN VOLTAGE SOURCE CONVERTER DATA
0 / END OF VOLTAGE SOURCE CONVERTER DATA, BEGIN IMPEDANCE CORRECTION DATA
0 / END OF IMPEDANCE CORRECTION DATA, BEGIN MULTI-TERMINAL DC DATA
0 / END OF MULTI-TERMINAL DC DATA, BEGIN MULTI-SECTION LINE DATA
0 / END OF MULTI-SECTION LINE DATA, BEGIN ZONE DATA
0 / END OF ZONE DATA, BEGIN INTER-AREA TRANSFER DATA
0 / END OF INTER-AREA TRANSFER DATA, BEGIN OWNER DATA
0 / END OF OWNER DATA, BEGIN FACTS CONTROL DEVICE DATA
0 / END OF FACTS CONTROL DEVICE DATA, BEGIN SWITCHED SHUNT DATA
0 / END OF SWITCHED SHUNT DATA, BEGIN GNE DEVICE DATA
0 / END OF GNE DEVICE DATA, BEGIN INDUCTION MACHINE DATA
0 / END OF INDUCTION MACHINE DATA, BEGIN SUBSTATION DATA
0 / END OF SUBSTATION DATA
Q
";
    let net = parse(text);
    assert_eq!((net.version, net.title[0].as_str(), net.title[1].as_str()), (35, "two buses", ""));
    let (l, g) = (&net.loads[0], &net.generators[0]);
    assert_eq!((l.area, l.zone, l.pl_mw, l.ql_mvar, l.in_service), (1, 1, 30.0, 10.0, true));
    assert_eq!((g.mbase_mva, g.vs_pu, g.qmax_mvar, g.in_service, g.rmpct), (100.0, 1.0, 9999.0, true, 100.0));
    assert_eq!((net.lines[0].b_pu, net.lines[0].in_service, net.lines[0].name.as_str()), (0.02, true, ""));
    let s = solve(&net, &PowerFlowOptions { flat_start: true, ..Default::default() }).unwrap();
    assert!(s.converged, "{:?}", s.message);
    assert!((s.gen_p_mw[0] - 30.0).abs() < 2.0 && s.vm[1] < 1.0);
}
