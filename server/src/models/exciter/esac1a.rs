//! ESAC1A: IEEE 421.5 (1992) AC1A excitation system (PSS/E Model Library: ESAC1A; docs/models.md#esac1a).
//! Note the PSS/E order: VRMAX and VRMIN come last, after the saturation data.

use crate::models::blocks::{
    integrator_nonwindup, inverse_fex, lag, lag_nonwindup, lead_lag, rectified_voltage, washout, QuadraticSaturation,
};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::{ac_vfe, div_or_zero, exciter_saturation, hv_gate, lv_gate};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// ESAC1A: IEEE 421.5 (1992) AC1A excitation system (PSS/E Model Library: ESAC1A; docs/models.md#esac1a).
    /// Note the PSS/E order: VRMAX and VRMIN come last, after the saturation data.
    pub struct Esac1aParams = "ESAC1A" {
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
            vamax = "VAMAX",
            /// regulator output minimum, pu.
            vamin = "VAMIN",
            /// exciter time constant, s (> 0).
            te = "TE",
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
            /// first exciter saturation point: exciter output voltage, pu.
            e1 = "E1",
            /// saturation factor at E1, pu.
            se1 = "SE(E1)",
            /// second exciter saturation point: exciter output voltage, pu.
            e2 = "E2",
            /// saturation factor at E2, pu.
            se2 = "SE(E2)",
            /// exciter field voltage maximum, pu.
            vrmax = "VRMAX",
            /// exciter field voltage minimum, pu.
            vrmin = "VRMIN",
        }
    }
}

impl CheckParams for Esac1aParams {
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

/// Indices of the states in the model's slice, in [`Esac1aParams::STATES`] order.
const VM: usize = 0;
const XLL: usize = 1;
const VA: usize = 2;
const VE: usize = 3;
const VF: usize = 4;

/// ESAC1A dynamics (IEEE 421.5-1992 AC1A; PSS/E Model Library: ESAC1A; docs/models.md#esac1a).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VOTHSG − Vm − VF`;
/// * lead-lag `(1+sTC)/(1+sTB)` (state `xll`), then `VA = KA/(1+sTA)` with **non-windup** limits
///   [VAMIN, VAMAX] (state `va`; TA = 0: clamped gain);
/// * HV gate with VUEL, LV gate with VOEL (non-finite = no limiter), then the **windup** (static)
///   clamp `VR = clamp(·, VRMIN, VRMAX)`;
/// * `VFE = VE·(KE + SE(VE)) + KD·XADIFD`, `dVE/dt = (VR − VFE)/TE`, VE ≥ 0 (**non-windup** lower
///   limit at zero, state `ve`);
/// * `EFD = VE·FEX(KC·XADIFD/VE)` (algebraic from the state and the present field current);
/// * rate feedback `VF = KF·s/(1+sTF) · VFE` (state `vf`), from VFE (docs/models.md#esac1a).
///
/// Init (docs/models.md#exac1, docs/models.md#esac1a): VE0 = invFEX(EFD0, KC, XADIFD0), VFE0, VA0 = VR0 = VFE0, xll0 = VA0/KA,
/// vf0 = VFE0, VREF = Vm0 − VOTHSG0 + VA0/KA. Initial violations reported: "VA" against
/// [VAMIN, VAMAX] and "VR" against [VRMIN, VRMAX]. TE must be > 0 (TE = 0 freezes VE).
impl Esac1aParams {
    /// Transducer, lead-lag, regulator output, exciter voltage, rate-feedback washout.
    pub const STATES: &'static [&'static str] = &["vm", "xll", "va", "ve", "vf"];

    fn saturation(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }
}

impl DynamicModel for Esac1aParams {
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

impl ExciterModel for Esac1aParams {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.saturation();
        let ve0 = inverse_fex(efd0, self.kc, inputs.xadifd);
        let vfe0 = ac_vfe(ve0, self.ke, self.kd, inputs.xadifd, &sat);
        let va0 = vfe0;
        let vll0 = div_or_zero(va0, self.ka);
        x[VM] = inputs.ecomp;
        x[XLL] = vll0;
        x[VA] = va0;
        x[VE] = ve0;
        x[VF] = vfe0;
        check_limit_fields(violations, "VA", va0, (self.vamin, Some(LimitField::of("vamin"))), (self.vamax, Some(LimitField::of("vamax"))));
        check_limit_fields(violations, "VR", va0, (self.vrmin, Some(LimitField::of("vrmin"))), (self.vrmax, Some(LimitField::of("vrmax"))));
        inputs.ecomp - inputs.vothsg + vll0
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
        let verr = inputs.vref + inputs.vothsg - vm.y - vf.y;
        let ll = lead_lag(x[XLL], verr, self.tc, self.tb);
        let va = lag_nonwindup(x[VA], ll.y, self.ka, self.ta, self.vamin, self.vamax);
        let vr = lv_gate(hv_gate(va.y, inputs.vuel), inputs.voel).clamp(self.vrmin.min(self.vrmax), self.vrmax.max(self.vrmin));
        let k = if self.te == 0.0 { 0.0 } else { 1.0 / self.te };
        let e = integrator_nonwindup(ve, vr - vfe, k, 0.0, f64::INFINITY);
        dx[VM] = vm.dx;
        dx[XLL] = ll.dx;
        dx[VA] = va.dx;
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

