//! ESDC1A: IEEE 421.5 (1992) DC1A excitation system (PSS/E Model Library: ESDC1A; docs/models.md#esdc1a).
//! Voltages are pu of the EFD base.

use crate::models::interface::{DynamicModel, ExciterInputs, ExciterModel, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::DcCore;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// ESDC1A: IEEE 421.5 (1992) DC1A excitation system (PSS/E Model Library: ESDC1A; docs/models.md#esdc1a).
    /// Voltages are pu of the EFD base.
    pub struct Esdc1aParams = "ESDC1A" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// regulator gain, pu.
            ka = "KA",
            /// regulator time constant, s.
            ta = "TA",
            /// regulator lag time constant, s.
            tb = "TB",
            /// regulator lead time constant, s.
            tc = "TC",
            /// regulator output maximum, pu (0: computed at initialisation).
            vrmax = "VRMAX",
            /// regulator output minimum, pu.
            vrmin = "VRMIN",
            /// exciter field constant, pu (0: computed at initialisation).
            ke = "KE",
            /// exciter time constant, s (> 0).
            te = "TE",
            /// rate feedback gain, pu.
            kf = "KF",
            /// rate feedback time constant, s (> 0).
            tf1 = "TF1",
            /// PSS/E switch, not used in the equations.
            switch = "SWITCH",
            /// first exciter saturation point: exciter output voltage, pu.
            e1 = "E1",
            /// saturation factor at E1, pu.
            se1 = "SE(E1)",
            /// second exciter saturation point: exciter output voltage, pu.
            e2 = "E2",
            /// saturation factor at E2, pu.
            se2 = "SE(E2)",
        }
    }
}

impl CheckParams for Esdc1aParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "TE", self.te, "the exciter integrates 1/TE")?;
        if self.kf != 0.0 {
            positive(m, "TF1", self.tf1, "the rate feedback divides by it when the gain is not 0")?;
        }
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        Ok(())
    }
}

/// ESDC1A dynamics (IEEE 421.5-1992 DC1A; PSS/E Model Library: ESDC1A; docs/models.md#esdc1a).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VOTHSG + VOEL − Vm − VF` (VOEL summed, non-finite = 0);
/// * lead-lag `(1+sTC)/(1+sTB)` (TB = 0 bypasses it), HV gate with VUEL (non-finite = none);
/// * regulator `VR = KA/(1+sTA)`, **non-windup** limits [VRMIN, VRMAX];
/// * DC exciter `dEFD/dt = (VR − (KE + SE(EFD))·EFD)/TE`, no lower limit on EFD (the default adopted, docs/models.md#esdc1a);
/// * rate feedback `VF = KF·s/(1+sTF1) · EFD`.
///
/// Decisions: as IEEET1 — the KE = 0 rule (docs/models.md#exciters, `KE = VRMAX/(10·EFD0) − SE(EFD0)`, kept in the
/// constant state `ke`) and the VRMAX = 0 rule; SWITCH unused. Initial violation: "VR".
impl Esdc1aParams {
    /// Transducer, lead-lag, regulator, field voltage, rate-feedback washout, KE in use.
    pub const STATES: &'static [&'static str] = DcCore::STATES;

    fn core(&self) -> DcCore {
        DcCore {
            tr: self.tr,
            ka: self.ka,
            ta: self.ta,
            tb: self.tb,
            tc: self.tc,
            vrmax: self.vrmax,
            vrmin: self.vrmin,
            ke: self.ke,
            te: self.te,
            kf: self.kf,
            tf: self.tf1,
            e1: self.e1,
            se1: self.se1,
            e2: self.e2,
            se2: self.se2,
            scale_by_eterm: false,
        }
    }
}

impl DynamicModel for Esdc1aParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(self.core().state_limits())
    }
}

impl ExciterModel for Esdc1aParams {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        self.core().init(efd0, inputs, x, violations)
    }
    fn efd(&self, x: &[f64], _inputs: &ExciterInputs) -> f64 {
        x[super::common::EFD]
    }
    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        self.core().derivatives(x, inputs, dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  3106 'ESDC1A' 1  0.06  40  0.05  0  0  10  -10  0  0.9  0.0378  1  0  2.3636  0.127  3.1515  0.381  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Esdc1a(p)) = parse_one(RECORD) else {
            panic!("not a ESDC1A record");
        };
        assert_eq!(p.tr, 0.06);
        assert_eq!(p.ka, 40.0);
        assert_eq!(p.vrmin, -10.0);
        assert_eq!(p.te, 0.9);
        assert_eq!(p.tf1, 1.0);
        assert_eq!(p.e1, 2.3636);
        assert_eq!(p.se2, 0.381);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Esdc1aParams::ICON_COUNT, Esdc1aParams::CON_COUNT), (0, 16));
        for n in [Esdc1aParams::VALUE_COUNT - 1, Esdc1aParams::VALUE_COUNT + 1] {
            let e = Esdc1aParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::DynamicModel;

    fn record() -> Esdc1aParams {
        let ModelParams::Exciter(ExciterParams::Esdc1a(p)) = parse_one(RECORD) else {
            panic!("not a ESDC1A record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (x, _, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty(), "{viol:?}");
        assert!((x[2] - 0.1 * p.vrmax).abs() < 1e-12, "KE = 0 rule: VR0 = VRMAX/10");
        let mut q = p.clone();
        q.tb = 0.5;
        q.tc = 0.2;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[2] - p.ka * 0.01 / p.ta).abs() < 1e-12, "dVR/dt {}", dx[2]);
        assert!(dx[3].abs() < 1e-12);
    }

    #[test]
    fn regulator_is_non_windup() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        x[2] = 1e3;
        p.enforce_limits(&mut x);
        assert_eq!(x[2], p.vrmax);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[2], 0.0);
        inp.vref -= 2.0;
        assert!(derivs(&p, &x, &inp)[2] < 0.0);
        // The HV gate: a large VUEL lifts the regulator input.
        inp.vuel = 5.0;
        assert_eq!(derivs(&p, &x, &inp)[2], 0.0, "VUEL holds VR up at VRMAX");
    }
}
