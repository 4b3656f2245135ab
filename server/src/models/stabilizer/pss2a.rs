//! PSS2A: IEEE dual-input stabilizer (psse-models-2.md §5). 6 ICONs + 17 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use crate::models::blocks::{lag, lead_lag, washout, BlockOut};
use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel};
use crate::models::params::dyr_params;

dyr_params! {
    /// PSS2A: IEEE dual-input stabilizer (psse-models-2.md §5).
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

/// PSS2A equations (psse-models-2.md §5.2; PSID and OpenIPSL agree).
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

/// States of PSS2A, in slice order.
pub const STATES: &[&str] = &[
    "washout_1", "washout_2", "lag_1", "washout_3", "washout_4", "lag_2",
    "rtf_1", "rtf_2", "rtf_3", "rtf_4", "rtf_5", "rtf_6", "rtf_7", "rtf_8",
    "leadlag_1", "leadlag_2",
];
const W1: usize = 0;
const W2: usize = 1;
const L1: usize = 2;
const W3: usize = 3;
const W4: usize = 4;
const L2: usize = 5;
const RTF: usize = 6;
const LL1: usize = 14;
const LL2: usize = 15;
const N_STATES: usize = 16;

/// A washout sTW/(1+sTW) (unit high-frequency gain), bypassed (y = u) when TW = 0.
fn washout_or_bypass(x: f64, u: f64, tw: f64) -> BlockOut {
    if tw == 0.0 {
        BlockOut { y: u, dx: 0.0 }
    } else {
        washout(x, u, tw, tw)
    }
}

impl Pss2aParams {
    /// True when both input codes (and remote buses) are ones this implementation reads, and
    /// the ramp-tracking filter fits its 8 states.
    pub fn input_supported(&self) -> bool {
        let ok = |code: i64, bus: i64| matches!(code, 1..=4) || (code == 5 && bus == 0);
        ok(self.ics1, self.rembus1) && ok(self.ics2, self.rembus2) && self.rtf_order() <= 8 && self.m >= 0 && self.n >= 0
    }

    fn rtf_order(&self) -> i64 {
        if self.m == 0 || self.n == 0 || self.t9 == 0.0 { 0 } else { self.m * self.n }
    }

    fn input(code: i64, inputs: &StabilizerInputs) -> f64 {
        match code {
            1 => inputs.speed_dev,
            2 => inputs.bus_freq_dev,
            3 => inputs.pelec,
            4 => inputs.pmech - inputs.pelec,
            5 => inputs.eterm,
            _ => 0.0,
        }
    }

    /// The unlimited output VST and every state's derivative.
    fn evaluate(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let w1 = washout(x[W1], Self::input(self.ics1, inputs), self.tw1, self.tw1);
        let w2 = washout_or_bypass(x[W2], w1.y, self.tw2);
        let l1 = lag(x[L1], w2.y, 1.0, self.t6);
        let w3 = washout(x[W3], Self::input(self.ics2, inputs), self.tw3, self.tw3);
        let w4 = washout_or_bypass(x[W4], w3.y, self.tw4);
        let l2 = lag(x[L2], w4.y, self.ks2, self.t7);
        // Ramp-tracking filter: N stages of M lags, the last lag of each stage with the lead.
        let mut y = l1.y + self.ks3 * l2.y;
        dx[RTF..RTF + 8].fill(0.0);
        if self.rtf_order() > 0 {
            let (m, n) = (self.m as usize, self.n as usize);
            for stage in 0..n {
                for k in 0..m {
                    let s = RTF + stage * m + k;
                    let t8 = if k + 1 == m { self.t8 } else { 0.0 };
                    let b = lead_lag(x[s], y, t8, self.t9);
                    dx[s] = b.dx;
                    y = b.y;
                }
            }
        }
        let ll1 = lead_lag(x[LL1], self.ks1 * (y - l2.y), self.t1, self.t2);
        let ll2 = lead_lag(x[LL2], ll1.y, self.t3, self.t4);
        dx[W1] = w1.dx;
        dx[W2] = w2.dx;
        dx[L1] = l1.dx;
        dx[W3] = w3.dx;
        dx[W4] = w4.dx;
        dx[L2] = l2.dx;
        dx[LL1] = ll1.dx;
        dx[LL2] = ll2.dx;
        ll2.y
    }

    fn limited(&self, vst: f64) -> f64 {
        vst.clamp(self.vstmin.min(self.vstmax), self.vstmax.max(self.vstmin))
    }
}

impl StabilizerModel for Pss2aParams {
    fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]) {
        x[..N_STATES].fill(0.0);
        x[W1] = Self::input(self.ics1, inputs);
        x[W3] = Self::input(self.ics2, inputs);
    }

    fn output(&self, x: &[f64], inputs: &StabilizerInputs) -> f64 {
        self.limited(self.evaluate(x, inputs, &mut [0.0; N_STATES]))
    }

    fn derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) {
        self.evaluate(x, inputs, dx);
    }

    fn output_and_derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        self.limited(self.evaluate(x, inputs, dx))
    }
}

#[cfg(test)]
mod tests {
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