    /// From shared/validation/psse/TGOV1/ThreeBus_TGOV1.dyr.
    const RECORD: &str = r#"    102 'ESAC1A' 1    0.10000E-01  0.10000       0.0000       200.00
         0.50000E-01   7.0000      -7.0000       1.3330      0.20000E-01
         0.80000       0.0000       0.0000       1.0000       0.0000
          0.0000       0.0000       0.0000       10.000      -10.000    /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Esac1a(p)) = parse_one(RECORD) else {
            panic!("not a ESAC1A record");
        };
        assert_eq!(p.tr, 0.01);
        assert_eq!(p.ka, 200.0);
        assert_eq!(p.vamin, -7.0);
        assert_eq!(p.te, 1.333);
        assert_eq!(p.ke, 1.0);
        assert_eq!(p.vrmax, 10.0);
        assert_eq!(p.vrmin, -10.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Esac1aParams::ICON_COUNT, Esac1aParams::CON_COUNT), (0, 19));
        for n in [Esac1aParams::VALUE_COUNT - 1, Esac1aParams::VALUE_COUNT + 1] {
            let e = Esac1aParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::DynamicModel;

    /// ACTIVSg2000 record (docs/models.md#esac1a): KC, KD and saturation active.
    const ACTIVSG_RECORD: &str =
        r#"4026 'ESAC1A' 1 0 0 0 325.988 0.1 15.2173 -15.2173 0.9361 0.0243 1 0.2 1 1 4.181 0.0615 5.5747 0.5533 9 -9 /"#;

    fn record(r: &str) -> Esac1aParams {
        let ModelParams::Exciter(ExciterParams::Esac1a(p)) = parse_one(r) else {
            panic!("not a ESAC1A record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        for r in [RECORD, ACTIVSG_RECORD] {
            let p = record(r);
            let (x, _, viol) = init_at_rest(&p, 2.0, inputs(2.1));
            assert!(viol.is_empty(), "{viol:?}");
            if p.kc > 0.0 {
                assert!(x[VE] > 2.0, "VE0 {} above EFD0 with rectifier loading", x[VE]);
            }
        }
    }

    #[test]
    fn vref_step() {
        let p = record(ACTIVSG_RECORD);
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.1));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[VA] - p.ka * 0.01 / p.ta).abs() < 1e-9, "dVA/dt {}", dx[VA]);
        assert_eq!(dx[VE], 0.0);
        // The three-bus record has a lead-lag (TB = 0.1, TC = 0) and TR.
        let p = record(RECORD);
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.1));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XLL] - 0.01 / p.tb).abs() < 1e-12);
        assert_eq!(dx[VA], 0.0, "TC = 0: the lag part has not moved yet");
    }

    #[test]
    fn limits() {
        let p = record(ACTIVSG_RECORD);
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.1));
        x[VA] = 100.0;
        x[VE] = -1.0;
        p.enforce_limits(&mut x);
        assert_eq!(x[VA], p.vamax);
        assert_eq!(x[VE], 0.0);
        inp.vref += 1.0;
        let dx = derivs(&p, &x, &inp);
        assert_eq!(dx[VA], 0.0, "VA pushed beyond VAMAX");
        // VR is clamped at VRMAX (9) although VA = 15.2.
        let vfe = ac_vfe(0.0, p.ke, p.kd, inp.xadifd, &p.saturation());
        assert!((dx[VE] - (p.vrmax - vfe) / p.te).abs() < 1e-12);
        // VE at zero and driven down stays there.
        x[VA] = p.vamin;
        inp.vref -= 10.0;
        assert_eq!(derivs(&p, &x, &inp)[3], 0.0);
        assert_eq!(p.efd(&x, &inp), 0.0);
    }
}
