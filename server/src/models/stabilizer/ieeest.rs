//! IEEEST: IEEE standard power system stabilizer (PSS/E Model Library: IEEEST; docs/models.md#ieeest). 2 ICONs + 17 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use crate::models::blocks::{lead_lag_tc, limit, washout_tc, TimeConstant};
use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel, StateLimits};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, CheckParams, ParamError};

dyr_params! {
    /// IEEEST: IEEE standard power system stabilizer (PSS/E Model Library: IEEEST; docs/models.md#ieeest). 2 ICONs + 17 CONs.
    pub struct IeeestParams = "IEEEST" {
        icons {
            /// input signal: 1 speed deviation, 2 bus frequency deviation, 3 electrical power, 4 accelerating power, 5 bus voltage, 6 derivative of bus voltage.
            mode = "MODE",
            /// remote bus for input modes 2, 5 and 6; 0 = the machine's terminal bus.
            busr = "BUSR",
        }
        cons {
            /// filter coefficient.
            a1 = "A1",
            /// filter coefficient.
            a2 = "A2",
            /// filter coefficient.
            a3 = "A3",
            /// filter coefficient.
            a4 = "A4",
            /// filter coefficient.
            a5 = "A5",
            /// filter coefficient.
            a6 = "A6",
            /// first lead time constant, s.
            t1 = "T1",
            /// first lag time constant, s.
            t2 = "T2",
            /// second lead time constant, s.
            t3 = "T3",
            /// second lag time constant, s.
            t4 = "T4",
            /// washout numerator time constant, s.
            t5 = "T5",
            /// washout denominator time constant, s (> 0).
            t6 = "T6",
            /// stabilizer gain, pu.
            ks = "KS",
            /// output maximum, pu.
            lsmax = "LSMAX",
            /// output minimum, pu.
            lsmin = "LSMIN",
            /// cut-off: output 0 when ECOMP > VCU, pu (0: no upper cut-off).
            vcu = "VCU",
            /// cut-off: output 0 when ECOMP < VCL, pu (0: no lower cut-off).
            vcl = "VCL",
        }
    }
}

impl CheckParams for IeeestParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        limits_ordered(m, ("LSMIN", self.lsmin), ("LSMAX", self.lsmax))?;
        Ok(())
    }
}

/// IEEEST equations (PSS/E Model Library: IEEEST; docs/models.md#ieeest; confirmed against PSS/E traces for MODE 1 with and
/// without the A-filter).
///
/// Block diagram, in words:
///
/// ```text
/// u ─► F(s) = (1 + A5·s + A6·s²) / ((1 + A1·s + A2·s²)(1 + A3·s + A4·s²))
///   ─► (1+sT1)/(1+sT2) ─► (1+sT3)/(1+sT4) ─► KS·T5·s/(1+sT6) ─► clamp [LSMIN, LSMAX] ─► VSS
/// VOTHSG = VSS unless ECOMP > VCU (VCU ≠ 0) or ECOMP < VCL (VCL ≠ 0), then 0
/// ```
///
/// * Input u by MODE: 1 speed deviation Δω; 2 bus frequency deviation (as the engine supplies
///   it in `StabilizerInputs::bus_freq_dev`); 3 PELEC; 4 accelerating power PMECH − PELEC
///   (both pu on MBASE); 5 terminal voltage ETERM (BUSR = 0 only). MODE 6 (d|V|/dt) and MODE 5
///   with a remote bus are not implemented: `StabilizerParams::model` refuses them (and the
///   input reads as 0 here).
/// * F(s) is realised as one controllable-canonical state-space system of the order of its
///   expanded denominator 1 + d1·s + d2·s² + d3·s³ + d4·s⁴ (d1 = A1 + A3,
///   d2 = A2 + A4 + A1·A3, d3 = A1·A4 + A2·A3, d4 = A2·A4): the states are z, z', z'', z'''
///   of `d4·z'''' + … + d1·z' + z = u`, and `y = z + A5·z' + A6·z''`. Degenerate data lower the
///   order (unused states stay constant); a numerator term of higher order than the denominator
///   cannot be realised and is dropped (e.g. A6 with A2 = A4 = 0 and A1·A3 = 0), as is the
///   whole numerator when every A1…A4 is 0 (F = 1).
/// * The lead-lags bypass with T2 = 0 / T4 = 0 (docs/models.md#zero-time-constants); the washout needs T6 > 0 (T6 = 0 gives
///   an output of 0).
/// * The output limit is a **static clamp** (no states behind it), so `enforce_limits` has
///   nothing to do. VCU = 0 / VCL = 0 disable that cut-off (docs/models.md#ieeest).
/// * Init: z = u0 with its derivatives 0, lead-lag and washout states at u0: output 0 for any
///   steady input.
impl DynamicModel for IeeestParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE)
    }
}

