//! ESAC6A: IEEE 421.5 (1992) AC6A excitation system, regulator limits proportional to the
//! terminal voltage (IEEE 421.5-1992 AC6A; PSS/E Model Library: ESAC6A; docs/models.md#esac6a).

use crate::models::blocks::{integrator_nonwindup, inverse_fex, lag, lead_lag, rectified_voltage, BlockOut, QuadraticSaturation};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::{ac_vfe, div_or_zero, exciter_saturation, summed_signals};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// ESAC6A: IEEE 421.5 (1992) AC6A excitation system, regulator limits proportional to the
    /// terminal voltage (IEEE 421.5-1992 AC6A; PSS/E Model Library: ESAC6A; docs/models.md#esac6a).
    pub struct Esac6aParams = "ESAC6A" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// regulator gain, pu.
            ka = "KA",
            /// regulator lag time constant, s.
            ta = "TA",
            /// regulator lead time constant, s.
            tk = "TK",
            /// second lag time constant, s.
            tb = "TB",
            /// second lead time constant, s.
            tc = "TC",
            /// regulator output maximum, pu.
            vamax = "VAMAX",
            /// regulator output minimum, pu.
            vamin = "VAMIN",
            /// exciter field voltage maximum, pu (multiplied by ETERM).
            vrmax = "VRMAX",
            /// exciter field voltage minimum, pu (multiplied by ETERM).
            vrmin = "VRMIN",
            /// exciter time constant, s (> 0).
            te = "TE",
            /// field current limiter pickup level on VFE, pu.
            vfelim = "VFELIM",
            /// field current limiter gain, pu.
            kh = "KH",
            /// field current limiter output maximum, pu (minimum is 0).
            vhmax = "VHMAX",
            /// field current limiter lag time constant, s.
            th = "TH",
            /// field current limiter lead time constant, s.
            tj = "TJ",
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
        }
    }
}

impl CheckParams for Esac6aParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "TE", self.te, "the exciter integrates 1/TE")?;
        limits_ordered(m, ("VAMIN", self.vamin), ("VAMAX", self.vamax))?;
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`Esac6aParams::STATES`] order.
const VM: usize = 0;
const XA: usize = 1;
const XLL: usize = 2;
const VE: usize = 3;
const XH: usize = 4;

/// ESAC6A dynamics (IEEE 421.5-1992 AC6A; PSS/E Model Library: ESAC6A; docs/models.md#esac6a).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VS − Vm` (no rate feedback), `VS = VOTHSG + VUEL + VOEL` (summed, non-finite
///   = 0);
/// * `VA = KA·(1+sTK)/(1+sTA) · Verr` (state `xa`), output limited [VAMIN, VAMAX], **non-windup**
///   by freezing the state when the limited output is at a bound and the state drives it outward
///   (docs/models.md#esac6a: limits on this block's output, as the IEEE drawing);
/// * `VLL = (1+sTC)/(1+sTB) · VA` (state `xll`);
/// * field current limiter `VH = (1+sTJ)/(1+sTH) · KH·(VFE − VFELIM)` (state `xh`), output limited
///   [0, VHMAX] in the same non-windup way;
/// * `VR = clamp(VLL − VH, VRMIN·ETERM, VRMAX·ETERM)` (static; × ETERM, docs/models.md#esac6a);
/// * `VFE = VE·(KE + SE(VE)) + KD·XADIFD`, `dVE/dt = (VR − VFE)/TE`, VE ≥ 0 (**non-windup**);
/// * `EFD = VE·FEX(KC·XADIFD/VE)`.
///
/// `enforce_limits` clamps `xa` to [VAMIN, VAMAX] (its steady value is VA) and VE at 0; `xh` is not
/// clamped (its normal value KH·(VFE − VFELIM) is below the output floor 0).
/// Init: VE0 = invFEX, VH0 = clamp(KH(VFE0 − VFELIM), 0, VHMAX), VR0 = VFE0, VA0 = VLL0 = VR0 +
/// VH0, xa0 = xll0 = VA0, VREF = Vm0 − VS0 + VA0/KA. Initial violations: "VA" (VAMIN/VAMAX),
/// "VR" (against the ETERM0-scaled limits, naming VRMIN/VRMAX × ETERM0).
impl Esac6aParams {
    /// Transducer, TK/TA lead-lag, TC/TB lead-lag, exciter voltage, TJ/TH limiter lead-lag.
    pub const STATES: &'static [&'static str] = &["vm", "xa", "xll", "ve", "xh"];

    fn saturation(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }
}

