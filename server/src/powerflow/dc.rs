//! DC lines in the power flow: two-terminal (LCC) and VSC lines as converter P/Q loads at their
//! AC buses, recomputed from the AC voltages in the power flow's outer loop.
//!
//! Two-terminal lines (PSS/E's converter equations, per converter with NB bridges in series):
//!
//! * ideal no-load voltage `Vdo = (3√2/π) NB EBAS (TR/TAP) |V|` (kV, |V| the AC bus voltage, pu);
//! * `Vdr = Vdor cos α − NB (3/π XCR + 2 RCR) Id`, `Vdi = Vdoi cos γ − NB (3/π XCI + 2 RCI) Id`;
//! * DC line: `Vdr = Vdi + RDC Id`; the inverter holds the compounded voltage
//!   `Vdi + RCOMP Id = VSCHD` (RCOMP = 0: the inverter end, RCOMP = RDC: the rectifier end);
//! * MDC = 1: `Vdr Id = SETVL` (SETVL > 0, MW at the rectifier) or `Vdi Id = −SETVL` (at the
//!   inverter); MDC = 2: `Id = SETVL` amps;
//! * each converter draws `P = Vd Id` and `Q = P tan φ` with `cos φ = Vd / Vdo`; the inverter's P
//!   is negative (an injection). DC losses are `RDC Id²`.
//!
//! Converter transformer taps are held at their RAW values (TAP); the firing angle α and the
//! extinction angle γ move to meet the equations and must end within [ANMN, ANMX], else the power
//! flow reports the line and angle and does not converge (PSS/E would move the taps within
//! TMN/TMX and, at the angle limits, switch modes: not modelled).
//!
//! VSC lines: the MW-control converter (TYPE 2) feeds DCSET MW into its AC bus (PSS/E's sign:
//! negative DCSET draws from it, so it draws `P_mw = −DCSET`); the
//! DC-voltage converter (TYPE 1) holds DCSET kV and balances the MW: the DC current Id (from the
//! MW end to the voltage end) solves `(Vdv + RDC Id) Id = P_mw − loss_mw(Id)`; the voltage end
//! delivers `Vdv Id − loss_v(Id)` to its AC bus. Converter losses are
//! `max(ALOSS + BLOSS |Id|, MINLOSS)` kW. MODE 2: reactive power from the power factor ACSET,
//! `Q = |P| tan(acos |ACSET|)`, injected for ACSET > 0 and drawn for ACSET < 0. MODE 1: the power
//! flow holds the regulated bus (REMOT/NREG, else its own) at ACSET pu with the converter's Q
//! within MINQ..MAXQ, like a machine (PV bus, switching to PQ at a limit); here its Q is 0 and the
//! power flow fills in the solved value.

use crate::network::{DcConverter, Network, TwoTerminalDc, VscDc};

/// The result of one two-terminal DC line.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoTerminalResult {
    pub name: String,
    /// DC current, A.
    pub id_a: f64,
    /// DC voltages at the rectifier and inverter, kV.
    pub vdr_kv: f64,
    pub vdi_kv: f64,
    /// Firing and extinction angles, degrees.
    pub alpha_deg: f64,
    pub gamma_deg: f64,
    /// Active and reactive power drawn from the AC system at each end (the inverter's P is
    /// negative), MW and Mvar.
    pub p_rect_mw: f64,
    pub q_rect_mvar: f64,
    pub p_inv_mw: f64,
    pub q_inv_mvar: f64,
}

/// The result of one VSC DC line, per converter in record order.
#[derive(Debug, Clone, PartialEq)]
pub struct VscResult {
    pub name: String,
    /// DC current from the MW-control converter to the DC-voltage converter, A.
    pub id_a: f64,
    /// DC voltage at each converter, kV.
    pub vdc_kv: [f64; 2],
    /// Active and reactive power drawn from each AC bus (negative = injected), MW and Mvar.
    pub p_mw: [f64; 2],
    pub q_mvar: [f64; 2],
    /// Converter losses, MW.
    pub loss_mw: [f64; 2],
}

/// A converter's draw on its AC bus, MW and Mvar (load convention: negative = injection).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConverterLoad {
    pub bus: u32,
    pub p_mw: f64,
    pub q_mvar: f64,
}

