//! EXAC1: IEEE 1981 type AC1 excitation system (PSS/E Model Library: EXAC1; docs/models.md#exac1).

use crate::models::blocks::{
    integrator_nonwindup, inverse_fex, lag, lag_nonwindup, lead_lag, rectified_voltage, washout, QuadraticSaturation,
};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::{ac_vfe, div_or_zero, exciter_saturation, summed_signals};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// EXAC1: IEEE 1981 type AC1 excitation system (PSS/E Model Library: EXAC1; docs/models.md#exac1).
    pub struct Exac1Params = "EXAC1" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// regulator lag time constant, s.
            tb = "TB",
            /// regulator lead time constant, s.
            tc = "TC",
            /// regulator gain, pu.
            ka = "KA",
            /// regulator time constant, s.
            ta = "TA",
            /// regulator output maximum, pu.
            vrmax = "VRMAX",
            /// regulator output minimum, pu.
            vrmin = "VRMIN",
            /// exciter time constant, s (> 0).
            te = "TE",
            /// rate feedback gain, pu.
            kf = "KF",
            /// rate feedback time constant, s (> 0).
            tf = "TF",
            /// rectifier loading factor (commutating reactance), pu.
            kc = "KC",
            /// demagnetising factor (field current feedback), pu.
            kd = "KD",
            /// exciter field constant, pu.
            ke = "KE",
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

impl CheckParams for Exac1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "TE", self.te, "the exciter integrates 1/TE")?;
        if self.kf != 0.0 {
            positive(m, "TF", self.tf, "the rate feedback divides by it when the gain is not 0")?;
        }
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`Exac1Params::STATES`] order.
const VM: usize = 0;
const XLL: usize = 1;
const VR: usize = 2;
const VE: usize = 3;
const VF: usize = 4;

/// EXAC1 dynamics (IEEE 1981 type AC1; PSS/E Model Library: EXAC1; docs/models.md#exac1).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VS − Vm − VF`, `VS = VOTHSG + VUEL + VOEL` (summing point of the 1981 model;
///   non-finite = 0);
/// * lead-lag `(1+sTC)/(1+sTB)` (state `xll`), regulator `VR = KA/(1+sTA)` with **non-windup**
///   limits [VRMIN, VRMAX] (state `vr`);
/// * `VFE = VE·(KE + SE(VE)) + KD·XADIFD`, `dVE/dt = (VR − VFE)/TE`, VE ≥ 0 (**non-windup** lower
///   limit, state `ve`);
/// * `EFD = VE·FEX(KC·XADIFD/VE)`;
/// * rate feedback `VF = KF·s/(1+sTF) · VFE` (from VFE, confirmed [V], docs/models.md#exac1).
///
/// Init: VE0 = invFEX, VR0 = VFE0, xll0 = VR0/KA, vf0 = VFE0, VREF = Vm0 − VS0 + VR0/KA.
/// Initial violation: "VR" against [VRMIN, VRMAX]. TE must be > 0 (TE = 0 freezes VE).
impl Exac1Params {
    /// Transducer, lead-lag, regulator output, exciter voltage, rate-feedback washout.
    pub const STATES: &'static [&'static str] = &["vm", "xll", "vr", "ve", "vf"];

    fn saturation(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }
}

impl DynamicModel for Exac1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        // VE ≥ 0: the rectifier conducts one way.
        Some(StateLimits::NONE.with_if(self.ta != 0.0, VR, self.vrmin, self.vrmax).with(VE, 0.0, f64::INFINITY))
    }
}

impl ExciterModel for Exac1Params {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.saturation();
        let ve0 = inverse_fex(efd0, self.kc, inputs.xadifd);
        let vfe0 = ac_vfe(ve0, self.ke, self.kd, inputs.xadifd, &sat);
        let vll0 = div_or_zero(vfe0, self.ka);
        x[VM] = inputs.ecomp;
        x[XLL] = vll0;
        x[VR] = vfe0;
        x[VE] = ve0;
        x[VF] = vfe0;
        check_limit_fields(
            violations,
            "VR",
            vfe0,
            (self.vrmin, Some(LimitField::of("vrmin"))),
            (self.vrmax, Some(LimitField::of("vrmax"))),
        );
        inputs.ecomp - summed_signals(inputs) + vll0
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        let ve = x[VE].max(0.0);
        rectified_voltage(ve, self.kc, inputs.xadifd)
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let sat = self.saturation();
        let ve = x[VE];
        let vfe = ac_vfe(ve, self.ke, self.kd, inputs.xadifd, &sat);
        let vm = lag(x[VM], inputs.ecomp, 1.0, self.tr);
        let vf = washout(x[VF], vfe, self.kf, self.tf);
        let verr = inputs.vref + summed_signals(inputs) - vm.y - vf.y;
        let ll = lead_lag(x[XLL], verr, self.tc, self.tb);
        let vr = lag_nonwindup(x[VR], ll.y, self.ka, self.ta, self.vrmin, self.vrmax);
        let k = if self.te == 0.0 { 0.0 } else { 1.0 / self.te };
        let e = integrator_nonwindup(ve, vr.y - vfe, k, 0.0, f64::INFINITY);
        dx[VM] = vm.dx;
        dx[XLL] = ll.dx;
        dx[VR] = vr.dx;
        dx[VE] = e.dx;
        dx[VF] = vf.dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str =
        r#"  2057 'EXAC1' 1  0  0  0  400  0.05  5.2477  -5.2477  1.1  0.035  1  0.2469  0.5  1  2.7077  0.0366  3.6102  0.1831  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Exac1(p)) = parse_one(RECORD) else {
            panic!("not a EXAC1 record");
        };
        assert_eq!(p.ka, 400.0);
        assert_eq!(p.vrmin, -5.2477);
        assert_eq!(p.te, 1.1);
        assert_eq!(p.kc, 0.2469);
        assert_eq!(p.kd, 0.5);
        assert_eq!(p.ke, 1.0);
        assert_eq!(p.se2, 0.1831);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Exac1Params::ICON_COUNT, Exac1Params::CON_COUNT), (0, 17));
        for n in [Exac1Params::VALUE_COUNT - 1, Exac1Params::VALUE_COUNT + 1] {
            let e = Exac1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::DynamicModel;

    fn record() -> Exac1Params {
        let ModelParams::Exciter(ExciterParams::Exac1(p)) = parse_one(RECORD) else {
            panic!("not a EXAC1 record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (x, _, viol) = init_at_rest(&p, 2.0, inputs(2.2));
        assert!(viol.is_empty(), "{viol:?}");
        assert!(x[VE] > 2.0);
        let mut q = p.clone();
        q.tb = 1.0;
        q.tc = 0.3;
        q.tr = 0.02;
        init_at_rest(&q, 2.0, inputs(2.2));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.2));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[VR] - p.ka * 0.01 / p.ta).abs() < 1e-9, "dVR/dt {}", dx[VR]);
        assert!(dx[VE].abs() < 1e-12);
    }

    #[test]
    fn limits() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.2));
        x[VR] = 1e3;
        p.enforce_limits(&mut x);
        assert_eq!(x[VR], p.vrmax);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[2], 0.0);
        inp.vref -= 2.0;
        assert!(derivs(&p, &x, &inp)[2] < 0.0);
        // VE at zero, driven down: held.
        x[VR] = p.vrmin;
        x[VE] = -0.5;
        p.enforce_limits(&mut x);
        assert_eq!(x[VE], 0.0);
        assert_eq!(derivs(&p, &x, &inp)[3], 0.0);
    }
}