/// States of IEEEST, in slice order.
pub const STATES: &[&str] = &["filter_z", "filter_dz", "filter_d2z", "filter_d3z", "leadlag_1", "leadlag_2", "washout"];
const LL1: usize = 4;
const LL2: usize = 5;
const WO: usize = 6;

impl IeeestParams {
    /// True when MODE (and BUSR) select an input this implementation reads.
    pub fn input_supported(&self) -> bool {
        matches!(self.mode, 1..=4) || (self.mode == 5 && self.busr == 0)
    }

    fn input(&self, inputs: &StabilizerInputs) -> f64 {
        match self.mode {
            1 => inputs.speed_dev,
            2 => inputs.bus_freq_dev,
            3 => inputs.pelec,
            4 => inputs.pmech - inputs.pelec,
            5 if self.busr == 0 => inputs.eterm,
            _ => 0.0,
        }
    }

    /// The derived constants (see [`IeeestConsts`]).
    pub fn consts(&self) -> IeeestConsts {
        let (d, n) = self.filter_denominator();
        IeeestConsts {
            d,
            n,
            inv_dn: if n == 0 { 0.0 } else { 1.0 / d[n] },
            t2: TimeConstant::new(self.t2),
            t4: TimeConstant::new(self.t4),
            t6: TimeConstant::new(self.t6),
        }
    }

    /// Denominator coefficients [1, d1, d2, d3, d4] of F(s) and its order.
    fn filter_denominator(&self) -> ([f64; 5], usize) {
        let d = [1.0, self.a1 + self.a3, self.a2 + self.a4 + self.a1 * self.a3, self.a1 * self.a4 + self.a2 * self.a3, self.a2 * self.a4];
        let n = (1..=4).rev().find(|&k| d[k] != 0.0).unwrap_or(0);
        (d, n)
    }

    /// Output of F(s), with the derivatives of its four states written into `dz` (in place: an
    /// array returned by value goes through memory, and reading it back in wider loads than it
    /// was written with stalls).
    fn filter(&self, c: &IeeestConsts, z: &[f64], u: f64, dz: &mut [f64]) -> f64 {
        let (d, n) = (&c.d, c.n);
        dz[..4].fill(0.0);
        if n == 0 {
            return u;
        }
        // The n-th derivative of z from the differential equation.
        let top = (u - (0..n).map(|k| d[k] * z[k]).sum::<f64>()) * c.inv_dn;
        let deriv = |k: usize| match k.cmp(&n) {
            std::cmp::Ordering::Less => z[k],
            std::cmp::Ordering::Equal => top,
            std::cmp::Ordering::Greater => 0.0, // improper term, dropped
        };
        dz[..n - 1].copy_from_slice(&z[1..n]);
        dz[n - 1] = top;
        z[0] + self.a5 * deriv(1) + self.a6 * deriv(2)
    }

    /// Unlimited stabilizer signal VSS', with every state derivative written into `dx`.
    fn evaluate(&self, c: &IeeestConsts, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let yf = self.filter(c, &x[..4], self.input(inputs), &mut dx[..4]);
        let ll1 = lead_lag_tc(x[LL1], yf, self.t1, c.t2);
        let ll2 = lead_lag_tc(x[LL2], ll1.y, self.t3, c.t4);
        let wo = washout_tc(x[WO], ll2.y, self.ks * self.t5, c.t6);
        dx[LL1] = ll1.dx;
        dx[LL2] = ll2.dx;
        dx[WO] = wo.dx;
        wo.y
    }

    /// [`StabilizerModel::output_and_derivatives`] with stored constants.
    pub fn output_and_derivatives_with(&self, c: &IeeestConsts, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let vss = self.evaluate(c, x, inputs, dx);
        self.limited_output(vss, inputs)
    }
}

/// Constants derived from the parameters: the filter's denominator, its order and the
/// reciprocal of its leading coefficient, and the lag time constants with their reciprocals. The
/// trait methods compute them on every call; the engine computes them once per unit
/// ([`IeeestParams::consts`]) and calls [`IeeestParams::output_and_derivatives_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct IeeestConsts {
    d: [f64; 5],
    n: usize,
    inv_dn: f64,
    t2: TimeConstant,
    t4: TimeConstant,
    t6: TimeConstant,
}

