//! Synchronous machine models (the rotor and stator of a generator): GENCLS, GENROU, GENROE,
//! GENSAL, GENSAE.
//!
//! One file per PSS/E model; the family enum below has one variant per model. Each model
//! implements [`DynamicModel`](crate::models::interface::DynamicModel) and [`MachineModel`]
//! (`models::interface`).
//!
//! **State layout contract.** Every machine's state slice starts with
//! `x[0] = δ` (rotor angle, rad, network frame) and `x[1] = Δω` (speed deviation, pu); the engine
//! reads them at [`DELTA`] and [`SPEED_DEV`] without asking the model. The model-specific states
//! follow (see each model's `STATES`).
//!
//! **Rotor frame** (docs/models.md#per-unit-and-signs): the q axis sits at δ in the network frame, so a network
//! phasor X has dq components `Xd + jXq = X·exp(−j(δ − π/2))` ([`to_dq`]) and back
//! `X = (Xd + jXq)·exp(j(δ − π/2))` ([`rotor_frame`]). GENCLS is the exception: its E' sits at δ
//! itself (docs/models.md#gencls).
//!
//! **Source impedance.** `zsorce` is the RAW ZR + jZX on MBASE. Ra = ZR for every model; GENROU and
//! GENSAL take the reactance from the DYR X''d (PSS/E requires ZX = X''d; the engine should log a
//! mismatch), GENCLS uses ZSORCE as it is.

pub mod csvgn1;
pub mod gencls;
pub mod genroe;
pub mod genrou;
pub mod gensae;
pub mod gensal;

pub use csvgn1::Csvgn1Params;
pub use gencls::GenclsParams;
pub use genroe::GenroeParams;
pub use genrou::GenrouParams;
pub use gensae::GensaeParams;
pub use gensal::GensalParams;

use std::f64::consts::FRAC_PI_2;

use faer::c64;

use crate::models::interface::{DynamicModel, MachineModel, MachineOutputs, NortonSource};
use crate::models::params::family_enum;

family_enum! {
    /// Parameters of one machine model, one variant per PSS/E model.
    pub enum MachineParams => Machine {
        /// GENCLS: classical machine.
        Gencls(GenclsParams),
        /// GENROU: round-rotor machine.
        Genrou(GenrouParams),
        /// GENSAL: salient-pole machine.
        Gensal(GensalParams),
        /// GENROE: round-rotor machine, exponential saturation (GENROU's equations).
        Genroe(GenroeParams),
        /// GENSAE: salient-pole machine, exponential saturation (GENSAL's equations).
        Gensae(GensaeParams),
        /// CSVGN1: static var compensator (PSS/E files it with the machine models).
        Csvgn1(Csvgn1Params),
    }
}

/// `each_machine!(params, p => expr)`: `expr` for the model inside, by static dispatch.
macro_rules! each_machine {
    ($params:expr, $p:ident => $e:expr) => {
        match $params {
            MachineParams::Gencls($p) => $e,
            MachineParams::Genrou($p) => $e,
            MachineParams::Gensal($p) => $e,
            MachineParams::Genroe($p) => $e,
            MachineParams::Gensae($p) => $e,
            MachineParams::Csvgn1($p) => $e,
        }
    };
}

impl MachineParams {
    /// The model behind these parameters, as a trait object.
    pub fn model(&self) -> &dyn MachineModel {
        each_machine!(self, p => p)
    }

    /// The constants the model derives from its parameters, for the `*_with` calls below (only
    /// GENROU has any worth storing: it is most of the machines of large cases; GENROE runs
    /// GENROU's equations with them).
    pub fn consts(&self) -> MachineConsts {
        match self {
            Self::Genrou(p) => MachineConsts::Genrou(p.consts()),
            Self::Genroe(p) => MachineConsts::Genroe(p.consts()),
            Self::Gensal(p) => MachineConsts::Gensal(p.saturation()),
            _ => MachineConsts::None,
        }
    }

    // The step loop's calls, by static dispatch: the match is one predictable branch and the
    // model's code can inline into the loop, where a trait object costs an indirect call each.
    // `c` is `self.consts()`, computed once per unit.