/// A lead-lag block whose output is limited to [lo, hi], its state frozen while the output sits
/// at a limit and the state moves it further out.
fn limited_lead_lag(x: f64, u: f64, t1: f64, t2: f64, lo: f64, hi: f64) -> BlockOut {
    let b = lead_lag(x, u, t1, t2);
    let (lo, hi) = (lo.min(hi), hi.max(lo));
    let dx = if (b.y >= hi && b.dx > 0.0) || (b.y <= lo && b.dx < 0.0) { 0.0 } else { b.dx };
    BlockOut { y: b.y.clamp(lo, hi), dx }
}

impl DynamicModel for Esac6aParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        // VE ≥ 0: the rectifier conducts one way.
        Some(StateLimits::NONE.with_if(self.ta != 0.0, XA, self.vamin, self.vamax).with(VE, 0.0, f64::INFINITY))
    }
}

impl ExciterModel for Esac6aParams {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.saturation();
        let ve0 = inverse_fex(efd0, self.kc, inputs.xadifd);
        let vfe0 = ac_vfe(ve0, self.ke, self.kd, inputs.xadifd, &sat);
        let uh0 = self.kh * (vfe0 - self.vfelim);
        let vh0 = uh0.clamp(0.0_f64.min(self.vhmax), self.vhmax.max(0.0));
        let va0 = vfe0 + vh0;
        x[VM] = inputs.ecomp;
        x[XA] = va0;
        x[XLL] = va0;
        x[VE] = ve0;
        x[XH] = uh0;
        check_limit_fields(violations, "VA", va0, (self.vamin, Some(LimitField::of("vamin"))), (self.vamax, Some(LimitField::of("vamax"))));
        check_limit_fields(
            violations,
            "VR",
            vfe0,
            (self.vrmin * inputs.eterm, Some(LimitField::scaled("vrmin", inputs.eterm, 0.0))),
            (self.vrmax * inputs.eterm, Some(LimitField::scaled("vrmax", inputs.eterm, 0.0))),
        );
        inputs.ecomp - summed_signals(inputs) + div_or_zero(va0, self.ka)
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
        let verr = inputs.vref + summed_signals(inputs) - vm.y;
        let va = limited_lead_lag(x[XA], self.ka * verr, self.tk, self.ta, self.vamin, self.vamax);
        let ll = lead_lag(x[XLL], va.y, self.tc, self.tb);
        let vh = limited_lead_lag(x[XH], self.kh * (vfe - self.vfelim), self.tj, self.th, 0.0, self.vhmax);
        let (lo, hi) = (self.vrmin * inputs.eterm, self.vrmax * inputs.eterm);
        let vr = (ll.y - vh.y).clamp(lo.min(hi), hi.max(lo));
        let k = if self.te == 0.0 { 0.0 } else { 1.0 / self.te };
        let e = integrator_nonwindup(ve, vr - vfe, k, 0.0, f64::INFINITY);
        dx[VM] = vm.dx;
        dx[XA] = va.dx;
        dx[XLL] = ll.dx;
        dx[VE] = e.dx;
        dx[XH] = vh.dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  2056 'ESAC6A' 1  0  575.606  17.4788  3  0.1399  0.9  9.08  -9.08  9.08  -9.08  1  100  0  10  0  0  0  0  1  5.0009  0.1209  6.6679  0.806  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Esac6a(p)) = parse_one(RECORD) else {
            panic!("not a ESAC6A record");
        };
        assert_eq!(p.ka, 575.606);
        assert_eq!(p.ta, 17.4788);
        assert_eq!(p.tk, 3.0);
        assert_eq!(p.vrmin, -9.08);
        assert_eq!(p.vfelim, 100.0);
        assert_eq!(p.vhmax, 10.0);
        assert_eq!(p.ke, 1.0);
        assert_eq!(p.se2, 0.806);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Esac6aParams::ICON_COUNT, Esac6aParams::CON_COUNT), (0, 23));
        for n in [Esac6aParams::VALUE_COUNT - 1, Esac6aParams::VALUE_COUNT + 1] {
            let e = Esac6aParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::DynamicModel;

    fn record() -> Esac6aParams {
        let ModelParams::Exciter(ExciterParams::Esac6a(p)) = parse_one(RECORD) else {
            panic!("not a ESAC6A record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (_, _, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty(), "{viol:?}");
        // With the field current limiter path, rectifier loading and KD.
        let mut q = p.clone();
        q.kh = 2.0;
        q.vfelim = 2.5;
        q.tj = 0.1;
        q.th = 0.5;
        q.kc = 0.2;
        q.kd = 0.5;
        q.tr = 0.02;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        // dxa/dt = (KA·ΔVerr)/TA and dxll/dt follows the lead TK/TA of VA.
        assert!((dx[XA] - p.ka * 0.01 / p.ta).abs() < 1e-9, "dxa/dt {}", dx[XA]);
        let dva = p.ka * 0.01 * p.tk / p.ta;
        assert!((dx[XLL] - dva / p.tb).abs() < 1e-9, "dxll/dt {}", dx[XLL]);
    }

    #[test]
    fn limits() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        x[XA] = 1e3;
        p.enforce_limits(&mut x);
        assert_eq!(x[XA], p.vamax);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0, "VA at VAMAX, pushed outward");
        inp.vref -= 1.001;
        assert!(derivs(&p, &x, &inp)[1] < 0.0, "leaves VAMAX when the error turns back");
        inp.vref -= 1.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0, "output at VAMIN, pushed down: frozen");
        // VR limits scale with ETERM.
        inp.vref += 2.001;
        x[XLL] = p.vamax;
        inp.eterm = 0.5;
        let dx = derivs(&p, &x, &inp);
        let vfe = ac_vfe(x[VE], p.ke, p.kd, inp.xadifd, &p.saturation());
        assert!((dx[VE] - (p.vrmax * 0.5 - vfe) / p.te).abs() < 1e-12);
    }

    /// ACTIVSg2000 buses 4030 and 6110 (ESAC6A with KD = 22.5): VFE0 = VE0·KE + KD·XADIFD0 ≈ 37
    /// is far above VAMAX = VRMAX = 9.08 (VR limits × ETERM0). With the bounds kept, VR is clamped
    /// to 9.08·ETERM and VE collapses (EFD 1.56 → 0 within a second at bus 4030); the VA and VR
    /// checks now name VAMAX and VRMAX (× ETERM0), and the widened unit starts at rest.
    #[test]
    fn activsg2000_units_above_their_limits_start_at_rest_once_widened() {
        use super::super::common::test_util::{inputs_at, widened_at_rest};
        use faer::c64;
        let cases = [
            (
                "  4030 'ESAC6A' 1  0.05  447.905  23.7312  3  0.2092  0.9  9.08  -9.08  9.08  -9.08  0.5  0  0  1  1  0.25  0.225  22.5  1  5.678  0.0277  7.5707  0.1846  /",
                c64::new(0.8699541692921808, -0.5131079256171663),
                c64::new(0.5414271314727065, -0.2838164186378315),
                1.5623402238188029,
            ),
            (
                "  6110 'ESAC6A' 1  0.05  519.385  14.1439  3  0.1253  0.9  9.08  -9.08  9.08  -9.08  1  0  0  10  1  0.25  0.225  22.5  1  5.1745  0.1361  6.8993  0.9072  /",
                c64::new(0.7178748577187806, -0.7524996270133564),
                c64::new(0.18314148028916402, -0.3900153654829681),
                1.5556838495338958,
            ),
        ];
        for (rec, v, i, ifd) in cases {
            let ModelParams::Exciter(e) = parse_one(rec) else { panic!() };
            let (viol, dx, _) = widened_at_rest(&e, ifd, inputs_at(v, i, ifd));
            let names: Vec<_> = viol.iter().map(|v| v.quantity).collect();
            assert_eq!(names, ["VA", "VR"]);
            // Kept limits: VE runs down at (VRMAX·ETERM − VFE0)/TE.
            assert!(dx[VE] < -20.0, "dVE/dt {}", dx[VE]);
        }
    }
}
