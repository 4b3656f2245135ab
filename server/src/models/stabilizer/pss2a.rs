//! PSS2A: IEEE dual-input stabilizer (PSS/E Model Library: PSS2A; docs/models.md#pss2a). 6 ICONs + 17 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::dual_input::DualInputChain;
use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel};
use crate::models::params::dyr_params;
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// PSS2A: IEEE dual-input stabilizer (PSS/E Model Library: PSS2A; docs/models.md#pss2a).
    pub struct Pss2aParams = "PSS2A" {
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
            /// output maximum, pu.
            vstmax = "VSTMAX",
            /// output minimum, pu.
            vstmin = "VSTMIN",
        }
    }
}

impl CheckParams for Pss2aParams {
    /// The dual-input chain's checks ([`DualInputChain::check`]).
    fn check(&self) -> Result<(), ParamError> {
        self.chain().check(Self::NAME)
    }
}

/// PSS2A equations (IEEE 421.5-1992 PSS2A; PSS/E Model Library: PSS2A; docs/models.md#pss2a; PSID and
/// OpenIPSL agree): the dual-input chain of [`super::dual_input`] with two lead-lags and no input clamps.
///
/// ```text
/// path 1: y1 = u1 ─► sTW1/(1+sTW1) ─► sTW2/(1+sTW2) ─► 1/(1+sT6)
/// path 2: y2 = u2 ─► sTW3/(1+sTW3) ─► sTW4/(1+sTW4) ─► KS2/(1+sT7)
/// yR = [(1+sT8)/(1+sT9)^M]^N of (y1 + KS3·y2)           (M = 0 or N = 0: yR = y1 + KS3·y2)
/// VST = (1+sT1)/(1+sT2) · (1+sT3)/(1+sT4) of KS1·(yR − y2)
/// VOTHSG = clamp(VST, VSTMIN, VSTMAX)                    static clamp
/// ```
///
/// * Inputs by code: 1 Δω, 2 bus frequency deviation (as the engine supplies it), 3 PELEC,
///   4 PMECH − PELEC (pu on MBASE), 5 ETERM. Code 6 and a remote bus are not implemented:
///   `StabilizerParams::model` refuses them.
/// * A zero TW2, TW4 bypasses that washout (output = input); T6 = 0, T7 = 0 bypass the lags
///   (KS2 stays); T2 = 0, T4 = 0 bypass the lead-lags; TW1, TW3 must be > 0.
/// * The ramp-tracking filter is N copies of M lags 1/(1+sT9), the last one with the lead
///   (1+sT8) on top (`blocks::lead_lag`); T9 = 0 makes it a gain of 1. It has 8 states, of
///   which M·N are used.
/// * Init: the first washouts at the steady inputs, every other state at 0: output 0.
impl DynamicModel for Pss2aParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// States of PSS2A, in slice order (the dual-input chain's, [`super::dual_input`]).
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
];
const N_STATES: usize = 16;

impl Pss2aParams {
    /// True when both input codes (and remote buses) are ones this implementation reads, and
    /// the ramp-tracking filter fits its 8 states.
    pub fn input_supported(&self) -> bool {
        self.chain().input_supported()
    }

    /// The record as the shared dual-input chain: two lead-lags, no input clamps.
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
            leadlags: [(self.t1, self.t2), (self.t3, self.t4), (0.0, 0.0), (0.0, 0.0)],
            n_leadlags: 2,
            vs: [(f64::NEG_INFINITY, f64::INFINITY); 2],
            vst: (self.vstmin, self.vstmax),
        }
    }
}

impl StabilizerModel for Pss2aParams {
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
    use super::super::dual_input::{L2, RTF, W3};
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::{ModelParams, StabilizerParams};

