//! EXST1: IEEE 1981 type ST1 static excitation system (IEEE 1981 committee report, type ST1; docs/models.md#exst1;
//! layout from the PSS/E data sheet and the EXST1 validation case: 12 CONs).

use crate::models::blocks::{lag, lead_lag, washout, BlockOut};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation};
use crate::models::params::dyr_params;

use super::common::{div_or_zero, summed_signals};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// EXST1: IEEE 1981 type ST1 static excitation system (IEEE 1981 committee report, type ST1; docs/models.md#exst1;
    /// layout from the PSS/E data sheet and the EXST1 validation case: 12 CONs).
    pub struct Exst1Params = "EXST1" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// voltage error maximum, pu.
            vimax = "VIMAX",
            /// voltage error minimum, pu.
            vimin = "VIMIN",
            /// lead time constant, s.
            tc = "TC",
            /// lag time constant, s.
            tb = "TB",
            /// regulator gain, pu.
            ka = "KA",
            /// regulator time constant, s.
            ta = "TA",
            /// regulator output maximum, pu (multiplied by ETERM).
            vrmax = "VRMAX",
            /// regulator output minimum, pu (multiplied by ETERM).
            vrmin = "VRMIN",
            /// rectifier loading factor, pu.
            kc = "KC",
            /// rate feedback gain, pu.
            kf = "KF",
            /// rate feedback time constant, s (> 0).
            tf = "TF",
        }
    }
}

impl CheckParams for Exst1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        if self.kf != 0.0 {
            positive(m, "TF", self.tf, "the rate feedback divides by it when the gain is not 0")?;
        }
        limits_ordered(m, ("VIMIN", self.vimin), ("VIMAX", self.vimax))?;
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`Exst1Params::STATES`] order.
const VM: usize = 0;
const XLL: usize = 1;
const VR: usize = 2;
const VF: usize = 3;

/// EXST1 dynamics (PSS/E IEEE type ST1; docs/models.md#exst1; structure from the PSS/E block
/// diagram as implemented by OpenIPSL and ANDES, learnt from, not copied).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP` (state `vm`);
/// * `Verr = VREF − Vm + VS − VF`, `VS = VOTHSG + VUEL + VOEL` (summing point; non-finite = 0);
/// * input limiter `VI = clamp(Verr, VIMIN, VIMAX)` (static);
/// * lead-lag `(1+sTC)/(1+sTB)` (state `xll`);
/// * regulator `VR = KA/(1+sTA)` (state `vr`), **windup**: the state itself is not limited;
/// * output limiter (static) `EFD = clamp(VR, ETERM·VRMIN, ETERM·VRMAX − KC·XADIFD)`; should the
///   upper limit fall below the lower one, the upper (field current) limit wins;
/// * rate feedback `VF = KF·s/(1+sTF) · EFD` (state `vf`), from the limited EFD.
///
/// Decisions:
/// * Windup regulator with a static output clamp, as OpenIPSL (validated against PSS/E) and ANDES
///   do; so this model has no `enforce_limits`. Both take the rate feedback from the unclamped
///   regulator output; the feedback here is taken from EFD as the PSS/E diagram draws it (the two
///   differ only while the output limit is active; KF = 0 in the validation case).
/// * TA = 0 with KF ≠ 0 is an algebraic loop through the rate feedback; it is solved by
///   bisection (the loop map is non-increasing in EFD, so the fixed point is unique).
/// * Init: VR0 = EFD0, xll0 = EFD0/KA, vf0 = EFD0, VREF = Vm0 − VS0 + EFD0/KA. Initial violations:
///   "VI" (the error EFD0/KA) against [VIMIN, VIMAX] and "EFD" against the output limits.
impl Exst1Params {
    /// Transducer, lead-lag, regulator output, rate-feedback washout.
    pub const STATES: &'static [&'static str] = &["vm", "xll", "vr", "vf"];

    /// Output limits (low, high) at the present terminal voltage and field current.
    pub fn output_limits(&self, inputs: &ExciterInputs) -> (f64, f64) {
        (inputs.eterm * self.vrmin, inputs.eterm * self.vrmax - self.kc * inputs.xadifd)
    }

    fn clamp_output(&self, vr: f64, inputs: &ExciterInputs) -> f64 {
        let (lo, hi) = self.output_limits(inputs);
        vr.max(lo).min(hi)
    }

    /// The chain for a given EFD in the rate feedback: (EFD out, lead-lag, regulator, washout).
    fn chain(&self, x: &[f64], inputs: &ExciterInputs, efd_fb: f64) -> (f64, BlockOut, BlockOut, BlockOut) {
        let vm = lag(x[VM], inputs.ecomp, 1.0, self.tr);
        let vf = washout(x[VF], efd_fb, self.kf, self.tf);
        let vs = summed_signals(inputs);
        let verr = inputs.vref - vm.y + vs - vf.y;
        let vi = verr.clamp(self.vimin.min(self.vimax), self.vimax.max(self.vimin));
        let ll = lead_lag(x[XLL], vi, self.tc, self.tb);
        let vr = lag(x[VR], ll.y, self.ka, self.ta);
        (self.clamp_output(vr.y, inputs), ll, vr, vf)
    }

    /// EFD and the blocks at the solution of the rate-feedback loop.
    fn signals(&self, x: &[f64], inputs: &ExciterInputs) -> (f64, BlockOut, BlockOut, BlockOut) {
        if self.ta != 0.0 || self.kf == 0.0 || self.tf == 0.0 {
            // No loop: EFD follows from the regulator state (or the rate feedback is off).
            let efd = self.clamp_output(x[VR], inputs);
            let efd = if self.ta != 0.0 { efd } else { self.chain(x, inputs, efd).0 };
            return self.chain(x, inputs, efd);
        }
        // TA = 0: EFD = h(EFD), h non-increasing; bisect h(e) − e on the output range.
        let (lo, hi) = self.output_limits(inputs);
        let (mut a, mut b) = (lo.min(hi), hi);
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            if self.chain(x, inputs, m).0 > m {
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
}

impl DynamicModel for Exst1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
}

