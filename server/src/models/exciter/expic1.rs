//! EXPIC1: proportional/integral excitation system (PSS/E Model Library: EXPIC1; docs/models.md#expic1).

use faer::c64;

use crate::models::blocks::{
    lag, lead_lag, limit, pi_nonwindup_sum, rectified_voltage, saturation_excess, washout, BlockOut, QuadraticSaturation,
};
use crate::models::interface::{
    check_limit, check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits,
};
use crate::models::params::dyr_params;

use super::common::{div_or_zero, exciter_saturation, summed_signals};
use crate::models::params::{limits_ordered, CheckParams, ParamError};

dyr_params! {
    /// EXPIC1: proportional/integral excitation system (PSS/E Model Library: EXPIC1; docs/models.md#expic1).
    pub struct Expic1Params = "EXPIC1" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// PI regulator gain, pu.
            ka = "KA",
            /// PI regulator lead time constant, s.
            ta1 = "TA1",
            /// PI regulator output maximum, pu.
            vr1 = "VR1",
            /// PI regulator output minimum, pu.
            vr2 = "VR2",
            /// regulator lag time constant, s.
            ta2 = "TA2",
            /// regulator lead time constant, s.
            ta3 = "TA3",
            /// regulator second lag time constant, s.
            ta4 = "TA4",
            /// regulator output maximum, pu.
            vrmax = "VRMAX",
            /// regulator output minimum, pu.
            vrmin = "VRMIN",
            /// rate feedback gain, pu.
            kf = "KF",
            /// first rate feedback lag time constant, s.
            tf1 = "TF1",
            /// second rate feedback lag time constant, s.
            tf2 = "TF2",
            /// field voltage maximum, pu.
            efdmax = "EFDMAX",
            /// field voltage minimum, pu.
            efdmin = "EFDMIN",
            /// exciter field constant, pu.
            ke = "KE",
            /// exciter time constant, s (0: algebraic).
            te = "TE",
            /// first exciter saturation point: exciter output voltage, pu.
            e1 = "E1",
            /// saturation factor at E1, pu.
            se1 = "SE(E1)",
            /// second exciter saturation point: exciter output voltage, pu.
            e2 = "E2",
            /// saturation factor at E2, pu.
            se2 = "SE(E2)",
            /// potential source gain, pu.
            kp = "KP",
            /// current source gain, pu.
            ki = "KI",
            /// rectifier loading factor, pu.
            kc = "KC",
        }
    }
}

