//! PSS2B: IEEE dual-input stabilizer, PSS2A with a third lead-lag and input limits
//! (IEEE 421.5-2005 PSS2B; PSS/E Model Library: PSS2B; docs/models.md#pss2b). 6 ICONs + 23 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::dual_input::DualInputChain;
use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel};
use crate::models::params::dyr_params;
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// PSS2B: IEEE dual-input stabilizer with input limits (PSS/E Model Library: PSS2B; docs/models.md#pss2b).
    pub struct Pss2bParams = "PSS2B" {
        icons {
            /// input 1: 1 speed deviation, 2 bus frequency deviation, 3 electrical power, 4 accelerating power, 5 bus voltage, 6 derivative of bus voltage.
            ics1 = "ICS1",
            /// remote bus of input 1 (codes 2, 5, 6); 0 = the machine's terminal bus.
            rembus1 = "REMBUS1",
            /// input 2 (codes as ICS1).
            ics2 = "ICS2",
            /// remote bus of input 2; 0 = the machine's terminal bus.
            rembus2 = "REMBUS2",
            /// ramp-tracking filter lag order M (M·N ≤ 8).
            m = "M",
            /// ramp-tracking filter power N.
            n = "N",
        }
        cons {
            /// first washout of input 1, s (> 0).
            tw1 = "TW1",
            /// second washout of input 1, s (0: bypassed).
            tw2 = "TW2",
            /// lag of input 1, s (0: bypassed).
            t6 = "T6",
            /// first washout of input 2, s (> 0).
            tw3 = "TW3",
            /// second washout of input 2, s (0: bypassed).
            tw4 = "TW4",
            /// lag of input 2, s (0: bypassed, the gain KS2 stays).
            t7 = "T7",
            /// gain of the input-2 lag.
            ks2 = "KS2",
            /// gain of input 2 into the ramp-tracking filter.
            ks3 = "KS3",
            /// ramp-tracking filter lead, s.
            t8 = "T8",
            /// ramp-tracking filter lag, s.
            t9 = "T9",
            /// stabilizer gain.
            ks1 = "KS1",
            /// first lead, s.
            t1 = "T1",
            /// first lag, s.
            t2 = "T2",
            /// second lead, s.
            t3 = "T3",
            /// second lag, s.
            t4 = "T4",
            /// third lead, s.
            t10 = "T10",
            /// third lag, s (0: bypassed).
            t11 = "T11",
            /// input 1 maximum (on the raw input, before the washouts).
            vs1max = "VS1MAX",
            /// input 1 minimum.
            vs1min = "VS1MIN",
            /// input 2 maximum.
            vs2max = "VS2MAX",
            /// input 2 minimum.
            vs2min = "VS2MIN",
            /// output maximum, pu.
            vstmax = "VSTMAX",
            /// output minimum, pu.
            vstmin = "VSTMIN",
        }
    }
}

impl CheckParams for Pss2bParams {
    /// The dual-input chain's checks ([`DualInputChain::check`]).
    fn check(&self) -> Result<(), ParamError> {
        self.chain().check(Self::NAME)
    }
}

/// PSS2B equations (IEEE 421.5-2005 PSS2B; PSS/E Model Library: PSS2B; docs/models.md#pss2b; PSID and OpenIPSL agree, PSID's trace with the
/// input limits active): the dual-input chain of [`super::dual_input`] (as PSS2A) with
///
/// ```text
/// u1' = clamp(u1, VS1MIN, VS1MAX) ;  u2' = clamp(u2, VS2MIN, VS2MAX)   static, before the washouts
/// VST = (1+sT1)/(1+sT2) · (1+sT3)/(1+sT4) · (1+sT10)/(1+sT11) of KS1·(yR − y2)
/// VOTHSG = clamp(VST, VSTMIN, VSTMAX)
/// ```
///
/// * Inputs, bypass rules and the ramp-tracking filter as PSS2A; T11 = 0 bypasses the third
///   lead-lag.
/// * Init: the first washouts at the *clamped* steady inputs, every other state at 0: output 0.
///   A steady input outside its band gives no small-signal input until it re-enters the band.
impl DynamicModel for Pss2bParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// States of PSS2B, in slice order (the dual-input chain's, [`super::dual_input`]).
pub const STATES: &[&str] = &[
    "washout_1",
    "washout_2",
    "lag_1",
    "washout_3",
    "washout_4",
    "lag_2",
    "rtf_1",
    "rtf_2",
    "rtf_3",
    "rtf_4",
    "rtf_5",
    "rtf_6",
    "rtf_7",
    "rtf_8",
    "leadlag_1",
    "leadlag_2",
    "leadlag_3",
];
const N_STATES: usize = 17;

