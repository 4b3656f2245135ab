//! SEXS: simplified excitation system (PSS/E Model Library: SEXS; docs/models.md#sexs).

use crate::models::blocks::{lag_nonwindup, lead_lag};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation};
use crate::models::params::dyr_params;

use super::common::{div_or_zero, summed_signals};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// SEXS: simplified excitation system (PSS/E Model Library: SEXS; docs/models.md#sexs).
    pub struct SexsParams = "SEXS" {
        icons {}
        cons {
            /// lead/lag time constant ratio.
            ta_tb = "TA/TB",
            /// lag time constant, s (> 0).
            tb = "TB",
            /// gain, pu.
            k = "K",
            /// exciter time constant, s (0 allowed).
            te = "TE",
            /// field voltage minimum, pu of the EFD base.
            emin = "EMIN",
            /// field voltage maximum, pu of the EFD base.
            emax = "EMAX",
        }
    }
}

impl CheckParams for SexsParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "TB", self.tb, "the lag divides by TB")?;
        limits_ordered(m, ("EMIN", self.emin), ("EMAX", self.emax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`SexsParams::STATES`] order.
const XLL: usize = 0;
const EFD: usize = 1;

/// SEXS dynamics (PSS/E Model Library: SEXS; docs/models.md#sexs).
///
/// Block diagram, in words: no transducer; `Verr = VREF − ECOMP + VS` with
/// `VS = VOTHSG + VUEL + VOEL` (summing point; non-finite VUEL/VOEL count as 0); lead-lag
/// `(1 + sTA)/(1 + sTB)` with `TA = (TA/TB)·TB` (state `xll`); then `EFD = K/(1 + sTE)` with
/// **non-windup** limits [EMIN, EMAX] (state `efd`). TE = 0: `EFD = clamp(K·VLL, EMIN, EMAX)`,
/// computed algebraically from the lead-lag state and the present inputs (the `efd` state is then
/// unused and held at EFD0).
///
/// Initial violation reported: "EFD" against [EMIN, EMAX].
impl SexsParams {
    /// Lead-lag state and field voltage.
    pub const STATES: &'static [&'static str] = &["xll", "efd"];

    fn ta(&self) -> f64 {
        self.ta_tb * self.tb
    }

    fn verr(&self, inputs: &ExciterInputs) -> f64 {
        inputs.vref - inputs.ecomp + summed_signals(inputs)
    }
}

impl DynamicModel for SexsParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        if self.te != 0.0 {
            x[EFD] = x[EFD].clamp(self.emin.min(self.emax), self.emax.max(self.emin));
        }
    }
}

impl ExciterModel for SexsParams {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let vll0 = div_or_zero(efd0, self.k);
        x[XLL] = vll0;
        x[EFD] = efd0;
        check_limit_fields(violations, "EFD", efd0, (self.emin, Some(LimitField::of("emin"))), (self.emax, Some(LimitField::of("emax"))));
        let vs = summed_signals(inputs);
        inputs.ecomp - vs + vll0
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        let ll = lead_lag(x[XLL], self.verr(inputs), self.ta(), self.tb);
        lag_nonwindup(x[EFD], ll.y, self.k, self.te, self.emin, self.emax).y
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let ll = lead_lag(x[XLL], self.verr(inputs), self.ta(), self.tb);
        let e = lag_nonwindup(x[EFD], ll.y, self.k, self.te, self.emin, self.emax);
        dx[XLL] = ll.dx;
        dx[EFD] = e.dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/validation/psse/SEXS/ThreeBus_SEXS.dyr.
    const RECORD: &str = r#"    102 'SEXS' 1    0.4    5.0      20.0     1.0     -50.0       50.0 /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Sexs(p)) = parse_one(RECORD) else {
            panic!("not a SEXS record");
        };
        assert_eq!(p.ta_tb, 0.4);
        assert_eq!(p.tb, 5.0);
        assert_eq!(p.k, 20.0);
        assert_eq!(p.te, 1.0);
        assert_eq!(p.emin, -50.0);
        assert_eq!(p.emax, 50.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((SexsParams::ICON_COUNT, SexsParams::CON_COUNT), (0, 6));
        for n in [SexsParams::VALUE_COUNT - 1, SexsParams::VALUE_COUNT + 1] {
            let e = SexsParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::DynamicModel;

    fn record() -> SexsParams {
        let ModelParams::Exciter(ExciterParams::Sexs(p)) = parse_one(RECORD) else {
            panic!("not a SEXS record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (x, inp, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty());
        assert!((inp.vref - (inp.ecomp + 2.0 / p.k)).abs() < 1e-12);
        assert_eq!(x[EFD], 2.0);
        // TE = 0: EFD is algebraic and still at rest.
        let mut q = p.clone();
        q.te = 0.0;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XLL] - 0.01 / p.tb).abs() < 1e-12);
        assert!((dx[EFD] - p.k * p.ta_tb * 0.01 / p.te).abs() < 1e-12, "dEFD/dt {}", dx[EFD]);
        // TE = 0: the lead part acts at once on EFD.
        let mut q = p.clone();
        q.te = 0.0;
        let (x, mut inp, _) = init_at_rest(&q, 2.0, inputs(2.0));
        inp.vref += 0.01;
        assert!((q.efd(&x, &inp) - (2.0 + q.k * q.ta_tb * 0.01)).abs() < 1e-12);
    }

    #[test]
    fn efd_is_non_windup() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        x[EFD] = 1e3;
        p.enforce_limits(&mut x);
        assert_eq!(x[EFD], p.emax);
        inp.vref += 10.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0);
        inp.vref -= 20.0;
        assert!(derivs(&p, &x, &inp)[1] < 0.0);
        // TE = 0: clamped gain.
        let mut q = p.clone();
        q.te = 0.0;
        inp.vref += 1e3;
        assert_eq!(q.efd(&x, &inp), q.emax);
    }
}