impl CheckParams for Expic1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        limits_ordered(m, ("EFDMIN", self.efdmin), ("EFDMAX", self.efdmax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`Expic1Params::STATES`] order.
const VM: usize = 0;
const XPI: usize = 1;
const XA2: usize = 2;
const XA4: usize = 3;
const XF1: usize = 4;
const XF2: usize = 5;
const EFD: usize = 6;

/// EXPIC1 dynamics (PSS/E Model Library: EXPIC1; docs/models.md#expic1).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF + VS − Vm − VF`, `VS = VOTHSG + VUEL + VOEL` (summing point; non-finite = 0);
/// * PI `VA = KA·(1 + sTA1)/s · Verr = KA·TA1·Verr + xPI`, `dxPI/dt = KA·Verr`, **non-windup**
///   output limits [VR2, VR1] (the reading adopted, docs/models.md#expic1: TA1 is the PI lead);
/// * filter `VR = (1+sTA3)/((1+sTA2)(1+sTA4)) · VA`: lag TA2 (state `xa2`) then lead-lag TA3/TA4
///   (state `xa4`), output **static** clamp [VRMIN, VRMAX];
/// * source `VE = |KP·VT + j·KI·IT|`, `VB = VE·FEX(KC·XADIFD/VE)` (KP = KI = 0: VB = 1);
/// * `E0 = clamp(VB·VR, EFDMIN, EFDMAX)` (static);
/// * TE > 0: `dEFD/dt = (E0 − (KE + SE(EFD))·EFD)/TE` (state `efd`); TE = 0: EFD = E0,
///   algebraic (the `efd` state is then unused and held at EFD0);
/// * rate feedback `VF = KF·s/((1+sTF1)(1+sTF2))` of **VR** (docs/models.md#expic1: source unknown, [K] takes VR;
///   KF = 0 in all ACTIVSg2000 records): washout TF1 (state `xf1`) then lag TF2 (state `xf2`).
///   With only one of TF1, TF2 non-zero the feedback is direct and forms an algebraic loop with the
///   proportional PI path; it is solved by bisection on VR (the loop map is non-increasing).
///
/// Init: TE = 0: E0 = EFD0; TE > 0: E0 = (KE + SE(EFD0))·EFD0. VR0 = E0/VB0, VA0 = xPI0 = xa2 =
/// xa4 = VR0, xf1 = VR0, xf2 = 0, VREF = Vm0 − VS0. Initial violations: "VA" against [VR2, VR1],
/// "VR" against [VRMIN, VRMAX], "E0" against [EFDMIN, EFDMAX] (each naming its parameters, so the
/// "widen" policy moves them), "VB" when VB0 ≤ 0 (no parameter: stays unresolved).
impl Expic1Params {
    /// Transducer, PI integrator, TA2 lag, TA3/TA4 lead-lag, feedback washout and lag, field voltage.
    pub const STATES: &'static [&'static str] = &["vm", "xpi", "xa2", "xa4", "xf1", "xf2", "efd"];

    fn saturation(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }

    fn vb(&self, inputs: &ExciterInputs) -> f64 {
        if self.kp == 0.0 && self.ki == 0.0 {
            return 1.0;
        }
        // |·| as the square root of the squared magnitude: no overflow is possible at these
        // magnitudes, and it is several times cheaper than hypot.
        let ve = (self.kp * inputs.v + c64::new(0.0, self.ki) * inputs.i).norm_sqr().sqrt();
        rectified_voltage(ve, self.kc, inputs.xadifd)
    }

    fn feedback(&self, x: &[f64], vr: f64) -> (BlockOut, BlockOut) {
        // Washout first (with TF1, or TF2 when TF1 = 0), then the remaining lag.
        let (tw, tl) = if self.tf1 != 0.0 { (self.tf1, self.tf2) } else { (self.tf2, 0.0) };
        let w = washout(x[XF1], vr, self.kf, tw);
        let l = lag(x[XF2], w.y, 1.0, tl);
        (w, l)
    }

    /// The chain for a given VR in the rate feedback: (VR, E0, PI, xa2, xa4, washout, lag).
    fn chain(&self, x: &[f64], inputs: &ExciterInputs, vr_fb: f64) -> [BlockOut; 6] {
        let vm = lag(x[VM], inputs.ecomp, 1.0, self.tr);
        let (w, l) = self.feedback(x, vr_fb);
        let verr = inputs.vref + summed_signals(inputs) - vm.y - l.y;
        let pi = pi_nonwindup_sum(x[XPI], verr, self.ka * self.ta1, self.ka, self.vr2, self.vr1);
        let va = pi.y;
        let a2 = lag(x[XA2], va, 1.0, self.ta2);
        let a4 = lead_lag(x[XA4], a2.y, self.ta3, self.ta4);
        let vr = limit(a4.y, self.vrmin, self.vrmax);
        [BlockOut { y: vr, dx: 0.0 }, BlockOut { y: va, dx: pi.dx }, a2, a4, w, l]
    }

    fn signals(&self, x: &[f64], inputs: &ExciterInputs) -> [BlockOut; 6] {
        let direct = self.kf != 0.0 && (self.tf1 == 0.0) != (self.tf2 == 0.0);
        if !direct {
            // VF does not depend on the present VR, so the chain up to VR is evaluated once;
            // the feedback blocks' derivatives do, and are evaluated again at that VR.
            let mut s = self.chain(x, inputs, 0.0);
            let (w, l) = self.feedback(x, s[0].y);
            (s[4], s[5]) = (w, l);
            return s;
        }
        let (mut a, mut b) = (self.vrmin.min(self.vrmax), self.vrmax.max(self.vrmin));
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            if self.chain(x, inputs, m)[0].y > m {
                a = m;
            } else {
                b = m;
            }
            if b - a <= 1e-14 * (1.0 + a.abs()) {
                break;
            }
        }
        self.chain(x, inputs, 0.5 * (a + b))
    }

    fn e0(&self, vr: f64, inputs: &ExciterInputs) -> f64 {
        limit(self.vb(inputs) * vr, self.efdmin, self.efdmax)
    }
}

impl DynamicModel for Expic1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE.with(XPI, self.vr2, self.vr1))
    }
}

impl ExciterModel for Expic1Params {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.saturation();
        let e0 = if self.te == 0.0 { efd0 } else { self.ke * efd0 + saturation_excess(&sat, efd0) };
        let vb0 = self.vb(inputs);
        if vb0 <= 0.0 {
            check_limit(violations, "VB", vb0, f64::MIN_POSITIVE, f64::INFINITY);
        }
        let vr0 = div_or_zero(e0, vb0);
        x[VM] = inputs.ecomp;
        x[XPI] = vr0;
        x[XA2] = vr0;
        x[XA4] = vr0;
        x[XF1] = vr0;
        x[XF2] = 0.0;
        x[EFD] = efd0;
        check_limit_fields(violations, "VA", vr0, (self.vr2, Some(LimitField::of("vr2"))), (self.vr1, Some(LimitField::of("vr1"))));
        check_limit_fields(violations, "VR", vr0, (self.vrmin, Some(LimitField::of("vrmin"))), (self.vrmax, Some(LimitField::of("vrmax"))));
        check_limit_fields(
            violations,
            "E0",
            e0,
            (self.efdmin, Some(LimitField::of("efdmin"))),
            (self.efdmax, Some(LimitField::of("efdmax"))),
        );
        inputs.ecomp - summed_signals(inputs)
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        if self.te != 0.0 {
            return x[EFD];
        }
        self.e0(self.signals(x, inputs)[0].y, inputs)
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        self.derivatives_from(&self.signals(x, inputs), x, inputs, dx);
    }

    /// The signals (the PI's bisection with the direct feedback) once for both.
    fn efd_and_derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) -> f64 {
        self.efd_lagged_and_derivatives(x, inputs, inputs, dx)
    }

    /// One evaluation of the signals where both input sets give the same ones: with TR > 0 the
    /// transducer's output is its state, so the terminal quantities enter only the source VB
    /// (EFD with TE = 0, the exciter's input with TE > 0) and the transducer's derivative.
    fn efd_lagged_and_derivatives(&self, x: &[f64], now: &ExciterInputs, lagged: &ExciterInputs, dx: &mut [f64]) -> f64 {
        if !(std::ptr::eq(now, lagged) || (self.tr != 0.0 && now.same_controls(lagged))) {
            self.derivatives(x, now, dx);
            return self.efd(x, lagged);
        }
        let s = self.signals(x, now);
        self.derivatives_from(&s, x, now, dx);
        if self.te != 0.0 {
            x[EFD]
        } else {
            self.e0(s[0].y, lagged)
        }
    }
}