impl Pss2bParams {
    /// True when both input codes (and remote buses) are ones this implementation reads, and
    /// the ramp-tracking filter fits its 8 states.
    pub fn input_supported(&self) -> bool {
        self.chain().input_supported()
    }

    /// The record as the shared dual-input chain: three lead-lags, the input clamps.
    pub(crate) fn chain(&self) -> DualInputChain {
        DualInputChain {
            ics: [self.ics1, self.ics2],
            rembus: [self.rembus1, self.rembus2],
            m: self.m,
            n: self.n,
            tw1: self.tw1,
            tw2: self.tw2,
            t6: self.t6,
            tw3: self.tw3,
            tw4: self.tw4,
            t7: self.t7,
            ks2: self.ks2,
            ks3: self.ks3,
            t8: self.t8,
            t9: self.t9,
            ks1: self.ks1,
            leadlags: [(self.t1, self.t2), (self.t3, self.t4), (self.t10, self.t11), (0.0, 0.0)],
            n_leadlags: 3,
            vs: [(self.vs1min, self.vs1max), (self.vs2min, self.vs2max)],
            vst: (self.vstmin, self.vstmax),
        }
    }
}

impl StabilizerModel for Pss2bParams {
    fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]) {
        self.chain().init(inputs, x);
    }

    fn output(&self, x: &[f64], inputs: &StabilizerInputs) -> f64 {
        self.output_and_derivatives(x, inputs, &mut [0.0; N_STATES])
    }

    fn derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) {
        self.chain().evaluate(x, inputs, dx);
    }

    fn output_and_derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let c = self.chain();
        c.limited(c.evaluate(x, inputs, dx))
    }
}

#[cfg(test)]
mod tests {
    use super::super::dual_input::{LL1, RTF, W1, W3};
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::stabilizer::Pss2aParams;
    use crate::models::{ModelParams, StabilizerParams};

    /// PSID's PSS2B test model (test_case53, the PSS2A data plus T10 = T11 = 1 and the input
    /// limits) written as a PSS/E record.
    const RECORD: &str = "1 'PSS2B' 1   1   0   3   0   5   1
   1.5   1.5   0.0   1.5   0.0   1.5   0.1875   1.0   0.5   0.1   2.0
   0.59451   0.0447   0.59451   0.0447   1.0   1.0
   0.00035   -0.00055   0.915   0.895   0.1   -0.1 /";

    fn params() -> Pss2bParams {
        let ModelParams::Stabilizer(StabilizerParams::Pss2b(p)) = parse_one(RECORD) else {
            panic!("not a PSS2B record");
        };
        p
    }

    fn inputs(speed_dev: f64, pelec: f64) -> StabilizerInputs {
        StabilizerInputs { speed_dev, pelec, pmech: 0.9, eterm: 1.0, ecomp: 1.0, bus_freq_dev: speed_dev }
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((Pss2bParams::ICON_COUNT, Pss2bParams::CON_COUNT), (6, 23));
        assert_eq!((p.ics1, p.ics2, p.m, p.n), (1, 3, 5, 1));
        assert_eq!((p.t4, p.t10, p.t11), (0.0447, 1.0, 1.0));
        assert_eq!((p.vs1max, p.vs1min, p.vs2max, p.vs2min, p.vstmax, p.vstmin), (0.00035, -0.00055, 0.915, 0.895, 0.1, -0.1));
        assert!(p.input_supported());
        assert!(!Pss2bParams { ics1: 6, ..p }.input_supported());
    }