const K_VDO: f64 = 3.0 * std::f64::consts::SQRT_2 / std::f64::consts::PI;

fn vdo_kv(c: &DcConverter, vm: f64) -> f64 {
    K_VDO * c.bridges * c.ebas_kv * c.tr / c.tap * vm
}

/// Commutation voltage drop per ampere, kV/A.
fn drop_kv_per_a(c: &DcConverter) -> f64 {
    c.bridges * (3.0 / std::f64::consts::PI * c.xc_ohm + 2.0 * c.rc_ohm) / 1000.0
}

/// The positive root of `a x² + b x = c` (b > 0, c ≥ 0), stable for a → 0.
fn positive_root(a: f64, b: f64, c: f64) -> Option<f64> {
    let d = b * b + 4.0 * a * c;
    if d < 0.0 {
        return None;
    }
    Some(2.0 * c / (b + d.sqrt()))
}

/// Solves a two-terminal line at AC voltages `vr`, `vi` (pu). Err names the line and what failed;
/// the angle limits are checked with `check_angles` only (the outer loop's early rounds may pass
/// through voltages at which an angle is outside its range).
pub fn solve_two_terminal(dc: &TwoTerminalDc, vr: f64, vi: f64, check_angles: bool) -> Result<TwoTerminalResult, String> {
    let name = &dc.name;
    let (r, rc) = (dc.rdc_ohm / 1000.0, dc.rcomp_ohm / 1000.0); // kV per A
    let id = match dc.mdc {
        2 => dc.setvl,
        _ => {
            // Vdr = VSCHD + (RDC − RCOMP) Id at the rectifier, Vdi = VSCHD − RCOMP Id at the inverter.
            let (a, p_kw) = if dc.setvl >= 0.0 { (r - rc, dc.setvl * 1000.0) } else { (-rc, -dc.setvl * 1000.0) };
            positive_root(a, dc.vschd_kv, p_kw)
                .ok_or_else(|| format!("DC line '{name}': no DC current carries SETVL = {} MW at VSCHD = {} kV", dc.setvl, dc.vschd_kv))?
        }
    };
    let vdi = dc.vschd_kv - rc * id;
    let vdr = vdi + r * id;
    let (vdor, vdoi) = (vdo_kv(&dc.rectifier, vr), vdo_kv(&dc.inverter, vi));
    let cos_alpha = (vdr + drop_kv_per_a(&dc.rectifier) * id) / vdor;
    let cos_gamma = (vdi + drop_kv_per_a(&dc.inverter) * id) / vdoi;
    let angle = |cos: f64, conv: &DcConverter, which: &str, what: &str| -> Result<f64, String> {
        let deg = if cos.abs() <= 1.0 { cos.acos().to_degrees() } else { f64::NAN };
        if check_angles && !(deg >= conv.angle_min_deg - 1e-9 && deg <= conv.angle_max_deg + 1e-9) {
            return Err(format!(
                "DC line '{name}': {which} {what} angle {} outside [{}, {}] degrees (cos = {cos:.6}) with the converter taps held at TAP (tap adjustment and mode switching are not modelled)",
                if deg.is_nan() { "undefined".to_string() } else { format!("{deg:.3}") },
                conv.angle_min_deg,
                conv.angle_max_deg
            ));
        }
        Ok(deg)
    };
    let alpha = angle(cos_alpha, &dc.rectifier, "rectifier", "firing")?;
    let gamma = angle(cos_gamma, &dc.inverter, "inverter", "extinction")?;
    let p_r = vdr * id / 1000.0;
    let p_i = vdi * id / 1000.0;
    let tan_phi = |vd: f64, vdo: f64| {
        let c = (vd / vdo).clamp(1e-6, 1.0);
        (1.0 - c * c).sqrt() / c
    };
    Ok(TwoTerminalResult {
        name: name.clone(),
        id_a: id,
        vdr_kv: vdr,
        vdi_kv: vdi,
        alpha_deg: alpha,
        gamma_deg: gamma,
        p_rect_mw: p_r,
        q_rect_mvar: p_r * tan_phi(vdr, vdor),
        p_inv_mw: -p_i,
        q_inv_mvar: p_i * tan_phi(vdi, vdoi),
    })
}