impl Expic1Params {
    /// The derivatives given the signals at `x` and `inputs`.
    fn derivatives_from(&self, signals: &[BlockOut; 6], x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let [vr, pi, a2, a4, w, l] = *signals;
        dx[VM] = lag(x[VM], inputs.ecomp, 1.0, self.tr).dx;
        dx[XPI] = pi.dx;
        dx[XA2] = a2.dx;
        dx[XA4] = a4.dx;
        dx[XF1] = w.dx;
        dx[XF2] = l.dx;
        dx[EFD] = if self.te == 0.0 {
            0.0
        } else {
            let efd = x[EFD];
            let sat = self.saturation();
            (self.e0(vr.y, inputs) - self.ke * efd - saturation_excess(&sat, efd)) / self.te
        };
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
        r#"  1051 'EXPIC1' 1  0  3  1  1  -0.87  0  0  0  1  -0.87  0  1  0  7.4304  0  0  0  1  0  1.2  0  6.4388  0  0.08  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Expic1(p)) = parse_one(RECORD) else {
            panic!("not a EXPIC1 record");
        };
        assert_eq!(p.ka, 3.0);
        assert_eq!(p.vr2, -0.87);
        assert_eq!(p.vrmin, -0.87);
        assert_eq!(p.efdmax, 7.4304);
        assert_eq!(p.e2, 1.2);
        assert_eq!(p.kp, 6.4388);
        assert_eq!(p.kc, 0.08);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Expic1Params::ICON_COUNT, Expic1Params::CON_COUNT), (0, 24));
        for n in [Expic1Params::VALUE_COUNT - 1, Expic1Params::VALUE_COUNT + 1] {
            let e = Expic1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::{DynamicModel, ExciterModel};

    fn record() -> Expic1Params {
        let ModelParams::Exciter(ExciterParams::Expic1(p)) = parse_one(RECORD) else {
            panic!("not a EXPIC1 record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (x, _, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty(), "{viol:?}");
        assert!(x[XPI] > 0.2 && x[XPI] < 0.4, "VR0 = EFD0/VB0 = {}", x[XPI]);
        // Filter, feedback (with the direct-feedthrough loop), DC exciter.
        let mut q = p.clone();
        q.ta2 = 0.05;
        q.ta3 = 0.5;
        q.ta4 = 1.0;
        q.kf = 0.05;
        init_at_rest(&q, 2.0, inputs(2.0));
        q.tf2 = 0.3;
        q.te = 0.5;
        q.ke = 1.0;
        q.ki = 0.2;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn shares_its_evaluations_to_the_bit() {
        use super::super::common::test_util::{assert_shared_evaluations_match, moved_point};
        // The ACTIVSg2000 record (TR = 0, TE = 0: two evaluations), with a transducer lag (one),
        // and with the DC exciter (TE > 0: EFD is a state).
        let p = record();
        let variants = [p.clone(), Expic1Params { tr: 0.02, ..p.clone() }, Expic1Params { tr: 0.02, te: 0.5, ke: 1.0, ..p.clone() }];
        for p in &variants {
            let (x, lagged, _) = init_at_rest(p, 2.0, inputs(2.0));
            let (x, now, lagged) = moved_point(&x, &lagged);
            assert_shared_evaluations_match(p, &x, &now, &lagged);
        }
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        let vb = 2.0 / x[XPI];
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XPI] - p.ka * 0.01).abs() < 1e-12, "dxPI/dt {}", dx[XPI]);
        // The PI's proportional part KA·TA1 acts at once on EFD (TE = 0, no filter).
        let efd = p.efd(&x, &inp);
        assert!((efd - (2.0 + vb * p.ka * p.ta1 * 0.01)).abs() < 1e-12, "EFD {efd}");
    }

    #[test]
    fn limits() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        x[XPI] = 50.0;
        p.enforce_limits(&mut x);
        assert_eq!(x[XPI], p.vr1);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0, "PI frozen at VR1");
        inp.vref -= 1.1;
        assert!(derivs(&p, &x, &inp)[1] < 0.0);
        // E0 clamped at EFDMIN.
        inp.vref -= 10.0;
        assert_eq!(p.efd(&x, &inp), p.efdmin);
    }
}
