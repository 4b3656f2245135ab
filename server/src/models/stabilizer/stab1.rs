//! STAB1: speed-sensitive stabilizer (PSS/E Model Library: STAB1; docs/models.md#stab1). 7 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use crate::models::blocks::{lead_lag, washout};
use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel};
use crate::models::params::dyr_params;
use crate::models::params::{positive, CheckParams, ParamError};

dyr_params! {
    /// STAB1: speed-sensitive stabilizer (PSS/E Model Library: STAB1; docs/models.md#stab1).
    pub struct Stab1Params = "STAB1" {
        icons {}
        cons {
            /// K/T: the washout's high-frequency gain, pu / pu speed.
            k_over_t = "K/T",
            /// washout time constant T, s (> 0).
            t = "T",
            /// first lead over its lag, T1/T3.
            t1_over_t3 = "T1/T3",
            /// first lag T3, s (0: the first lead-lag is bypassed).
            t3 = "T3",
            /// second lead over its lag, T2/T4.
            t2_over_t4 = "T2/T4",
            /// second lag T4, s (0: the second lead-lag is bypassed).
            t4 = "T4",
            /// output limit (symmetric, ±HLIM), pu.
            hlim = "HLIM",
        }
    }
}

impl CheckParams for Stab1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "T", self.t, "the washout divides by T")?;
        Ok(())
    }
}

/// STAB1 equations (PSS/E Model Library: STAB1; docs/models.md#stab1; PSID, whose implementation passes this trace, and
/// GridPACK agree).
///
/// ```text
/// K = (K/T)·T ;  T1 = (T1/T3)·T3 ;  T2 = (T2/T4)·T4
/// VOTHSG = clamp( K·s/(1+sT) · (1+sT1)/(1+sT3) · (1+sT2)/(1+sT4) of Δω , −HLIM, HLIM )
/// ```
///
/// * Input: the machine's rotor speed deviation Δω (pu).
/// * The first lead T1 goes with the lag T3, the second lead T2 with the lag T4 (the record
///   gives each lead as a ratio to its lag). The washout's high-frequency gain is K/T itself.
/// * T = 0 gives an output of 0 (the washout needs T > 0); T3 = 0, T4 = 0 bypass their
///   lead-lag (docs/models.md#zero-time-constants). The output clamp is static (no states behind it).
/// * Init: the washout state at Δω0 (0 at equilibrium), the lead-lag states at 0: output 0.
impl DynamicModel for Stab1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// States of STAB1, in slice order.
pub const STATES: &[&str] = &["washout", "leadlag_1", "leadlag_2"];
const WO: usize = 0;
const LL1: usize = 1;
const LL2: usize = 2;

impl Stab1Params {
    /// The washout gain K, s.
    pub fn k(&self) -> f64 {
        self.k_over_t * self.t
    }

    /// The unlimited output and the three derivatives.
    fn evaluate(&self, x: &[f64], inputs: &StabilizerInputs) -> (f64, [f64; 3]) {
        let wo = washout(x[WO], inputs.speed_dev, self.k(), self.t);
        let ll1 = lead_lag(x[LL1], wo.y, self.t1_over_t3 * self.t3, self.t3);
        let ll2 = lead_lag(x[LL2], ll1.y, self.t2_over_t4 * self.t4, self.t4);
        (ll2.y, [wo.dx, ll1.dx, ll2.dx])
    }

    fn limited(&self, v: f64) -> f64 {
        let h = self.hlim.abs();
        v.clamp(-h, h)
    }
}

impl StabilizerModel for Stab1Params {
    fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]) {
        x[WO] = inputs.speed_dev;
        x[LL1] = 0.0;
        x[LL2] = 0.0;
    }

    fn output(&self, x: &[f64], inputs: &StabilizerInputs) -> f64 {
        self.limited(self.evaluate(x, inputs).0)
    }

    fn derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) {
        dx[..3].copy_from_slice(&self.evaluate(x, inputs).1);
    }

    fn output_and_derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let (v, d) = self.evaluate(x, inputs);
        dx[..3].copy_from_slice(&d);
        self.limited(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::{ModelParams, StabilizerParams};

    /// From shared/validation/psse/STAB1/OMIB_SSS.dyr.
    const RECORD: &str = "1 'STAB1' 1 6 1.5 13.3 0.0447 13.3 0.0447 0.2 /";

    fn params() -> Stab1Params {
        let ModelParams::Stabilizer(StabilizerParams::Stab1(p)) = parse_one(RECORD) else {
            panic!("not a STAB1 record");
        };
        p
    }

    fn inputs(speed_dev: f64) -> StabilizerInputs {
        StabilizerInputs { speed_dev, pelec: 0.9, pmech: 0.9, eterm: 1.0, ecomp: 1.0, bus_freq_dev: speed_dev }
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((Stab1Params::ICON_COUNT, Stab1Params::CON_COUNT), (0, 7));
        assert_eq!((p.k_over_t, p.t, p.t1_over_t3, p.t3, p.t2_over_t4, p.t4, p.hlim), (6.0, 1.5, 13.3, 0.0447, 13.3, 0.0447, 0.2));
        assert_eq!(p.k(), 9.0);
    }

    #[test]
    fn init_has_zero_output_and_derivatives() {
        let p = params();
        let u = inputs(0.0);
        let mut x = [f64::NAN; 3];
        p.init(&u, &mut x);
        let mut dx = [f64::NAN; 3];
        assert_eq!(p.output_and_derivatives(&x, &u, &mut dx), 0.0);
        assert_eq!(dx, [0.0; 3]);
    }

    #[test]
    fn speed_step_passes_the_high_frequency_gain() {
        let p = params();
        let mut x = [0.0; 3];
        p.init(&inputs(0.0), &mut x);
        // At the step the washout passes (K/T)·Δω and each lead-lag its lead/lag ratio.
        let dw = 1e-5;
        let y = p.output(&x, &inputs(dw));
        let expect = p.k_over_t * dw * p.t1_over_t3 * p.t2_over_t4;
        assert!(expect < p.hlim);
        assert!((y - expect).abs() < 1e-15, "{y} vs {expect}");
        // A larger step is clamped at ±HLIM.
        assert_eq!(p.output(&x, &inputs(1e-3)), p.hlim);
        assert_eq!(p.output(&x, &inputs(-1e-3)), -p.hlim);
    }

    #[test]
    fn washout_decays_with_time_constant_t() {
        // The lead-lags bypassed (T3 = T4 = 0): the output is K/T·Δω·exp(−t/T) after a step,
        // integrated here with small explicit steps.
        let p = Stab1Params { t3: 0.0, t4: 0.0, ..params() };
        let mut x = [0.0; 3];
        p.init(&inputs(0.0), &mut x);
        let (dw, h) = (1e-3, 1e-5);
        let mut dx = [0.0; 3];
        for _ in 0..(1.5 / h) as usize {
            p.derivatives(&x, &inputs(dw), &mut dx);
            for k in 0..3 {
                x[k] += h * dx[k];
            }
        }
        let y = p.output(&x, &inputs(dw));
        let expect = p.k_over_t * dw * (-1.0f64).exp();
        assert!((y - expect).abs() < 1e-3 * expect, "{y} vs {expect}");
        assert_eq!((dx[1], dx[2]), (0.0, 0.0));
    }
}