impl StabilizerModel for IeeestParams {
    fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]) {
        let u0 = self.input(inputs);
        x[..4].copy_from_slice(&[u0, 0.0, 0.0, 0.0]);
        x[LL1] = u0;
        x[LL2] = u0;
        x[WO] = u0;
    }

    fn output(&self, x: &[f64], inputs: &StabilizerInputs) -> f64 {
        self.limited_output(self.evaluate(&self.consts(), x, inputs, &mut [0.0; 7]), inputs)
    }

    fn derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) {
        self.evaluate(&self.consts(), x, inputs, dx);
    }

    /// The filter chain once for both.
    fn output_and_derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        self.output_and_derivatives_with(&self.consts(), x, inputs, dx)
    }
}

impl IeeestParams {
    /// The output limits and the voltage cut-offs (VCU, VCL; 0 = not used).
    fn limited_output(&self, vss: f64, inputs: &StabilizerInputs) -> f64 {
        let cut_high = self.vcu != 0.0 && inputs.ecomp > self.vcu;
        let cut_low = self.vcl != 0.0 && inputs.ecomp < self.vcl;
        if cut_high || cut_low {
            return 0.0;
        }
        limit(vss, self.lsmin, self.lsmax)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ModelParams, StabilizerParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  1048 'IEEEST' 1  1  0  1.013  0.013  0  0  1.013  0.113  0  0.02  0  0  1.65  1.65  3  0.1  -0.1  0  0  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Stabilizer(StabilizerParams::Ieeest(p)) = parse_one(RECORD) else {
            panic!("not a IEEEST record");
        };
        assert_eq!(p.mode, 1);
        assert_eq!(p.busr, 0);
        assert_eq!(p.a1, 1.013);
        assert_eq!(p.a6, 0.113);
        assert_eq!(p.t2, 0.02);
        assert_eq!(p.t6, 1.65);
        assert_eq!(p.ks, 3.0);
        assert_eq!(p.lsmin, -0.1);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((IeeestParams::ICON_COUNT, IeeestParams::CON_COUNT), (2, 17));
        for n in [IeeestParams::VALUE_COUNT - 1, IeeestParams::VALUE_COUNT + 1] {
            let e = IeeestParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use crate::models::interface::{StabilizerInputs, StabilizerModel};

    fn params() -> IeeestParams {
        let ModelParams::Stabilizer(StabilizerParams::Ieeest(p)) = parse_one(RECORD) else { unreachable!() };
        p
    }

    fn steady_inputs() -> StabilizerInputs {
        StabilizerInputs { speed_dev: 0.0, pelec: 0.7, pmech: 0.7004, eterm: 1.02, ecomp: 1.02, bus_freq_dev: 0.0 }
    }

    fn derivs(p: &IeeestParams, x: &[f64], inputs: &StabilizerInputs) -> Vec<f64> {
        let mut dx = vec![f64::NAN; p.n_states()];
        p.derivatives(x, inputs, &mut dx);
        dx
    }

    /// Classical RK4 run with fixed inputs; returns the output after each step.
    fn simulate(p: &IeeestParams, x: &mut [f64], inputs: &StabilizerInputs, dt: f64, steps: usize) -> Vec<f64> {
        let n = x.len();
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            let k1 = derivs(p, x, inputs);
            let at = |k: &[f64], h: f64| x.iter().zip(k).map(|(a, b)| a + h * b).collect::<Vec<_>>();
            let k2 = derivs(p, &at(&k1, dt / 2.0), inputs);
            let k3 = derivs(p, &at(&k2, dt / 2.0), inputs);
            let k4 = derivs(p, &at(&k3, dt), inputs);
            for i in 0..n {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            out.push(p.output(x, inputs));
        }
        out
    }

    #[test]
    fn output_is_zero_at_init_for_any_steady_input() {
        for mode in 1..=5 {
            let p = IeeestParams { mode, ..params() };
            let inputs = steady_inputs();
            let mut x = vec![f64::NAN; p.n_states()];
            p.init(&inputs, &mut x);
            assert_eq!(p.output(&x, &inputs), 0.0, "mode {mode}");
            assert!(derivs(&p, &x, &inputs).iter().all(|d| d.abs() < 1e-12), "mode {mode}");
            assert!(StabilizerParams::Ieeest(p).input_supported());
        }
        // A 4th-order filter with every coefficient set, too.
        let p = IeeestParams { a3: 0.2, a4: 0.01, t1: 0.3, t3: 0.1, t4: 0.05, mode: 3, ..params() };
        let inputs = steady_inputs();
        let mut x = vec![0.0; 7];
        p.init(&inputs, &mut x);
        assert_eq!(p.output(&x, &inputs), 0.0);
        assert!(derivs(&p, &x, &inputs).iter().all(|d| d.abs() < 1e-12));
    }

    #[test]
    fn unsupported_modes_are_refused() {
        for (mode, busr) in [(6, 0), (5, 2000), (0, 0), (7, 0)] {
            let p = StabilizerParams::Ieeest(IeeestParams { mode, busr, ..params() });
            assert!(!p.input_supported(), "mode {mode} busr {busr}");
        }
    }

    #[test]
    fn speed_step_gives_a_positive_signal() {
        let p = params();
        let mut inputs = steady_inputs();
        let mut x = vec![0.0; 7];
        p.init(&inputs, &mut x);
        inputs.speed_dev = 0.001;
        // T1 = 0 with T2 = 0.02: no jump at t = 0, the lag state then rises.
        assert_eq!(p.output(&x, &inputs), 0.0);
        let dx = derivs(&p, &x, &inputs);
        // F's initial (high-frequency) gain is A6/A2: the lag sees u0 + A6/A2·Δu.
        assert!((dx[4] - p.a6 / p.a2 * 0.001 / p.t2).abs() < 1e-9, "{dx:?}");
        let out = simulate(&p, &mut x, &inputs, 1e-4, 500);
        assert!(out[10] > 0.0 && out.iter().all(|v| *v >= 0.0), "{:?}", &out[..20]);
        // ...and decays back towards 0 through the washout.
        let late = simulate(&p, &mut x, &inputs, 1e-3, 20_000);
        assert!(late.last().unwrap().abs() < 1e-4, "{}", late.last().unwrap());
    }

    #[test]
    fn output_is_limited_and_cut_off() {
        let p = params();
        let mut inputs = steady_inputs();
        let mut x = vec![0.0; 7];
        p.init(&inputs, &mut x);
        inputs.speed_dev = 0.05;
        let out = simulate(&p, &mut x, &inputs, 1e-4, 2000);
        let max = out.iter().cloned().fold(f64::MIN, f64::max);
        assert_eq!(max, p.lsmax);
        // VCU = 1.1 cuts the output when ECOMP = 1.2; VCL = 0 imposes no lower bound.
        let cut = IeeestParams { vcu: 1.1, ..params() };
        assert_eq!(cut.output(&x, &StabilizerInputs { ecomp: 1.2, ..inputs }), 0.0);
        assert_eq!(cut.output(&x, &StabilizerInputs { ecomp: 0.3, ..inputs }), p.output(&x, &inputs));
        let cut = IeeestParams { vcl: 0.8, ..params() };
        assert_eq!(cut.output(&x, &StabilizerInputs { ecomp: 0.7, ..inputs }), 0.0);
    }

    #[test]
    fn accelerating_power_mode_reads_pmech_minus_pelec() {
        let p = IeeestParams { mode: 4, ..params() };
        let mut inputs = steady_inputs();
        let mut x = vec![0.0; 7];
        p.init(&inputs, &mut x);
        inputs.pelec -= 0.01; // accelerating power rises
        let out = simulate(&p, &mut x, &inputs, 1e-4, 200);
        assert!(*out.last().unwrap() > 0.0);
    }

    #[test]
    fn fourth_order_filter_matches_its_two_sections() {
        // F realised as one canonical form vs. the two second-order sections in cascade.
        let p = IeeestParams { a3: 0.05, a4: 0.002, ..params() };
        let (a1, a2, a3, a4, a5, a6) = (p.a1, p.a2, p.a3, p.a4, p.a5, p.a6);
        let dt = 1e-5;
        let mut z = [0.0; 4];
        // Section 1: (1 + a5 s + a6 s²)/(1 + a1 s + a2 s²); section 2: 1/(1 + a3 s + a4 s²).
        let (mut s1, mut s2) = ([0.0f64; 2], [0.0f64; 2]);
        let u = 1.0;
        let mut worst = 0.0f64;
        for _ in 0..300_000 {
            let mut dz = [0.0; 4];
            let yf = p.filter(&p.consts(), &z, u, &mut dz);
            let top1 = (u - s1[0] - a1 * s1[1]) / a2;
            let y1 = s1[0] + a5 * s1[1] + a6 * top1;
            let top2 = (y1 - s2[0] - a3 * s2[1]) / a4;
            worst = worst.max((yf - s2[0]).abs());
            for k in 0..4 {
                z[k] += dt * dz[k];
            }
            s1 = [s1[0] + dt * s1[1], s1[1] + dt * top1];
            s2 = [s2[0] + dt * s2[1], s2[1] + dt * top2];
        }
        assert!(worst < 1e-4, "{worst}");
    }
}