    /// `v` is the engine's latest estimate of the terminal voltage (read only by models whose
    /// source depends on it, [`MachineModel::source_depends_on_voltage`]).
    #[inline]
    pub fn norton_source_with(&self, c: &MachineConsts, zsorce: c64, x: &[f64], v: c64) -> NortonSource {
        match (self, c) {
            (Self::Csvgn1(p), _) => p.norton_source_at(zsorce, x, v),
            (Self::Genrou(p), MachineConsts::Genrou(c)) => p.norton_source_with(c, x),
            (Self::Genroe(_), MachineConsts::Genroe(c)) => c.machine.norton_source_with(&c.consts, x),
            _ => each_machine!(self, p => p.norton_source(zsorce, x)),
        }
    }
    /// `ys` is [`stator_admittance`] of the model's source impedance at `zsorce`.
    #[inline]
    pub fn outputs_at_with(&self, c: &MachineConsts, zsorce: c64, ys: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        match (self, c) {
            (Self::Genrou(p), MachineConsts::Genrou(c)) => p.outputs_at_with(c, ys, source, x, v),
            (Self::Genroe(_), MachineConsts::Genroe(c)) => c.machine.outputs_at_with(&c.consts, ys, source, x, v),
            (Self::Gensal(p), MachineConsts::Gensal(sat)) => p.outputs_at_with(sat, ys, source, x, v),
            _ => each_machine!(self, p => p.outputs_at(zsorce, source, x, v)),
        }
    }
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn derivatives_with(&self, c: &MachineConsts, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        match (self, c) {
            (Self::Genrou(p), MachineConsts::Genrou(c)) => p.derivatives_with(c, x, out, efd, pmech, omega0, dx),
            (Self::Genroe(_), MachineConsts::Genroe(c)) => c.machine.derivatives_with(&c.consts, x, out, efd, pmech, omega0, dx),
            // (GENCLS as an infinite bus writes zero derivatives itself.)
            _ => each_machine!(self, p => p.derivatives(x, out, efd, pmech, omega0, dx)),
        }
    }
    #[inline]
    pub fn enforce_limits(&self, x: &mut [f64]) {
        each_machine!(self, p => p.enforce_limits(x))
    }
}

/// Constants derived from a machine's parameters once ([`MachineParams::consts`]).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // one per unit, beside parameters of that size
pub enum MachineConsts {
    None,
    Genrou(genrou::GenrouConsts),
    Genroe(genroe::GenroeConsts),
    /// GENSAL's saturation curve (a square root and three divisions from S(1.0), S(1.2)).
    Gensal(gensal::SalientSaturation),
}

/// Index of the rotor angle δ (rad) in every machine's state slice.
pub const DELTA: usize = 0;
/// Index of the speed deviation Δω (pu) in every machine's state slice.
pub const SPEED_DEV: usize = 1;

/// Network frame → rotor dq frame: `Xd + jXq = X·exp(−j(δ − π/2))`.
pub fn to_dq(x: c64, delta: f64) -> c64 {
    x * c64::from_polar(1.0, FRAC_PI_2 - delta)
}

/// The unit phasor `exp(j(δ − π/2))` that rotates the dq frame onto the network frame
/// (dq → network: `x·r`; `to_dq(x, δ) = x·conj(r)`): one sin/cos for several rotations.
#[inline]
pub fn rotor_frame(delta: f64) -> c64 {
    // exp(j(δ − π/2)) = sin δ − j cos δ.
    let (sin, cos) = sin_cos(delta);
    c64::new(sin, -cos)
}