/// Converter loss, kW, at DC current `id` (A).
fn vsc_loss_kw(c: &crate::network::VscConverter, id: f64) -> f64 {
    (c.aloss_kw + c.bloss_kw_per_a * id.abs()).max(c.minloss_kw)
}

/// Solves a VSC line (its AC voltages do not enter: both converters are MODE 2 or hold Q).
pub fn solve_vsc(dc: &VscDc) -> Result<VscResult, String> {
    let name = &dc.name;
    let (m, v) = if dc.converters[0].kind == 2 { (0, 1) } else { (1, 0) };
    let (cm, cv) = (&dc.converters[m], &dc.converters[v]);
    let r = dc.rdc_ohm / 1000.0;
    let vv = cv.dcset;
    // DCSET > 0: the converter feeds DCSET MW into its AC bus (PSS/E's sign); it draws −DCSET.
    let p_kw = -cm.dcset * 1000.0;
    // (vv + r Id) Id = p_kw − loss_m(Id): fixed point on the loss (BLOSS·Id is small against Vdc·Id).
    let mut id = 0.0;
    for _ in 0..100 {
        let net_kw = p_kw - vsc_loss_kw(cm, id);
        let next = if net_kw >= 0.0 { positive_root(r, vv, net_kw) } else { positive_root(-r, vv, -net_kw).map(|x| -x) }
            .ok_or_else(|| format!("VSC DC line '{name}': no DC current carries DCSET = {} MW", cm.dcset))?;
        let done = (next - id).abs() <= 1e-12 * (1.0 + id.abs());
        id = next;
        if done {
            break;
        }
    }
    let vm_kv = vv + r * id;
    let loss = [vsc_loss_kw(cm, id) / 1000.0, vsc_loss_kw(cv, id) / 1000.0];
    let p_m = -cm.dcset;
    let p_v = -(vv * id / 1000.0 - loss[1]);
    let q = |c: &crate::network::VscConverter, p: f64| {
        if c.mode == 1 {
            return 0.0; // AC voltage control: the power flow holds the bus voltage and fills in Q.
        }
        let pf = c.acset.abs().clamp(1e-6, 1.0);
        let q = p.abs() * (1.0 - pf * pf).sqrt() / pf;
        if c.acset >= 0.0 {
            -q
        } else {
            q
        }
    };
    let mut res = VscResult { name: name.clone(), id_a: id, vdc_kv: [0.0; 2], p_mw: [0.0; 2], q_mvar: [0.0; 2], loss_mw: [0.0; 2] };
    res.vdc_kv[m] = vm_kv;
    res.vdc_kv[v] = vv;
    res.p_mw[m] = p_m;
    res.p_mw[v] = p_v;
    res.q_mvar[m] = q(cm, p_m);
    res.q_mvar[v] = q(cv, p_v);
    res.loss_mw[m] = loss[0];
    res.loss_mw[v] = loss[1];
    Ok(res)
}

/// All DC lines of a network solved at the voltages `vm` (pu, per bus in `Network::buses` order).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DcSolution {
    pub two_terminal: Vec<TwoTerminalResult>,
    pub vsc: Vec<VscResult>,
    pub loads: Vec<ConverterLoad>,
}

/// True when the network has a DC line in service.
pub fn has_dc(net: &Network) -> bool {
    net.two_terminal_dc.iter().any(|d| d.mdc != 0) || net.vsc_dc.iter().any(|d| d.mdc != 0)
}