    /// shared/validation/psse/PSS2A/OMIB_PSS2A_psid.dyr (PSID's test model as a PSS/E record).
    const RECORD: &str = "1 'PSS2A' 1   1   0   3   0   5   1
   1.5   1.5   0.0   1.5   0.0   1.5   0.1875   1.0   0.5   0.1   2.0
   0.59451   0.0447   0.59451   0.0447   0.1   -0.1 /";

    fn params() -> Pss2aParams {
        let ModelParams::Stabilizer(StabilizerParams::Pss2a(p)) = parse_one(RECORD) else {
            panic!("not a PSS2A record");
        };
        p
    }

    fn inputs(speed_dev: f64, pelec: f64) -> StabilizerInputs {
        StabilizerInputs { speed_dev, pelec, pmech: 0.9, eterm: 1.0, ecomp: 1.0, bus_freq_dev: speed_dev }
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((Pss2aParams::ICON_COUNT, Pss2aParams::CON_COUNT), (6, 17));
        assert_eq!((p.ics1, p.ics2, p.m, p.n), (1, 3, 5, 1));
        assert_eq!((p.tw1, p.t6, p.ks2, p.t9, p.ks1, p.vstmin), (1.5, 0.0, 0.1875, 0.1, 2.0, -0.1));
        assert!(p.input_supported());
        assert!(!Pss2aParams { ics2: 6, ..p.clone() }.input_supported());
        assert!(!Pss2aParams { rembus1: 7, ics1: 5, ..p }.input_supported());
    }

    #[test]
    fn init_has_zero_output_and_derivatives() {
        let p = params();
        let u = inputs(0.0, 0.9);
        let mut x = vec![f64::NAN; N_STATES];
        p.init(&u, &mut x);
        let mut dx = vec![f64::NAN; N_STATES];
        assert_eq!(p.output_and_derivatives(&x, &u, &mut dx), 0.0);
        assert!(dx.iter().all(|d| *d == 0.0), "{dx:?}");
    }

    #[test]
    fn power_step_response() {
        let p = params();
        let mut x = vec![0.0; N_STATES];
        p.init(&inputs(0.0, 0.9), &mut x);
        // A step of PELEC by 0.01: the first washout passes it at once, the KS2/(1+sT7) lag
        // has not moved, the ramp-tracking filter's lags neither: the output is still 0 and
        // only the washout and the T7 lag start to move.
        let mut dx = vec![0.0; N_STATES];
        let y = p.output_and_derivatives(&x, &inputs(0.0, 0.91), &mut dx);
        assert_eq!(y, 0.0);
        assert!((dx[W3] - 0.01 / p.tw3).abs() < 1e-15);
        assert!((dx[L2] - p.ks2 * 0.01 / p.t7).abs() < 1e-15, "{dx:?}");
        // A speed step of 1e-3 passes both washouts (TW2 > 0) and the bypassed T6 lag to the
        // filter's first lag, whose state has not moved: the first RTF lag starts at Δω/T9.
        let y = p.output_and_derivatives(&x, &inputs(1e-3, 0.9), &mut dx);
        assert_eq!(y, 0.0);
        assert!((dx[RTF] - 1e-3 / p.t9).abs() < 1e-15, "{dx:?}");
        // The filter's lags all at 1e-4 (the last at rest, so its lead adds nothing): the
        // lead-lags pass the step KS1·1e-4 with their high-frequency gains T1/T2 and T3/T4.
        let mut x2 = x.clone();
        x2[RTF..RTF + 5].fill(1e-4);
        let y = p.output_and_derivatives(&x2, &inputs(0.0, 0.9), &mut dx);
        let expect = p.ks1 * 1e-4 * (p.t1 / p.t2) * (p.t3 / p.t4);
        assert!(expect < p.vstmax);
        assert!((y - expect).abs() < 1e-12, "{y} vs {expect}");
        // Twice the gain is clamped at VSTMAX.
        x2[RTF..RTF + 5].fill(4e-4);
        assert_eq!(p.output(&x2, &inputs(0.0, 0.9)), p.vstmax);
    }
}