/// `(sin x, cos x)` to within a few units in the last place (|error| < 4e-16), without a branch
/// on the quadrant: every machine needs it at every network solution, and the C library's
/// `sincos` (table lookups, a rounding-mode guard, a branch per range) took a third of the
/// Norton-source pass. The argument is reduced by π/2 in three parts (Cody–Waite: the first two
/// have 33 significant bits, so k·P1 and k·P2 are exact for |k| < 2²⁰), then sin and cos of the
/// remainder |r| ≤ π/4 are their Taylor series to r¹⁵ and r¹⁶ (the first term left out is below
/// 5e-17). Arguments beyond ±1e5 rad (or not finite) go to the library.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    const P1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000); // π/2 to 33 bits
    const P2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000); // the next 33 bits
    const P3: f64 = f64::from_bits(0x3BA3_198A_2E03_7073); // the rest, to double precision
                                                           // Adding and taking away 1.5·2⁵² rounds to the nearest whole number (|x·2/π| < 2⁵¹).
    const ROUND: f64 = 6_755_399_441_055_744.0;
    if !(x.abs() <= 1e5) {
        return x.sin_cos();
    }
    let k = (x * std::f64::consts::FRAC_2_PI + ROUND) - ROUND;
    let r = ((x - k * P1) - k * P2) - k * P3;
    let z = r * r;
    // The series in z = r² by Estrin's scheme (pairs, then pairs of pairs: a chain of five
    // operations instead of Horner's fifteen), coefficients ∓1/3!, ±1/5!, … ∓1/15! for sin and
    // ∓1/2!, ±1/4!, … ±1/16! for cos.
    let (z2, z4) = (z * z, z * z * (z * z));
    let sin_series = (-1.0 / 6.0 + z * (1.0 / 120.0))
        + z2 * (-1.0 / 5040.0 + z * (1.0 / 362_880.0))
        + z4 * ((-1.0 / 39_916_800.0 + z * (1.0 / 6_227_020_800.0)) + z2 * (-1.0 / 1_307_674_368_000.0));
    let cos_series = (-0.5 + z * (1.0 / 24.0))
        + z2 * (-1.0 / 720.0 + z * (1.0 / 40_320.0))
        + z4 * ((-1.0 / 3_628_800.0 + z * (1.0 / 479_001_600.0)) + z2 * (-1.0 / 87_178_291_200.0 + z * (1.0 / 20_922_789_888_000.0)));
    let sin_r = r + (r * z) * sin_series;
    let cos_r = 1.0 + z * cos_series;
    // x = r + qπ/2: sin x is sin r, cos r, −sin r, −cos r for q = 0, 1, 2, 3 (mod 4), and cos x
    // is sin of the next quadrant; the pick and the sign are bit operations, not branches.
    let q = k as i64;
    let pair = [sin_r, cos_r];
    let pick = |q: i64| f64::from_bits(pair[(q & 1) as usize].to_bits() ^ (((q as u64 >> 1) & 1) << 63));
    (pick(q), pick(q + 1))
}

/// The admittance `1/Zs` of a source impedance, as [`stator_outputs`] takes it (the engine keeps
/// it per unit: a complex division costs a real division and several multiplications at every
/// evaluation).
pub fn stator_admittance(zs: c64) -> c64 {
    c64::new(1.0, 0.0) / zs
}

/// Terminal current and power of a source `e` behind `zs` at terminal voltage `v`, given
/// `ys = 1/Zs` ([`stator_admittance`]): `I = (E − V)·Ys`, `P + jQ = V·I*`. The model fills in
/// TELEC and XADIFD.
pub(crate) fn stator_outputs(e: c64, ys: c64, v: c64, x: &[f64]) -> MachineOutputs {
    let i = (e - v) * ys;
    let s = v * i.conj();
    MachineOutputs {
        v,
        eterm: v.norm_sqr().sqrt(),
        i,
        pelec: s.re,
        qelec: s.im,
        telec: 0.0,
        xadifd: 0.0,
        speed_dev: x[SPEED_DEV],
        angle: x[DELTA],
        i_dq: c64::new(0.0, 0.0),
        xaqi1q: 0.0,
    }
}

