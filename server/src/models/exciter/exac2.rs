//! EXAC2: IEEE 1981 type AC2 excitation system, high initial response with field current
//! limiter (IEEE 1981 type AC2; PSS/E Model Library: EXAC2; docs/models.md#exac2).

use crate::models::blocks::{
    integrator_nonwindup, inverse_fex, lag, lag_nonwindup, lead_lag, limit, rectified_voltage, washout, QuadraticSaturation,
};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::{ac_vfe, div_or_zero, exciter_saturation, summed_signals};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// EXAC2: IEEE 1981 type AC2 excitation system, high initial response with field current
    /// limiter (IEEE 1981 type AC2; PSS/E Model Library: EXAC2; docs/models.md#exac2).
    pub struct Exac2Params = "EXAC2" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// regulator lag time constant, s.
            tb = "TB",
            /// regulator lead time constant, s.
            tc = "TC",
            /// amplifier gain, pu.
            ka = "KA",
            /// amplifier time constant, s.
            ta = "TA",
            /// amplifier output maximum, pu.
            vamax = "VAMAX",
            /// amplifier output minimum, pu.
            vamin = "VAMIN",
            /// second-stage regulator gain, pu.
            kb = "KB",
            /// regulator output maximum, pu.
            vrmax = "VRMAX",
            /// regulator output minimum, pu.
            vrmin = "VRMIN",
            /// exciter time constant, s (> 0).
            te = "TE",
            /// field current limiter gain, pu.
            kl = "KL",
            /// exciter field current feedback gain, pu.
            kh = "KH",
            /// rate feedback gain, pu.
            kf = "KF",
            /// rate feedback time constant, s (> 0).
            tf = "TF",
            /// rectifier loading factor, pu.
            kc = "KC",
            /// demagnetising factor, pu.
            kd = "KD",
            /// exciter field constant, pu.
            ke = "KE",
            /// field current limit reference, pu.
            vlr = "VLR",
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

impl CheckParams for Exac2Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "TE", self.te, "the exciter integrates 1/TE")?;
        if self.kf != 0.0 {
            positive(m, "TF", self.tf, "the rate feedback divides by it when the gain is not 0")?;
        }
        limits_ordered(m, ("VAMIN", self.vamin), ("VAMAX", self.vamax))?;
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`Exac2Params::STATES`] order.
const VM: usize = 0;
const XLL: usize = 1;
const VA: usize = 2;
const VE: usize = 3;
const VF: usize = 4;

/// EXAC2 dynamics (IEEE 1981 type AC2; PSS/E Model Library: EXAC2; docs/models.md#exac2).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VS − Vm − VF`, `VS = VOTHSG + VUEL + VOEL` (summing point; non-finite = 0);
/// * lead-lag `(1+sTC)/(1+sTB)` (state `xll`), amplifier `VA = KA/(1+sTA)` with **non-windup**
///   limits [VAMIN, VAMAX] (state `va`);
/// * `VFE = VE·(KE + SE(VE)) + KD·XADIFD`; `VH = VA − KH·VFE`; field current limiter
///   `VL = KL·(VLR − VFE)`; LV gate; `VR = clamp(KB·min(VH, VL), VRMIN, VRMAX)` (**windup**,
///   static clamp) — signs as [O]/[A] (docs/models.md#exac2);
/// * `dVE/dt = (VR − VFE)/TE`, VE ≥ 0 (**non-windup** lower limit, state `ve`);
/// * `EFD = VE·FEX(KC·XADIFD/VE)`; rate feedback `VF = KF·s/(1+sTF) · VFE` (state `vf`).
///
/// Init: VE0 = invFEX, VR0 = VFE0, VA0 = VR0/KB + KH·VFE0, xll0 = VA0/KA, VREF = Vm0 − VS0 +
/// VA0/KA. Initial violations: "VA" against [VAMIN, VAMAX], "VR" against [VRMIN, VRMAX], and "VH"
/// when the LV gate would not pick VH at t = 0 (VH0 > VL0; reported with high = VL0, whose source
/// is VLR: VL0 = KL·VLR − KL·VFE0, so the widening policy raises VLR). Every bound names its
/// parameter, so the "widen" policy resolves them all.
/// Note the 21 Hz lightly damped exciter mode of the KF = 0.49 records (docs/models.md#exac2,
/// docs/models.md#exciter-substepping) - an integrator matter, not a model one.
impl Exac2Params {
    /// Transducer, lead-lag, amplifier output, exciter voltage, rate-feedback washout.
    pub const STATES: &'static [&'static str] = &["vm", "xll", "va", "ve", "vf"];

    fn saturation(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }

    /// The saturation curve and 1/TE, derived once per unit (a square root and five divisions): the
    /// ACTIVSg2000 EXAC2 units are sub-stepped, so their derivatives run many times a step.
    pub fn consts(&self) -> Exac2Consts {
        Exac2Consts { sat: self.saturation(), inv_te: if self.te == 0.0 { 0.0 } else { 1.0 / self.te } }
    }

    /// [`ExciterModel::derivatives`] with `c = self.consts()`.
    pub fn derivatives_with(&self, c: &Exac2Consts, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let ve = x[VE];
        let vfe = ac_vfe(ve, self.ke, self.kd, inputs.xadifd, &c.sat);
        let vm = lag(x[VM], inputs.ecomp, 1.0, self.tr);
        let vf = washout(x[VF], vfe, self.kf, self.tf);
        let verr = inputs.vref + summed_signals(inputs) - vm.y - vf.y;
        let ll = lead_lag(x[XLL], verr, self.tc, self.tb);
        let va = lag_nonwindup(x[VA], ll.y, self.ka, self.ta, self.vamin, self.vamax);
        let vh = va.y - self.kh * vfe;
        let vl = self.kl * (self.vlr - vfe);
        let vr = limit(self.kb * vh.min(vl), self.vrmin, self.vrmax);
        let e = integrator_nonwindup(ve, vr - vfe, c.inv_te, 0.0, f64::INFINITY);
        dx[VM] = vm.dx;
        dx[XLL] = ll.dx;
        dx[VA] = va.dx;
        dx[VE] = e.dx;
        dx[VF] = vf.dx;
    }
}

