//! ESDC2A: IEEE 421.5 (1992) DC2A excitation system, regulator limits proportional to the
//! terminal voltage (IEEE 421.5-1992 DC2A; PSS/E Model Library: ESDC2A; docs/models.md#esdc2a). Same record layout as ESDC1A.

use crate::models::interface::{DynamicModel, ExciterInputs, ExciterModel, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::DcCore;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// ESDC2A: IEEE 421.5 (1992) DC2A excitation system, regulator limits proportional to the
    /// terminal voltage (IEEE 421.5-1992 DC2A; PSS/E Model Library: ESDC2A; docs/models.md#esdc2a). Same record layout as ESDC1A.
    pub struct Esdc2aParams = "ESDC2A" {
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

impl CheckParams for Esdc2aParams {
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

/// ESDC2A dynamics (IEEE 421.5-1992 DC2A; PSS/E Model Library: ESDC2A; docs/models.md#esdc2a).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VOTHSG + VOEL − Vm − VF` (VOEL summed, non-finite = 0);
/// * lead-lag `(1+sTC)/(1+sTB)` (TB = 0 bypasses it), HV gate with VUEL (non-finite = none);
/// * regulator `VR = KA/(1+sTA)`, **non-windup** limits [VRMIN·ETERM, VRMAX·ETERM]
///   (time-varying: the lag freezes at them and its output is clamped; `enforce_limits` has no
///   ETERM, so it does not clamp this state);
/// * DC exciter `dEFD/dt = (VR − (KE + SE(EFD))·EFD)/TE`, no lower limit on EFD (the default adopted, docs/models.md#esdc2a);
/// * rate feedback `VF = KF·s/(1+sTF1) · EFD`.
///
/// Decisions: as IEEET1 — the KE = 0 rule (docs/models.md#exciters, `KE = VRMAX/(10·EFD0) − SE(EFD0)`, kept in the
/// constant state `ke`; the rule uses the unscaled VRMAX) and the VRMAX = 0 rule; SWITCH unused.
/// Initial violation: "VR" against [VRMIN·ETERM0, VRMAX·ETERM0], naming VRMIN/VRMAX scaled by
/// ETERM0 (so the "widen" policy moves VRMAX to VR0/ETERM0). The ACTIVSg2000 record (bus
/// 6216) has suspect saturation data (docs/models.md#esdc2a) and is reported, not fixed.
impl Esdc2aParams {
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
            scale_by_eterm: true,
        }
    }
}

impl DynamicModel for Esdc2aParams {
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

impl ExciterModel for Esdc2aParams {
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
    const RECORD: &str = r#"  6216 'ESDC2A' 1  0.025  9.3  0.05  0.11  0.75  1.17  -1.17  1  1  0  1  0  0.2246  2.36  2.36 3.1467  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Esdc2a(p)) = parse_one(RECORD) else {
            panic!("not a ESDC2A record");
        };
        assert_eq!(p.tr, 0.025);
        assert_eq!(p.tb, 0.11);
        assert_eq!(p.tc, 0.75);
        assert_eq!(p.vrmax, 1.17);
        assert_eq!(p.ke, 1.0);
        assert_eq!(p.kf, 0.0);
        assert_eq!(p.se1, 2.36);
        assert_eq!(p.se2, 3.1467);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Esdc2aParams::ICON_COUNT, Esdc2aParams::CON_COUNT), (0, 16));
        for n in [Esdc2aParams::VALUE_COUNT - 1, Esdc2aParams::VALUE_COUNT + 1] {
            let e = Esdc2aParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::{DynamicModel, ExciterModel};

    fn record() -> Esdc2aParams {
        let ModelParams::Exciter(ExciterParams::Esdc2a(p)) = parse_one(RECORD) else {
            panic!("not a ESDC2A record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        // The ACTIVSg2000 record saturates heavily (docs/models.md#esdc2a): VR0 is above
        // VRMAX·ETERM0, which is reported.
        let p = record();
        let mut x = vec![0.0; p.n_states()];
        let mut viol = Vec::new();
        p.init(2.0, &inputs(2.0), &mut x, &mut viol);
        assert_eq!(viol.len(), 1, "{viol:?}");
        assert_eq!(viol[0].quantity, "VR");
        assert!((viol[0].high - p.vrmax * 1.02).abs() < 1e-12);
        // With plausible saturation data it is at rest.
        let mut q = p.clone();
        q.e1 = 2.36;
        q.se1 = 0.05;
        q.e2 = 3.1467;
        q.se2 = 0.2;
        init_at_rest(&q, 1.0, inputs(1.0));
    }

    #[test]
    fn vref_step_and_scaled_limits() {
        let mut p = record();
        p.se1 = 0.0;
        let (mut x, mut inp, _) = init_at_rest(&p, 1.0, inputs(1.0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        // The lead-lag (TC/TB) passes its lead at once.
        assert!((dx[2] - p.ka * (p.tc / p.tb) * 0.01 / p.ta).abs() < 1e-9, "dVR/dt {}", dx[2]);
        // At VRMAX·ETERM, pushed outward: frozen.
        x[2] = p.vrmax * inp.eterm;
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[2], 0.0);
        // A lower ETERM lowers the ceiling: the exciter sees VRMAX·ETERM.
        inp.eterm = 0.5;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[3] - (p.vrmax * 0.5 - x[5] * x[3]) / p.te).abs() < 1e-12);
    }

    /// ACTIVSg2000 bus 6216 (ESDC2A with the suspect saturation data noted in docs/models.md#esdc2a):
    /// VR0 = (KE + SE(EFD0))·EFD0 ≈ 23.7 against VRMAX·ETERM0 = 1.22. The VR check names VRMAX
    /// (× ETERM0), so the policy widens it and the unit starts at rest instead of EFD falling
    /// from 4.18 at t = 0+ (the data themselves are reported, not fixed).
    #[test]
    fn activsg2000_bus_6216_starts_at_rest_once_widened() {
        use super::super::common::test_util::{inputs_at, widened_at_rest};
        use faer::c64;
        let rec = "  6216 'ESDC2A' 1  0.025  9.3  0.05  0.11  0.75  1.17  -1.17  1  1  0  1  0  0.2246  2.36  2.36 3.1467  /";
        let ModelParams::Exciter(e) = parse_one(rec) else { panic!() };
        let (v, i, ifd) =
            (c64::new(0.7753100536159688, -0.6931769765088881), c64::new(1.6020006672577882, -1.771536846384444), 4.176505025861481);
        let (viol, dx, _) = widened_at_rest(&e, ifd, inputs_at(v, i, ifd));
        assert_eq!(viol[0].quantity, "VR");
        assert!((viol[0].high - 1.17 * v.norm()).abs() < 1e-12);
        assert!(dx[3] < -10.0, "dEFD/dt {} with VRMAX kept", dx[3]);
    }
}