/// Solves every in-service DC line at the AC voltages `vm`; `active` says which buses are
/// energised (a line with a converter on a de-energised bus is left out).
pub fn solve_all(net: &Network, vm: &[f64], active: &[bool], check_angles: bool) -> Result<DcSolution, String> {
    let mut out = DcSolution::default();
    let idx = |b: u32| net.bus_index(b).unwrap();
    for dc in net.two_terminal_dc.iter().filter(|d| d.mdc != 0) {
        let (r, i) = (idx(dc.rectifier.bus), idx(dc.inverter.bus));
        if !active[r] || !active[i] {
            continue;
        }
        let res = solve_two_terminal(dc, vm[r], vm[i], check_angles)?;
        out.loads.push(ConverterLoad { bus: dc.rectifier.bus, p_mw: res.p_rect_mw, q_mvar: res.q_rect_mvar });
        out.loads.push(ConverterLoad { bus: dc.inverter.bus, p_mw: res.p_inv_mw, q_mvar: res.q_inv_mvar });
        out.two_terminal.push(res);
    }
    for dc in net.vsc_dc.iter().filter(|d| d.mdc != 0) {
        if dc.converters.iter().any(|c| !active[idx(c.bus)]) {
            continue;
        }
        let res = solve_vsc(dc)?;
        for k in 0..2 {
            out.loads.push(ConverterLoad { bus: dc.converters[k].bus, p_mw: res.p_mw[k], q_mvar: res.q_mvar[k] });
        }
        out.vsc.push(res);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::raw::{parse_raw, read_raw};
    use crate::network::ybus::network_ybus;
    use crate::powerflow::{solve, PowerFlowOptions, PowerFlowSolution};
    use faer::c64;
    use std::path::PathBuf;

    fn close(a: f64, b: f64, tol: f64, what: &str) {
        assert!((a - b).abs() <= tol, "{what}: {a} vs expected {b} (diff {:e})", (a - b).abs());
    }

    fn case(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../cases/ieee9/hvdc").join(name)
    }

    fn lcc_line() -> TwoTerminalDc {
        let net = read_raw(&case("ieee9_lcc.raw")).unwrap();
        net.two_terminal_dc[0].clone()
    }

    /// Expected figures computed by hand (Python, double precision) from the converter equations
    /// of the module's documentation: 50 MW at the rectifier, VSCHD = 250 kV, RDC = 5 Ω, two
    /// bridges per converter, XC = 10 Ω, RC = 0.5 Ω, EBAS = 230 kV, TR = 0.44, TAP = 1, at
    /// |V| = 1.02 pu (rectifier) and 0.99 pu (inverter).
    #[test]
    fn two_terminal_power_control_matches_the_hand_computation() {
        let dc = lcc_line();
        assert_eq!((dc.mdc, dc.rectifier.bus, dc.inverter.bus, dc.meter), (1, 7, 5, 'I'));
        let r = solve_two_terminal(&dc, 1.02, 0.99, true).unwrap();
        close(r.id_a, 199.20633670830625, 1e-9, "Id");
        close(r.vdr_kv, 250.99603168354153, 1e-9, "Vdr");
        close(r.vdi_kv, 250.0, 1e-12, "Vdi");
        close(r.alpha_deg, 23.74609937607558, 1e-9, "alpha");
        close(r.gamma_deg, 20.049690259645747, 1e-9, "gamma");
        close(r.p_rect_mw, 50.0, 1e-9, "P rectifier");
        close(r.q_rect_mvar, 24.178732499070804, 1e-9, "Q rectifier");
        close(r.p_inv_mw, -49.80158417707656, 1e-9, "P inverter");
        close(r.q_inv_mvar, 20.63089807419849, 1e-9, "Q inverter");
        // DC losses = RDC Id².
        close(r.p_rect_mw + r.p_inv_mw, 5.0 * r.id_a * r.id_a / 1e6, 1e-12, "DC losses");
    }

    #[test]
    fn two_terminal_other_controls() {
        let mut dc = lcc_line();
        // Power at the inverter (SETVL < 0) with compounding to the rectifier end (RCOMP = RDC):
        // Vdr = VSCHD, Vdi = VSCHD − RDC·Id, Vdi·Id = 50 MW.
        dc.setvl = -50.0;
        dc.rcomp_ohm = 5.0;
        let r = solve_two_terminal(&dc, 1.02, 0.99, true).unwrap();
        close(r.vdr_kv, 250.0, 1e-9, "Vdr = VSCHD");
        close(-r.p_inv_mw, 50.0, 1e-9, "P inverter");
        close(r.vdi_kv, 250.0 - 5.0 * r.id_a / 1000.0, 1e-12, "Vdi");
        // Hand: (250 − 0.005 Id) Id = 50000 → Id = 200.80966...
        let id = (250.0 - (250.0f64 * 250.0 - 4.0 * 0.005 * 50_000.0).sqrt()) / (2.0 * 0.005);
        close(r.id_a, id, 1e-9, "Id");
        // Current control: Id = SETVL amps.
        dc.mdc = 2;
        dc.setvl = 150.0;
        dc.rcomp_ohm = 0.0;
        let r = solve_two_terminal(&dc, 1.02, 0.99, true).unwrap();
        close(r.id_a, 150.0, 0.0, "Id");
        close(r.p_rect_mw, (250.0 + 5.0 * 0.150) * 0.150, 1e-12, "P rectifier");
        // An angle outside its limits is reported, naming the line.
        let e = solve_two_terminal(&dc, 0.8, 0.99, true).unwrap_err();
        assert!(e.contains("DC 7-5") && e.contains("rectifier firing angle"), "{e}");
    }

    /// 40 MW drawn at bus 8 (DCSET = −40), 200 kV held at bus 6, RDC = 2 Ω, losses
    /// 100 kW + 0.5 kW/A (at least 50 kW) per converter, power factor 1 at bus 8 and 0.95 at bus 6.
    #[test]
    fn vsc_matches_the_hand_computation() {
        let net = read_raw(&case("ieee9_vsc.raw")).unwrap();
        let r = solve_vsc(&net.vsc_dc[0]).unwrap();
        close(r.id_a, 198.6090220087462, 1e-9, "Id");
        close(r.vdc_kv[0], 200.3972180440175, 1e-9, "Vdc at the MW end");
        close(r.vdc_kv[1], 200.0, 0.0, "Vdc at the voltage end");
        close(r.p_mw[0], 40.0, 0.0, "P at bus 8");
        close(r.p_mw[1], -39.52249989074487, 1e-9, "P at bus 6");
        close(r.q_mvar[0], 0.0, 1e-12, "Q at bus 8");
        close(r.q_mvar[1], -12.990417511021192, 1e-9, "Q at bus 6 (injected)");
        close(r.loss_mw[0], 0.1993045110043731, 1e-12, "loss at bus 8");
        let dc_loss = 2.0 * r.id_a * r.id_a / 1e6;
        close(r.p_mw[0] + r.p_mw[1], r.loss_mw[0] + r.loss_mw[1] + dc_loss, 1e-12, "MW balance");
    }

    /// At every bus the injected power V conj(Y V) equals generation − load − converter draw.
    fn check_bus_balance(net: &Network, pf: &PowerFlowSolution, tol_mva: f64) {
        let y = network_ybus(net);
        let v: Vec<c64> = pf.vm.iter().zip(&pf.va).map(|(&m, &a)| c64::from_polar(m, a)).collect();
        let mut i = vec![c64::new(0.0, 0.0); v.len()];
        y.mul_into(&v, &mut i);
        let s = net.sbase_mva;
        for (k, b) in net.buses.iter().enumerate() {
            let inj = v[k] * i[k].conj() * s;
            let mut p = 0.0;
            let mut q = 0.0;
            for (g, gen) in net.generators.iter().enumerate().filter(|(_, g)| g.bus == b.number && g.in_service) {
                let _ = gen;
                p += pf.gen_p_mw[g];
                q += pf.gen_q_mvar[g];
            }
            for l in net.loads.iter().filter(|l| l.bus == b.number && l.in_service) {
                p -= l.pl_mw;
                q -= l.ql_mvar;
            }
            for c in pf.dc.loads.iter().filter(|c| c.bus == b.number) {
                p -= c.p_mw;
                q -= c.q_mvar;
            }
            close(inj.re, p, tol_mva, &format!("P balance at bus {}", b.number));
            close(inj.im, q, tol_mva, &format!("Q balance at bus {}", b.number));
        }
    }

    fn tight() -> PowerFlowOptions {
        PowerFlowOptions { tolerance_mva: 1e-8, ..Default::default() }
    }

    #[test]
    fn ieee9_with_a_two_terminal_line_solves_and_balances() {
        let net = read_raw(&case("ieee9_lcc.raw")).unwrap();
        for flat in [false, true] {
            let pf = solve(&net, &PowerFlowOptions { flat_start: flat, ..tight() }).unwrap();
            assert!(pf.converged, "{:?}", pf.message);
            let r = &pf.dc.two_terminal[0];
            // The reported line is the converter equations at the solved voltages.
            let (i7, i5) = (net.bus_index(7).unwrap(), net.bus_index(5).unwrap());
            let again = solve_two_terminal(&net.two_terminal_dc[0], pf.vm[i7], pf.vm[i5], true).unwrap();
            assert_eq!(r, &again);
            close(r.p_rect_mw, 50.0, 1e-9, "P rectifier");
            close(r.p_rect_mw + r.p_inv_mw, 5.0 * r.id_a * r.id_a / 1e6, 1e-12, "DC losses");
            check_bus_balance(&net, &pf, 1e-6);
            println!(
                "LCC 7-5 (flat {flat}): Id {:.4} A, Vdr {:.4} kV, alpha {:.4} deg, gamma {:.4} deg, Pr {:.4} MW, Qr {:.4} Mvar, Pi {:.4} MW, Qi {:.4} Mvar, V7 {:.5}, V5 {:.5}, iterations {}",
                r.id_a, r.vdr_kv, r.alpha_deg, r.gamma_deg, r.p_rect_mw, r.q_rect_mvar, r.p_inv_mw, r.q_inv_mvar, pf.vm[i7], pf.vm[i5], pf.iterations
            );
        }
        // Blocked (MDC = 0): the case solves as the plain 9-bus case.
        let mut blocked = net.clone();
        blocked.two_terminal_dc[0].mdc = 0;
        let pf = solve(&blocked, &tight()).unwrap();
        let plain = solve(&read_raw(&case("../ieee9.raw")).unwrap(), &tight()).unwrap();
        assert!(pf.dc.loads.is_empty());
        for (a, b) in pf.vm.iter().zip(&plain.vm) {
            close(*a, *b, 1e-12, "blocked DC line");
        }
    }

    #[test]
    fn ieee9_with_a_vsc_line_solves_and_balances() {
        let net = read_raw(&case("ieee9_vsc.raw")).unwrap();
        let pf = solve(&net, &tight()).unwrap();
        assert!(pf.converged, "{:?}", pf.message);
        assert_eq!(pf.dc.vsc[0], solve_vsc(&net.vsc_dc[0]).unwrap());
        check_bus_balance(&net, &pf, 1e-6);
    }

    #[test]
    fn flat_10_s_dynamic_runs_with_dc_lines() {
        use crate::dynamics::{build, SimOptions};
        use crate::io::dyr::{read_dyr, DyrOptions};
        let dyr = read_dyr(&case("../ieee9.dyr"), &DyrOptions::default()).unwrap();
        let vsc = std::fs::read_to_string(case("ieee9_vsc.raw")).unwrap();
        let mode1 = vsc.replacen("     6,1,2,  200.000, 0.95000", "     6,1,1,  200.000, 1.03000", 1);
        for name in ["ieee9_lcc.raw", "ieee9_vsc.raw", "VSC MODE 1"] {
            let net = if name == "VSC MODE 1" { parse_raw(&mode1, "m1.raw").unwrap() } else { read_raw(&case(name)).unwrap() };
            let mut sim = build(&net, &dyr, SimOptions::default()).unwrap();
            assert!(sim.init_report.network_mismatch_pu < 1e-6, "{name}: t=0 mismatch {}", sim.init_report.network_mismatch_pu);
            let v0: Vec<f64> = sim.bus_voltages().iter().map(|v| v.norm()).collect();
            let mut worst: f64 = 0.0;
            sim.run_until(10.0, |s| {
                for (a, b) in s.bus_voltages().iter().zip(&v0) {
                    worst = worst.max((a.norm() - b).abs());
                }
            })
            .unwrap();
            println!("{name}: flat 10 s run, max |V - V0| = {worst:.2e} pu");
            assert!(worst < 1e-4, "{name}: drift {worst}");
        }
    }

    fn err(text: &str) -> String {
        parse_raw(text, "bad.raw").unwrap_err().to_string()
    }

    #[test]
    fn bad_dc_records_name_file_line_and_field() {
        let good = std::fs::read_to_string(case("ieee9_lcc.raw")).unwrap();
        let line_of = |pat: &str| good.lines().position(|l| l.contains(pat)).unwrap() + 1;
        let first = line_of("'DC 7-5'");
        let cases = [
            ("'DC 7-5',1,   5.0000", "'DC 7-5',7,   5.0000", first, "MDC"),
            ("'DC 7-5',1,   5.0000,   50.000,  250.000", "'DC 7-5',1,   5.0000,   50.000,  -250.000", first, "VSCHD"),
            ("     7,2,  45.00,   5.00", "     77,2,  45.00,   5.00", first + 1, "IPR"),
            ("     7,2,  45.00,   5.00", "     7,0,  45.00,   5.00", first + 1, "NBR"),
            ("     5,2,  45.00,  15.00", "     5,2,  10.00,  15.00", first + 2, "ANMNI"),
            (
                "     5,2,  45.00,  15.00,   0.5000,  10.0000, 230.000",
                "     5,2,  45.00,  15.00,   0.5000,  10.0000, 0.0",
                first + 2,
                "EBASI",
            ),
            ("0.00625,     0,     0,     0,'1 ', 0.0000\n     5", "0.00625,     0,     0,     0,'1 ', 2.0000\n     5", first + 1, "XCAPR"),
            (
                "     5,2,  45.00,  15.00,   0.5000,  10.0000, 230.000, 0.44000",
                "     5,2,  45.00,  15.00,   0.5000,  10.0000, 230.000, x",
                first + 2,
                "TRI",
            ),
        ];
        for (from, to, line, field) in cases {
            assert!(good.contains(from), "{from}");
            let e = err(&good.replacen(from, to, 1));
            assert!(e.contains(&format!("bad.raw:{line}")) && e.contains(field), "{to}: {e}");
        }
        let vsc = std::fs::read_to_string(case("ieee9_vsc.raw")).unwrap();
        let first = vsc.lines().position(|l| l.contains("'VSC 8-6'")).unwrap() + 1;
        let cases = [
            ("     6,1,2,  200.000", "     6,2,2,  200.000", first, "TYPE"),
            ("     6,1,2,  200.000", "     6,1,2,  -200.000", first + 2, "DCSET"),
            ("     6,1,2,  200.000, 0.95000", "     6,1,2,  200.000, 1.5", first + 2, "ACSET"),
            ("     8,2,2,", "     8,2,3,", first + 1, "MODE"),
            ("     8,2,2,", "     18,2,2,", first + 1, "IBUS"),
        ];
        for (from, to, line, field) in cases {
            assert!(vsc.contains(from), "{from}");
            let e = err(&vsc.replacen(from, to, 1));
            assert!(e.contains(&format!("bad.raw:{line}")) && e.contains(field), "{to}: {e}");
        }
    }

    /// MODE 1 at bus 6: the converter holds |V6| = 1.03 pu with its Q; with MAXQ/MINQ = ±5 Mvar it
    /// sits at a limit and V6 is free.
    #[test]
    fn vsc_ac_voltage_control() {
        let text = std::fs::read_to_string(case("ieee9_vsc.raw")).unwrap();
        let from = "     6,1,2,  200.000, 0.95000, 100.000,   0.5000,  50.000, 100.000, 1000.000, 1.00000,  50.000, -50.000";
        assert!(text.contains(from));
        let net = parse_raw(&text.replacen(from, &from.replacen("6,1,2,  200.000, 0.95000", "6,1,1,  200.000, 1.03000", 1), 1), "m1.raw")
            .unwrap();
        let pf = solve(&net, &tight()).unwrap();
        assert!(pf.converged, "{:?}", pf.message);
        let i6 = net.bus_index(6).unwrap();
        close(pf.vm[i6], 1.03, 1e-9, "V6 held");
        let q6 = pf.dc.vsc[0].q_mvar[1];
        assert!(q6 < -1.0 && q6 > -50.0, "converter Q {q6}");
        check_bus_balance(&net, &pf, 1e-6);
        println!("VSC MODE 1 at bus 6: Q = {q6:.4} Mvar drawn (negative = injected)");
        // P is as in MODE 2 (the AC voltage does not enter the DC side).
        close(pf.dc.vsc[0].p_mw[1], -39.52249989074487, 1e-9, "P at bus 6");

        let limited = text.replacen(
            from,
            &from.replacen("6,1,2,  200.000, 0.95000", "6,1,1,  200.000, 1.03000", 1).replace("50.000, -50.000", "5.000, -5.000"),
            1,
        );
        let net = parse_raw(&limited, "m1.raw").unwrap();
        let pf = solve(&net, &tight()).unwrap();
        assert!(pf.converged, "{:?}", pf.message);
        close(pf.dc.vsc[0].q_mvar[1], -5.0, 1e-6, "Q at MAXQ");
        assert!(pf.vm[i6] < 1.03 - 1e-4, "V6 {} below its set point at the limit", pf.vm[i6]);
        check_bus_balance(&net, &pf, 1e-6);

        // At a bus with a machine in service it is refused, naming the line.
        let at_gen =
            text.replacen("     8,2,2,", "     2,2,2,", 1).replacen("     6,1,2,  200.000, 0.95000", "     3,1,1,  200.000, 1.00000", 1);
        let pf = solve(&parse_raw(&at_gen, "g.raw").unwrap(), &PowerFlowOptions::default()).unwrap();
        assert!(!pf.converged && pf.message.as_deref().unwrap_or("").contains("MODE 1"), "{:?}", pf.message);
    }

    /// The DC records in the layouts of revisions 30 (integer I for the two-terminal line) and 35
    /// (ND after IC; VSREG, NREG before RMPCT) read and solve as the revision 33 files do.
    #[test]
    fn dc_records_in_revisions_30_and_35() {
        let rev = |v: u32| std::fs::read_to_string(case(&format!("../revisions/ieee9_v{v}.raw"))).unwrap();
        let lcc33 = solve(&read_raw(&case("ieee9_lcc.raw")).unwrap(), &tight()).unwrap();
        let vsc33 = solve(&read_raw(&case("ieee9_vsc.raw")).unwrap(), &tight()).unwrap();
        let lcc = |name: &str, nd: &str| {
            format!(
                "{name},1,   5.0000,   50.000,  250.000,   0.000,   0.0000,   0.0000,'I',   0.000,20,1.00000\n\
                 7,2,45.00,5.00,0.5000,10.0000,230.000,0.44000,1.00000,1.10000,0.90000,0.00625,0,{nd}0,0,'1 ',0.0000\n\
                 5,2,45.00,15.00,0.5000,10.0000,230.000,0.44000,1.00000,1.10000,0.90000,0.00625,0,{nd}0,0,'1 ',0.0000\n"
            )
        };
        let vsc = |reg: &str| {
            format!(
                "'VSC 8-6',1,2.0000,1,1.0,0,1.0,0,1.0,0,1.0\n\
                 8,2,2,-40.000,1.00000,100.000,0.5000,50.000,100.000,1000.000,1.00000,50.000,-50.000,{reg}100.0\n\
                 6,1,2,200.000,0.95000,100.000,0.5000,50.000,100.000,1000.000,1.00000,50.000,-50.000,{reg}100.0\n"
            )
        };
        for (v, name, nd, reg) in [(30, "1", "", "0,"), (35, "'DC 7-5'", "0,", "0,0,")] {
            let text = rev(v);
            let at = "BEGIN TWO-TERMINAL DC DATA\n";
            assert!(text.contains(at), "v{v}");
            let with_lcc = text.replacen(at, &format!("{at}{}", lcc(name, nd)), 1);
            let net = parse_raw(&with_lcc, "lcc.raw").unwrap();
            let pf = solve(&net, &tight()).unwrap();
            assert!(pf.converged, "v{v}: {:?}", pf.message);
            let (a, b) = (&pf.dc.two_terminal[0], &lcc33.dc.two_terminal[0]);
            close(a.alpha_deg, b.alpha_deg, 1e-9, &format!("v{v} alpha"));
            close(a.q_inv_mvar, b.q_inv_mvar, 1e-9, &format!("v{v} Q inverter"));
            let at = "BEGIN VOLTAGE SOURCE CONVERTER DATA\n";
            let with_vsc = text.replacen(at, &format!("{at}{}", vsc(reg)), 1);
            let pf = solve(&parse_raw(&with_vsc, "vsc.raw").unwrap(), &tight()).unwrap();
            assert!(pf.converged, "v{v}: {:?}", pf.message);
            assert_eq!(pf.dc.vsc[0].p_mw, vsc33.dc.vsc[0].p_mw, "v{v}");
            assert_eq!(pf.dc.vsc[0].q_mvar, vsc33.dc.vsc[0].q_mvar, "v{v}");
        }
    }
}
