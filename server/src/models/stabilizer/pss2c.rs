//! PSS2C: IEEE 421.5-2016 dual-input stabilizer, PSS2B with a fourth lead-lag and an output
//! switch on electrical power (IEEE 421.5-2016 PSS2C; PSS/E Model Library: PSS2C; docs/models.md#pss2c). 6 ICONs + 29 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::dual_input::DualInputChain;
use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel};
use crate::models::params::dyr_params;
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// PSS2C: IEEE 421.5-2016 dual-input stabilizer (PSS/E Model Library: PSS2C; docs/models.md#pss2c).
    pub struct Pss2cParams = "PSS2C" {
        icons {
            /// input 1: 1 speed deviation, 2 bus frequency deviation, 3 electrical power, 4 accelerating power, 5 bus voltage, 6 derivative of bus voltage, 7 compensated frequency.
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
            /// fourth lead, s.
            t12 = "T12",
            /// fourth lag, s (0: bypassed).
            t13 = "T13",
            /// electrical power at or above which the output is switched on, pu on MBASE.
            psson = "PSSON",
            /// electrical power at or below which the output is switched off, pu on MBASE.
            pssoff = "PSSOFF",
            /// reactance of the compensated-frequency input (code 7, not implemented), pu.
            xcomp = "XCOMP",
            /// time constant of the compensated-frequency input (code 7, not implemented), s.
            tcomp = "TCOMP",
        }
    }
}

impl CheckParams for Pss2cParams {
    /// The dual-input chain's checks ([`DualInputChain::check`]).
    fn check(&self) -> Result<(), ParamError> {
        self.chain().check(Self::NAME)
    }
}

/// PSS2C equations (IEEE 421.5-2016 PSS2C; PSS/E Model Library: PSS2C; docs/models.md#pss2c; as PSID
/// implements them): the dual-input chain of [`super::dual_input`] with the input clamps of PSS2B, four lead-lags and an output switch.
///
/// ```text
/// VST  = (1+sT1)/(1+sT2) · (1+sT3)/(1+sT4) · (1+sT10)/(1+sT11) · (1+sT12)/(1+sT13) of KS1·(yR − y2)
/// VSTc = clamp(VST, VSTMIN, VSTMAX)
/// on  := true when PELEC ≥ PSSON;  false when PELEC ≤ PSSOFF;  unchanged in between
/// VOTHSG = VSTc if on, else 0
/// ```
///
/// * Inputs, bypass rules and the ramp-tracking filter as PSS2A/PSS2B; T13 = 0 bypasses the
///   fourth lead-lag. Input code 7 (compensated frequency: XCOMP, TCOMP) has no public
///   implementation to check against and is refused (`StabilizerParams::model`), as are code 6
///   and remote buses.
/// * The switch is a discrete state (`output_on`, 1 or 0, zero derivative) that the engine
///   updates once per accepted step from the inputs there
///   ([`StabilizerModel::update_discrete`]). The logic is off (always on) when PSSON < 0 (PSID's
///   convention) or PSSON = PSSOFF = 0 (a common way of writing "none" in PSS/E data).
/// * Init: as PSS2B, and the switch on unless PELEC0 ≤ PSSOFF (docs/models.md#pss2c; the adopted
///   rule: PSS/E's initial state is not documented; PSID starts on).
impl DynamicModel for Pss2cParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        x[SWITCH] = if x[SWITCH] >= 0.5 { 1.0 } else { 0.0 };
    }
}

/// States of PSS2C, in slice order (the dual-input chain's, [`super::dual_input`], then the
/// output switch).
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
    "leadlag_4",
    "output_on",
];
const SWITCH: usize = 18;
const N_STATES: usize = 19;

impl Pss2cParams {
    /// True when both input codes (and remote buses) are ones this implementation reads, and
    /// the ramp-tracking filter fits its 8 states.
    pub fn input_supported(&self) -> bool {
        self.chain().input_supported()
    }