impl ExciterModel for Exst1Params {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let vll0 = div_or_zero(efd0, self.ka);
        x[VM] = inputs.ecomp;
        x[XLL] = vll0;
        x[VR] = efd0;
        x[VF] = efd0;
        check_limit_fields(
            violations,
            "VI",
            vll0,
            (self.vimin, Some(LimitField::of("vimin"))),
            (self.vimax, Some(LimitField::of("vimax"))),
        );
        let (lo, hi) = self.output_limits(inputs);
        check_limit_fields(
            violations,
            "EFD",
            efd0,
            (lo, Some(LimitField::scaled("vrmin", inputs.eterm, 0.0))),
            (hi, Some(LimitField::scaled("vrmax", inputs.eterm, -self.kc * inputs.xadifd))),
        );
        let vs = summed_signals(inputs);
        inputs.ecomp - vs + vll0
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        self.signals(x, inputs).0
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let (_, ll, vr, vf) = self.signals(x, inputs);
        dx[VM] = lag(x[VM], inputs.ecomp, 1.0, self.tr).dx;
        dx[XLL] = ll.dx;
        dx[VR] = vr.dx;
        dx[VF] = vf.dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/validation/psse/EXST1/TVC_System.dyr.
    const RECORD: &str = r#"2 'EXST1'   1   0.01  5.0   -5.0   10    20    200.0   0.1   6.0   0.0   0.0   0.0   0.1 /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Exst1(p)) = parse_one(RECORD) else {
            panic!("not a EXST1 record");
        };
        assert_eq!(p.tr, 0.01);
        assert_eq!(p.vimin, -5.0);
        assert_eq!(p.tc, 10.0);
        assert_eq!(p.tb, 20.0);
        assert_eq!(p.ka, 200.0);
        assert_eq!(p.vrmax, 6.0);
        assert_eq!(p.tf, 0.1);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Exst1Params::ICON_COUNT, Exst1Params::CON_COUNT), (0, 12));
        for n in [Exst1Params::VALUE_COUNT - 1, Exst1Params::VALUE_COUNT + 1] {
            let e = Exst1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::ExciterModel;

    fn record() -> Exst1Params {
        let ModelParams::Exciter(ExciterParams::Exst1(p)) = parse_one(RECORD) else {
            panic!("not a EXST1 record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (_, _, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty(), "{viol:?}");
        // With rectifier loading and rate feedback, and with the TA = 0 loop.
        let mut q = p.clone();
        q.kc = 0.1;
        q.kf = 0.05;
        q.tf = 1.0;
        init_at_rest(&q, 2.0, inputs(2.0));
        q.ta = 0.0;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XLL] - 0.01 / p.tb).abs() < 1e-12);
        // The lead (TC/TB) passes at once to the regulator input.
        assert!((dx[VR] - p.ka * (p.tc / p.tb) * 0.01 / p.ta).abs() < 1e-9, "dVR/dt {}", dx[VR]);
        // TA = 0 with rate feedback: EFD rises at once, but by less than without feedback.
        let mut q = p.clone();
        q.ta = 0.0;
        q.kf = 0.05;
        q.tf = 1.0;
        let (x, mut inp, _) = init_at_rest(&q, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let open = 2.0 + q.ka * (q.tc / q.tb) * 0.01;
        let efd = q.efd(&x, &inp);
        assert!(efd > 2.0 && efd < open, "EFD {efd}");
        // The solution is a fixed point of the loop.
        let k = q.kf / q.tf;
        let closed = 2.0 + q.ka * (q.tc / q.tb) * 0.01 / (1.0 + q.ka * (q.tc / q.tb) * k);
        assert!((efd - closed).abs() < 1e-9, "{efd} vs {closed}");
    }

    #[test]
    fn limits_are_static() {
        let mut p = record();
        p.kc = 0.2;
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        // Regulator far above the ceiling: EFD at ETERM·VRMAX − KC·IFD, the state is not clamped
        // (windup) and keeps following its input.
        x[VR] = 1000.0;
        let hi = inp.eterm * p.vrmax - p.kc * inp.xadifd;
        assert!((p.efd(&x, &inp) - hi).abs() < 1e-12);
        inp.vref += 1.0;
        let dx = derivs(&p, &x, &inp);
        assert!(dx[VR] < 0.0, "windup state moves back toward its input");
        // Below the floor: EFD = ETERM·VRMIN.
        x[VR] = -100.0;
        assert_eq!(p.efd(&x, &inp), inp.eterm * p.vrmin);
        // The input limiter caps the error at VIMAX.
        inp.vref += 100.0;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XLL] - (p.vimax - x[XLL]) / p.tb).abs() < 1e-9);
    }
}