/// Constants EXAC2 derives from its parameters ([`Exac2Params::consts`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Exac2Consts {
    sat: Option<QuadraticSaturation>,
    /// 1/TE, or 0 with TE = 0 (the exciter voltage then holds).
    inv_te: f64,
}

impl DynamicModel for Exac2Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        // VE ≥ 0: the rectifier conducts one way.
        Some(StateLimits::NONE.with_if(self.ta != 0.0, VA, self.vamin, self.vamax).with(VE, 0.0, f64::INFINITY))
    }
}

impl ExciterModel for Exac2Params {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.saturation();
        let ve0 = inverse_fex(efd0, self.kc, inputs.xadifd);
        let vfe0 = ac_vfe(ve0, self.ke, self.kd, inputs.xadifd, &sat);
        let vr0 = vfe0;
        let va0 = div_or_zero(vr0, self.kb) + self.kh * vfe0;
        let vll0 = div_or_zero(va0, self.ka);
        x[VM] = inputs.ecomp;
        x[XLL] = vll0;
        x[VA] = va0;
        x[VE] = ve0;
        x[VF] = vfe0;
        check_limit_fields(violations, "VA", va0, (self.vamin, Some(LimitField::of("vamin"))), (self.vamax, Some(LimitField::of("vamax"))));
        check_limit_fields(violations, "VR", vr0, (self.vrmin, Some(LimitField::of("vrmin"))), (self.vrmax, Some(LimitField::of("vrmax"))));
        let vh0 = va0 - self.kh * vfe0;
        let vl0 = self.kl * (self.vlr - vfe0);
        // VL = KL·(VLR − VFE0) = KL·VLR − KL·VFE0: affine in VLR.
        check_limit_fields(
            violations,
            "VH",
            vh0,
            (f64::NEG_INFINITY, None),
            (vl0, Some(LimitField::scaled("vlr", self.kl, -self.kl * vfe0))),
        );
        inputs.ecomp - summed_signals(inputs) + vll0
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        let ve = x[VE].max(0.0);
        rectified_voltage(ve, self.kc, inputs.xadifd)
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        self.derivatives_with(&self.consts(), x, inputs, dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  1049 'EXAC2' 1  0  1  1  1000  0.05  100  -100  1  27.2628  -27.2628  1.3  4  0  0.49  1  0.1  1.6  1  14  3.6225  0.0004  4.83  0.0106  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Exac2(p)) = parse_one(RECORD) else {
            panic!("not a EXAC2 record");
        };
        assert_eq!(p.ka, 1000.0);
        assert_eq!(p.kb, 1.0);
        assert_eq!(p.vrmax, 27.2628);
        assert_eq!(p.kl, 4.0);
        assert_eq!(p.kh, 0.0);
        assert_eq!(p.kf, 0.49);
        assert_eq!(p.vlr, 14.0);
        assert_eq!(p.se2, 0.0106);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Exac2Params::ICON_COUNT, Exac2Params::CON_COUNT), (0, 23));
        for n in [Exac2Params::VALUE_COUNT - 1, Exac2Params::VALUE_COUNT + 1] {
            let e = Exac2Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::DynamicModel;

    fn record() -> Exac2Params {
        let ModelParams::Exciter(ExciterParams::Exac2(p)) = parse_one(RECORD) else {
            panic!("not a EXAC2 record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (_, _, viol) = init_at_rest(&p, 2.0, inputs(2.2));
        assert!(viol.is_empty(), "{viol:?}");
        let mut q = p.clone();
        q.kh = 0.2;
        q.tc = 0.5;
        init_at_rest(&q, 2.0, inputs(2.2));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.2));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        // TB = TC: the lead-lag passes the step at once.
        assert!((dx[VA] - p.ka * 0.01 / p.ta).abs() < 1e-8, "dVA/dt {}", dx[VA]);
        assert!(dx[VE].abs() < 1e-12);
    }

    #[test]
    fn limits() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.2));
        x[VA] = 1e4;
        p.enforce_limits(&mut x);
        assert_eq!(x[VA], p.vamax);
        inp.vref += 1.0;
        let dx = derivs(&p, &x, &inp);
        assert_eq!(dx[VA], 0.0, "VA frozen at VAMAX");
        // VR = KB·min(VH, VL) clamped: with VA = 100 the field current limiter or VRMAX binds.
        let vfe = ac_vfe(x[VE], p.ke, p.kd, inp.xadifd, &p.saturation());
        let vr = (p.kb * (p.vamax - p.kh * vfe).min(p.kl * (p.vlr - vfe))).min(p.vrmax);
        assert!((dx[VE] - (vr - vfe) / p.te).abs() < 1e-12);
        inp.vref -= 2.0;
        assert!(derivs(&p, &x, &inp)[2] < 0.0);
    }
}