    /// The record as the shared dual-input chain: four lead-lags, the input clamps.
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
            leadlags: [(self.t1, self.t2), (self.t3, self.t4), (self.t10, self.t11), (self.t12, self.t13)],
            n_leadlags: 4,
            vs: [(self.vs1min, self.vs1max), (self.vs2min, self.vs2max)],
            vst: (self.vstmin, self.vstmax),
        }
    }

    /// False when the data switch the on/off logic off (the output is always on).
    pub fn switch_logic_used(&self) -> bool {
        !(self.psson < 0.0 || (self.psson == 0.0 && self.pssoff == 0.0))
    }

    /// The switch after seeing electrical power `pt` with the switch at `on`.
    fn switched(&self, on: bool, pt: f64) -> bool {
        if !self.switch_logic_used() || pt >= self.psson {
            true
        } else if pt <= self.pssoff {
            false
        } else {
            on
        }
    }

    fn output_from(&self, vst: f64, x: &[f64]) -> f64 {
        if x[SWITCH] >= 0.5 {
            self.chain().limited(vst)
        } else {
            0.0
        }
    }
}

impl StabilizerModel for Pss2cParams {
    fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]) {
        self.chain().init(inputs, x);
        let on = !self.switch_logic_used() || inputs.pelec > self.pssoff;
        x[SWITCH] = if on { 1.0 } else { 0.0 };
    }

    fn output(&self, x: &[f64], inputs: &StabilizerInputs) -> f64 {
        self.output_and_derivatives(x, inputs, &mut [0.0; N_STATES])
    }

    fn derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) {
        self.chain().evaluate(x, inputs, dx);
        dx[SWITCH] = 0.0;
    }

    fn output_and_derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let vst = self.chain().evaluate(x, inputs, dx);
        dx[SWITCH] = 0.0;
        self.output_from(vst, x)
    }

    fn has_discrete_states(&self) -> bool {
        self.switch_logic_used()
    }

    fn update_discrete(&self, x: &mut [f64], inputs: &StabilizerInputs) -> bool {
        let on = x[SWITCH] >= 0.5;
        let next = self.switched(on, inputs.pelec);
        x[SWITCH] = if next { 1.0 } else { 0.0 };
        next != on
    }
}

#[cfg(test)]
mod tests {
    use super::super::dual_input::{LL1, RTF, W3};
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::stabilizer::Pss2bParams;
    use crate::models::{ModelParams, StabilizerParams};

    /// PSID's PSS2C test model (test_case54: the PSS2B data plus T12 = T13 = 1, PSSON = 0.895,
    /// PSSOFF = 0.885, XCOMP = TCOMP = 1) written as a PSS/E record.
    const RECORD: &str = "1 'PSS2C' 1   1   0   3   0   5   1
   1.5   1.5   0.0   1.5   0.0   1.5   0.1875   1.0   0.5   0.1   2.0
   0.59451   0.0447   0.59451   0.0447   1.0   1.0
   0.00035   -0.00055   0.915   0.895   0.1   -0.1
   1.0   1.0   0.895   0.885   1.0   1.0 /";

    fn params() -> Pss2cParams {
        let ModelParams::Stabilizer(StabilizerParams::Pss2c(p)) = parse_one(RECORD) else {
            panic!("not a PSS2C record");
        };
        p
    }

    fn inputs(speed_dev: f64, pelec: f64) -> StabilizerInputs {
        StabilizerInputs { speed_dev, pelec, pmech: 0.9, eterm: 1.0, ecomp: 1.0, bus_freq_dev: speed_dev }
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((Pss2cParams::ICON_COUNT, Pss2cParams::CON_COUNT), (6, 29));
        assert_eq!((p.vstmax, p.vstmin, p.t12, p.t13, p.psson, p.pssoff, p.xcomp, p.tcomp), (0.1, -0.1, 1.0, 1.0, 0.895, 0.885, 1.0, 1.0));
        assert!(p.input_supported());
        assert!(!Pss2cParams { ics1: 7, ..p.clone() }.input_supported());
        assert!(p.switch_logic_used());
        assert!(!Pss2cParams { psson: 0.0, pssoff: 0.0, ..p.clone() }.switch_logic_used());
        assert!(!Pss2cParams { psson: -1.0, ..p }.switch_logic_used());
    }

    #[test]
    fn init_has_zero_output_and_derivatives() {
        let p = params();
        for (pelec, on) in [(0.9, 1.0), (0.89, 1.0), (0.88, 0.0)] {
            let u = inputs(0.0, pelec);
            let mut x = vec![f64::NAN; N_STATES];
            p.init(&u, &mut x);
            assert_eq!(x[SWITCH], on, "PELEC {pelec}");
            let mut dx = vec![f64::NAN; N_STATES];
            assert_eq!(p.output_and_derivatives(&x, &u, &mut dx), 0.0);
            assert!(dx.iter().all(|d| *d == 0.0), "{dx:?}");
        }
    }