    #[test]
    fn init_has_zero_output_and_derivatives_inside_and_outside_the_input_band() {
        let p = params();
        for pelec in [0.9, 0.95, 0.5] {
            let u = inputs(0.0, pelec);
            let mut x = vec![f64::NAN; N_STATES];
            p.init(&u, &mut x);
            let mut dx = vec![f64::NAN; N_STATES];
            assert_eq!(p.output_and_derivatives(&x, &u, &mut dx), 0.0, "PELEC {pelec}");
            assert!(dx.iter().all(|d| *d == 0.0), "PELEC {pelec}: {dx:?}");
            // The washout holds the clamped input.
            assert_eq!(x[W3], pelec.clamp(p.vs2min, p.vs2max));
        }
    }

    #[test]
    fn inputs_are_clamped_before_the_washouts() {
        let p = params();
        let mut x = vec![0.0; N_STATES];
        p.init(&inputs(0.0, 0.9), &mut x);
        let mut dx = vec![0.0; N_STATES];
        // PELEC 0.9 → 0.91 is inside the band: the washout moves by the whole step...
        p.derivatives(&x, &inputs(0.0, 0.91), &mut dx);
        assert!((dx[W3] - 0.01 / p.tw3).abs() < 1e-15, "{dx:?}");
        // ... 0.9 → 0.95 only up to VS2MAX = 0.915.
        p.derivatives(&x, &inputs(0.0, 0.95), &mut dx);
        assert!((dx[W3] - 0.015 / p.tw3).abs() < 1e-15, "{dx:?}");
        // A speed step of 1e-3 is cut at VS1MAX = 3.5e-4.
        p.derivatives(&x, &inputs(1e-3, 0.9), &mut dx);
        assert!((dx[W1] - 3.5e-4 / p.tw1).abs() < 1e-15, "{dx:?}");
    }

    #[test]
    fn third_lead_lag_multiplies_the_high_frequency_gain() {
        // T10/T11 = 2: the lead-lags pass a step with T1/T2 · T3/T4 · T10/T11.
        let p = Pss2bParams { t10: 0.2, t11: 0.1, ..params() };
        let mut x = vec![0.0; N_STATES];
        p.init(&inputs(0.0, 0.9), &mut x);
        x[RTF..RTF + 5].fill(1e-5);
        let y = p.output(&x, &inputs(0.0, 0.9));
        let expect = p.ks1 * 1e-5 * (p.t1 / p.t2) * (p.t3 / p.t4) * 2.0;
        assert!(expect < p.vstmax);
        assert!((y - expect).abs() < 1e-12, "{y} vs {expect}");
        let mut dx = vec![0.0; N_STATES];
        p.derivatives(&x, &inputs(0.0, 0.9), &mut dx);
        assert!(dx[LL1 + 2] > 0.0);
    }

    #[test]
    fn without_limits_and_third_lead_lag_it_is_pss2a() {
        let b = Pss2bParams { t10: 0.0, t11: 0.0, vs1max: 1e9, vs1min: -1e9, vs2max: 1e9, vs2min: -1e9, ..params() };
        let a = Pss2aParams {
            ics1: b.ics1,
            rembus1: b.rembus1,
            ics2: b.ics2,
            rembus2: b.rembus2,
            m: b.m,
            n: b.n,
            tw1: b.tw1,
            tw2: b.tw2,
            t6: b.t6,
            tw3: b.tw3,
            tw4: b.tw4,
            t7: b.t7,
            ks2: b.ks2,
            ks3: b.ks3,
            t8: b.t8,
            t9: b.t9,
            ks1: b.ks1,
            t1: b.t1,
            t2: b.t2,
            t3: b.t3,
            t4: b.t4,
            vstmax: b.vstmax,
            vstmin: b.vstmin,
        };
        // Arbitrary states and inputs: the same output and derivatives.
        let x: Vec<f64> = (0..N_STATES).map(|k| 1e-4 * ((k * 7 % 5) as f64 - 2.0)).collect();
        let u = inputs(3e-4, 0.93);
        let (mut da, mut db) = (vec![0.0; 16], vec![0.0; N_STATES]);
        assert_eq!(a.output_and_derivatives(&x[..16], &u, &mut da), b.output_and_derivatives(&x, &u, &mut db));
        assert_eq!(da[..], db[..16]);
        assert_eq!(db[16], 0.0);
    }
}