/// Shared fixtures for the machine tests.
#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    use crate::io::dyr::{read_dyr, DyrOptions};
    use crate::io::raw::read_raw;
    use crate::models::interface::MachineInit;
    use crate::models::ModelParams;
    use std::path::PathBuf;

    /// A realistic operating point: V = 1.02∠10°, S = 0.8 + j0.3 pu on MBASE. Returns (V, I).
    pub fn operating_point() -> (c64, c64) {
        let v = c64::from_polar(1.02, 10f64.to_radians());
        let s = c64::new(0.8, 0.3);
        (v, (s / v).conj())
    }

    /// Initialises `m` at (V, I) and checks the steady state, the outputs and the Norton source.
    /// Returns the states, the init result and the outputs at t = 0.
    pub fn check_equilibrium(m: &dyn MachineModel, zsorce: c64, v: c64, i: c64) -> (Vec<f64>, MachineInit, MachineOutputs) {
        let n = m.n_states();
        assert!(n >= 2 && m.state_names()[DELTA] == "delta" && m.state_names()[SPEED_DEV] == "speed_dev");
        let mut x = vec![f64::NAN; n];
        let init = m.init(zsorce, v, i, &mut x);
        assert!(x.iter().all(|s| s.is_finite()), "{x:?}");
        let out = m.outputs(zsorce, &x, v);
        let s = v * i.conj();
        // I = (E'' − V)/Zs amplifies rounding by 1/|Zs| (1e5 for an infinite bus behind 1e-5).
        let tol = 1e-12 * (1.0 + 1e-2 / m.source_impedance(zsorce).norm());
        assert!((out.pelec - s.re).abs() < tol, "P {} vs {}", out.pelec, s.re);
        assert!((out.qelec - s.im).abs() < tol, "Q {} vs {}", out.qelec, s.im);
        assert!((out.i - i).norm() < tol, "I {} vs {}", out.i, i);
        // The Norton source reproduces the terminal current.
        let i_norton = (m.norton_voltage(zsorce, &x) - v) / m.source_impedance(zsorce);
        assert!((i_norton - i).norm() < tol);
        assert_eq!((out.speed_dev, out.angle), (0.0, x[DELTA]));
        let mut dx = vec![f64::NAN; n];
        m.derivatives(&x, &out, init.efd0, init.pmech0, 2.0 * std::f64::consts::PI * 60.0, &mut dx);
        for (k, d) in dx.iter().enumerate() {
            assert!(d.abs() < 1e-10, "d{}/dt = {d:e}", m.state_names()[k]);
        }
        (x, init, out)
    }

    /// `shared/validation/psse`, or None (after printing SKIPPED) when absent outside CI.
    pub fn validation_dir() -> Option<PathBuf> {
        let dir = std::env::var_os("GRIDSIM_SHARED_DIR")
            .map(|d| PathBuf::from(d).join("validation/psse"))
            .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/validation/psse")));
        if dir.is_dir() {
            return Some(dir);
        }
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{} not found (set GRIDSIM_SHARED_DIR)", dir.display());
        }
        eprintln!("SKIPPED: {} not found (set GRIDSIM_SHARED_DIR)", dir.display());
        None
    }

    /// The machine at `bus` in `dyr`, with its RAW ZSORCE and terminal V and I (MBASE) from the
    /// RAW's stored solution, and PSS/E's initial angle (first value of column 2 of `csv`, deg).
    pub struct PsseCase {
        pub model: MachineParams,
        pub zsorce: c64,
        pub v: c64,
        pub i: c64,
        pub delta0_deg: f64,
    }

    pub fn psse_case(dir: &std::path::Path, raw: &str, dyr: &str, csv: &str, bus: u32) -> PsseCase {
        let net = read_raw(&dir.join(raw)).unwrap_or_else(|e| panic!("{e}"));
        let b = &net.buses[net.bus_index(bus).unwrap()];
        let g = &net.generators[net.generator_index(bus, "1").unwrap()];
        let v = c64::from_polar(b.vm, b.va_deg.to_radians());
        let s_sys = c64::new(g.pg_mw, g.qg_mvar) / net.sbase_mva;
        let i = (s_sys / v).conj() * (net.sbase_mva / g.mbase_mva);
        let data = read_dyr(&dir.join(dyr), &DyrOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let rec = data.records.iter().find(|r| r.bus == bus).unwrap();
        let ModelParams::Machine(model) = rec.model.clone() else { panic!("not a machine") };
        let text = std::fs::read_to_string(dir.join(csv)).unwrap();
        let first = text.lines().find(|l| !l.trim().is_empty()).unwrap();
        let delta0_deg: f64 = first.split(',').nth(1).unwrap().trim().parse().unwrap();
        PsseCase { model, zsorce: c64::new(g.zr_pu, g.zx_pu), v, i, delta0_deg }
    }

    /// δ0 (deg) of the case's machine after `init`, with the equilibrium checked.
    pub fn delta0_deg(case: &PsseCase) -> f64 {
        let (x, _, _) = check_equilibrium(case.model.model(), case.zsorce, case.v, case.i);
        x[DELTA].to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::test_support::{psse_case, validation_dir};
    use super::*;
    use crate::io::raw::read_raw;
    use std::path::Path;

    #[test]
    fn sin_cos_agrees_with_the_library() {
        // Every quadrant and its edges (where the reduction cancels most), both signs, the
        // angles rotors reach in long runs, and the hand-over to the library beyond ±1e5 rad.
        let mut worst: f64 = 0.0;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            let err = (s - s0).abs().max((c - c0).abs());
            assert!(err < 4e-16, "sin_cos({x:e}): ({s:e}, {c:e}) against ({s0:e}, {c0:e})");
            worst = worst.max(err);
        };
        for k in -2000..=2000 {
            let edge = k as f64 * std::f64::consts::FRAC_PI_4;
            for x in [edge, edge.next_up(), edge.next_down(), edge + 1e-9, edge - 1e-9] {
                check(x);
            }
        }
        let mut x = -1.2e5;
        while x < 1.2e5 {
            check(x);
            x += 0.987_654_321;
        }
        for x in [0.0, -0.0, 1e-300, f64::MIN_POSITIVE, 1e5, -1e5, 1e5_f64.next_up(), 3e7] {
            check(x);
        }
        assert!(worst > 0.0, "a different evaluation from the library's, not a call of it");
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(rotor_frame(0.3), c64::new(sin_cos(0.3).0, -sin_cos(0.3).1));
    }

    /// Solves the dense complex system `a·x = b` (small, well-conditioned: Gaussian elimination
    /// with partial pivoting).
    fn solve(mut a: Vec<Vec<c64>>, mut b: Vec<c64>) -> Vec<c64> {
        let n = b.len();
        for k in 0..n {
            let p = (k..n).max_by(|&r, &s| a[r][k].norm().total_cmp(&a[s][k].norm())).unwrap();
            a.swap(k, p);
            b.swap(k, p);
            for r in k + 1..n {
                let f = a[r][k] / a[k][k];
                let pivot_row = a[k].clone();
                for (arc, akc) in a[r].iter_mut().zip(&pivot_row).skip(k) {
                    *arc -= f * akc;
                }
                let t = b[k];
                b[r] -= f * t;
            }
        }
        let mut x = vec![c64::new(0.0, 0.0); n];
        for k in (0..n).rev() {
            let s: c64 = (k + 1..n).map(|c| a[k][c] * x[c]).sum();
            x[k] = (b[k] - s) / a[k][k];
        }
        x
    }

    /// Replays a PSID trace (infinite bus 101 = GENCLS H = 0, machine at 102, constant-impedance
    /// loads; circuit 1 of line 101-102 trips at t = 1 s) with RK4 at 5 ms and the partitioned
    /// network solution of docs/models.md#network-solution. Returns the largest |δ102 − δ_PSS/E| in degrees.
    fn replay(dir: &Path, raw: &str, dyr: &str, csv: &str) -> f64 {
        let net = read_raw(&dir.join(raw)).unwrap();
        let sb = net.sbase_mva;
        let idx = |b: u32| net.bus_index(b).unwrap();
        let n = net.buses.len();
        let v0: Vec<c64> = net.buses.iter().map(|b| c64::from_polar(b.vm, b.va_deg.to_radians())).collect();
        let ybus = |tripped: bool| {
            let mut y = vec![vec![c64::new(0.0, 0.0); n]; n];
            for l in net.lines.iter().filter(|l| l.in_service) {
                if tripped && (l.from_bus, l.to_bus, l.circuit.as_str()) == (101, 102, "1") {
                    continue;
                }
                let (i, j) = (idx(l.from_bus), idx(l.to_bus));
                let ys = c64::new(1.0, 0.0) / c64::new(l.r_pu, l.x_pu);
                let ysh = c64::new(0.0, l.b_pu / 2.0);
                y[i][i] += ys + ysh;
                y[j][j] += ys + ysh;
                y[i][j] -= ys;
                y[j][i] -= ys;
            }
            for ld in net.loads.iter().filter(|l| l.in_service) {
                let k = idx(ld.bus);
                y[k][k] += c64::new(ld.pl_mw, -ld.ql_mvar) / sb / v0[k].norm_sqr();
            }
            y
        };
        // Machines: (bus index, model, zsorce, scale MBASE/SBASE, states offset).
        let mut machines = Vec::new();
        let mut x = Vec::new();
        let mut inits = Vec::new();
        for bus in [101u32, 102] {
            let case = psse_case(dir, raw, dyr, csv, bus);
            let g = &net.generators[net.generator_index(bus, "1").unwrap()];
            let off = x.len();
            x.resize(off + case.model.model().n_states(), 0.0);
            inits.push(case.model.model().init(case.zsorce, case.v, case.i, &mut x[off..]));
            machines.push((idx(bus), case.model, case.zsorce, g.mbase_mva / sb, off));
        }
        let network = |x: &[f64], tripped: bool| {
            let mut y = ybus(tripped);
            let mut inj = vec![c64::new(0.0, 0.0); n];
            for (k, m, zs, scale, off) in &machines {
                let zsrc = m.model().source_impedance(*zs);
                y[*k][*k] += c64::new(*scale, 0.0) / zsrc;
                inj[*k] += m.model().norton_voltage(*zs, &x[*off..]) / zsrc * *scale;
            }
            solve(y, inj)
        };
        let omega0 = 2.0 * std::f64::consts::PI * net.frequency_hz;
        let deriv = |x: &[f64], tripped: bool| {
            let v = network(x, tripped);
            let mut dx = vec![0.0; x.len()];
            for ((k, m, zs, _, off), init) in machines.iter().zip(&inits) {
                let m = m.model();
                let ns = m.n_states();
                let out = m.outputs(*zs, &x[*off..*off + ns], v[*k]);
                m.derivatives(&x[*off..*off + ns], &out, init.efd0, init.pmech0, omega0, &mut dx[*off..*off + ns]);
            }
            dx
        };
        // The initial network solution reproduces the stored power flow.
        let v_init = network(&x, false);
        for (a, b) in v_init.iter().zip(&v0) {
            assert!((a - b).norm() < 1e-4, "initial network {a} vs RAW {b}");
        }
        let text = std::fs::read_to_string(dir.join(csv)).unwrap();
        let trace: Vec<(f64, f64)> = text
            .lines()
            .filter_map(|l| {
                let mut it = l.split(',');
                Some((it.next()?.trim().parse().ok()?, it.next()?.trim().parse().ok()?))
            })
            .collect();
        let (dt, off102) = (0.005, machines[1].4);
        let mut t = 0.0;
        let mut worst: f64 = 0.0;
        let mut step = 0usize;
        for &(tp, dp) in &trace {
            let target = (tp * 1000.0).round() as usize / 5;
            while step < target {
                let tripped = t >= 1.0 - 1e-9;
                let k1 = deriv(&x, tripped);
                let xs = |k: &[f64], h: f64| x.iter().zip(k).map(|(a, b)| a + h * b).collect::<Vec<_>>();
                let k2 = deriv(&xs(&k1, dt / 2.0), tripped);
                let k3 = deriv(&xs(&k2, dt / 2.0), tripped);
                let k4 = deriv(&xs(&k3, dt), tripped);
                for s in 0..x.len() {
                    x[s] += dt / 6.0 * (k1[s] + 2.0 * k2[s] + 2.0 * k3[s] + k4[s]);
                }
                step += 1;
                t = step as f64 * dt;
            }
            worst = worst.max((x[off102 + DELTA].to_degrees() - dp).abs());
        }
        worst
    }

    /// Dynamic check of the GENROU/GENSAL equations against PSS/E's rotor-angle traces
    /// (an independent replay of these traces reached 0.0017-0.0045°; docs/models.md#validation).
    #[test]
    fn three_bus_traces_match_psse() {
        let Some(root) = validation_dir() else { return };
        for (folder, dyr, csv) in [
            ("GENROU", "ThreeBus_GENROU.dyr", "TEST_GENROU.csv"),
            ("GENROU", "ThreeBus_GENROU_HIGH_SAT.dyr", "TEST_GENROU_HIGH_SAT.csv"),
            ("GENROU", "ThreeBus_GENROU_NO_SAT.dyr", "TEST_GENROU_NO_SAT.csv"),
            ("GENSAL", "ThreeBus_GENSAL.dyr", "TEST_GENSAL.csv"),
        ] {
            let worst = replay(&root.join(folder), "ThreeBusMulti.raw", dyr, csv);
            eprintln!("{dyr}: max |delta - PSS/E| over 20 s = {worst:.5} deg");
            assert!(worst < 0.02, "{dyr}: {worst} deg");
        }
    }

    /// GENCLS against the PSS/E OMIB trace (docs/models.md#swing-equation; 0.063° with an exact integrator; PSS/E's own
    /// fixed-step method accounts for most of the gap).
    #[test]
    fn omib_gencls_trace_matches_psse() {
        let Some(root) = validation_dir() else { return };
        let worst = replay(&root.join("Test01"), "OMIB.raw", "OMIB.dyr", "Test01_delta.csv");
        eprintln!("OMIB GENCLS: max |delta - PSS/E| over 20 s = {worst:.5} deg");
        assert!(worst < 0.1, "{worst} deg");
    }
}