    #[test]
    fn output_switch_has_hysteresis() {
        let p = params();
        let mut x = vec![0.0; N_STATES];
        p.init(&inputs(0.0, 0.9), &mut x);
        // A non-zero chain output to switch.
        x[RTF..RTF + 5].fill(1e-5);
        let on_output = p.output(&x, &inputs(0.0, 0.9));
        assert!(on_output > 0.0);
        let step = |pelec: f64, x: &mut Vec<f64>| (p.update_discrete(x, &inputs(0.0, pelec)), p.output(x, &inputs(0.0, pelec)));
        // Inside the band nothing changes; at PSSOFF it switches off, back inside it stays off,
        // at PSSON it comes back on.
        assert!(!step(0.89, &mut x).0);
        assert_eq!(step(0.885, &mut x), (true, 0.0));
        assert_eq!(step(0.89, &mut x), (false, 0.0));
        let (changed, y) = step(0.895, &mut x);
        assert!(changed && y > 0.0);
        // The chain runs on while the output is off: the derivatives do not depend on the switch.
        let (mut d_on, mut d_off) = (vec![0.0; N_STATES], vec![0.0; N_STATES]);
        p.derivatives(&x, &inputs(1e-4, 0.9), &mut d_on);
        x[SWITCH] = 0.0;
        p.derivatives(&x, &inputs(1e-4, 0.9), &mut d_off);
        assert_eq!(d_on, d_off);
    }

    #[test]
    fn fourth_lead_lag_and_pss2b_equivalence() {
        // T13 = 0 bypasses the fourth lead-lag: then PSS2C is PSS2B while switched on.
        let c = Pss2cParams { t12: 0.0, t13: 0.0, ..params() };
        let b = Pss2bParams {
            ics1: c.ics1,
            rembus1: c.rembus1,
            ics2: c.ics2,
            rembus2: c.rembus2,
            m: c.m,
            n: c.n,
            tw1: c.tw1,
            tw2: c.tw2,
            t6: c.t6,
            tw3: c.tw3,
            tw4: c.tw4,
            t7: c.t7,
            ks2: c.ks2,
            ks3: c.ks3,
            t8: c.t8,
            t9: c.t9,
            ks1: c.ks1,
            t1: c.t1,
            t2: c.t2,
            t3: c.t3,
            t4: c.t4,
            t10: c.t10,
            t11: c.t11,
            vs1max: c.vs1max,
            vs1min: c.vs1min,
            vs2max: c.vs2max,
            vs2min: c.vs2min,
            vstmax: c.vstmax,
            vstmin: c.vstmin,
        };
        let mut x: Vec<f64> = (0..N_STATES).map(|k| 1e-4 * ((k * 7 % 5) as f64 - 2.0)).collect();
        x[W3] = 0.9;
        x[SWITCH] = 1.0;
        let u = inputs(2e-4, 0.905);
        let (mut db, mut dc) = (vec![0.0; 17], vec![0.0; N_STATES]);
        assert_eq!(b.output_and_derivatives(&x[..17], &u, &mut db), c.output_and_derivatives(&x, &u, &mut dc));
        assert_eq!(db[..], dc[..17]);
        // T12/T13 = 3 triples the high-frequency gain of a step through the lead-lags.
        let p = Pss2cParams { t12: 0.3, t13: 0.1, ..params() };
        let mut x = vec![0.0; N_STATES];
        p.init(&inputs(0.0, 0.9), &mut x);
        x[RTF..RTF + 5].fill(1e-6);
        let expect = p.ks1 * 1e-6 * (p.t1 / p.t2) * (p.t3 / p.t4) * (p.t10 / p.t11) * 3.0;
        let y = p.output(&x, &inputs(0.0, 0.9));
        assert!((y - expect).abs() < 1e-12, "{y} vs {expect}");
        let mut dx = vec![0.0; N_STATES];
        p.derivatives(&x, &inputs(0.0, 0.9), &mut dx);
        assert!(dx[LL1 + 3] > 0.0);
    }
}
