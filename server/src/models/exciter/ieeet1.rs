//! IEEET1: IEEE 1968 type 1 excitation system, DC exciter (PSS/E Model Library: IEEET1; docs/models.md#ieeet1).
//! Voltages are pu of the generator's rated terminal voltage / EFD base.

use crate::models::blocks::{lag_nonwindup_tc, lag_tc, saturation_excess, washout_tc, QuadraticSaturation, TimeConstant};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::{dc_effective_ke, dc_limit_fields, dc_regulator_limits, div_or_zero, exciter_saturation, summed_signals, summing};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// IEEET1: IEEE 1968 type 1 excitation system, DC exciter (PSS/E Model Library: IEEET1; docs/models.md#ieeet1).
    /// Voltages are pu of the generator's rated terminal voltage / EFD base.
    pub struct Ieeet1Params = "IEEET1" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// regulator gain, pu.
            ka = "KA",
            /// regulator time constant, s.
            ta = "TA",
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
            tf = "TF",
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

impl CheckParams for Ieeet1Params {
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

/// Indices of the states in the model's slice, in [`Ieeet1Params::STATES`] order.
const VM: usize = 0;
const VR: usize = 1;
const EFD: usize = 2;
const VF: usize = 3;
const KE: usize = 4;

/// IEEET1 dynamics (PSS/E Model Library: IEEET1; docs/models.md#ieeet1).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP` (TR = 0: Vm = ECOMP);
/// * error `Verr = VREF + VS − Vm − VF` with `VS = VOTHSG + VUEL + VOEL` (PSS/E sums the limiter
///   signals at the input of IEEET1; non-finite VUEL/VOEL count as 0, i.e. no limiter);
/// * regulator `VR = KA/(1+sTA) · Verr`, **non-windup** limits [VRMIN, VRMAX]
///   (TA = 0: VR = clamp(KA·Verr));
/// * DC exciter `dEFD/dt = (VR − (KE + SE(EFD))·EFD)/TE`, no limit on EFD; `SE(EFD)·EFD =
///   B(EFD − A)²` through (E1, SE(E1)), (E2, SE(E2));
/// * rate feedback `VF = KF·s/(1+sTF) · EFD` (washout state `vf`; TF = 0 switches it off).
///
/// Decisions:
/// * KE = 0 (PSS/E Model Library special value; docs/models.md#exciters): the PSS/E rule is implemented. With KE = 0 in the data
///   the model runs with `KE = VRMAX/(10·EFD0) − SE(EFD0)` (VR0 = VRMAX/10). Because that value
///   depends on EFD0 and the model holds only its parameters, the KE in use is kept as a constant
///   fifth state `ke` (derivative always 0) set by `init`. With KE ≠ 0 the state holds the data KE.
/// * VRMAX = 0: VRMAX = SE(E2)·E2 (KE ≤ 0) or (SE(E2) + KE)·E2, VRMIN = −VRMAX (docs/models.md#exciters; the
///   product with E2 is used where [O] prints "SE(E2) + KE").
/// * TE must be > 0 (data sheet); TE = 0 freezes EFD instead of dividing by zero.
/// * SWITCH is not used.
/// * Initial violation reported: "VR" against [VRMIN, VRMAX], naming VRMIN/VRMAX (with the
///   VRMAX = 0 rule the limits come from the saturation data and name no parameter).
impl Ieeet1Params {
    /// Descriptive state names: transducer, regulator output, field voltage, rate-feedback
    /// washout, and the (constant) exciter constant KE in use.
    pub const STATES: &'static [&'static str] = &["vm", "vr", "efd", "vf", "ke"];

    fn saturation(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }

    /// (VRMIN, VRMAX) after the VRMAX = 0 rule.
    pub fn regulator_limits(&self) -> (f64, f64) {
        dc_regulator_limits(self.vrmax, self.vrmin, self.ke, self.e2, self.se2)
    }
}

impl DynamicModel for Ieeet1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        let (lo, hi) = self.regulator_limits();
        Some(StateLimits::NONE.with_if(self.ta != 0.0, VR, lo, hi))
    }
}

impl ExciterModel for Ieeet1Params {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.saturation();
        let (lo, hi) = self.regulator_limits();
        let ke = dc_effective_ke(self.ke, hi, efd0, &sat);
        let vm0 = inputs.ecomp;
        let vr0 = ke * efd0 + saturation_excess(&sat, efd0);
        x[VM] = vm0;
        x[VR] = vr0;
        x[EFD] = efd0;
        x[VF] = efd0;
        x[KE] = ke;
        let (lo_from, hi_from) = dc_limit_fields(self.vrmax, 1.0);
        check_limit_fields(violations, "VR", vr0, (lo, lo_from), (hi, hi_from));
        let vs = summed_signals(inputs);
        vm0 - vs + div_or_zero(vr0, self.ka)
    }

    fn efd(&self, x: &[f64], _inputs: &ExciterInputs) -> f64 {
        x[EFD]
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        self.derivatives_with(&self.consts(), x, inputs, dx);
    }
}

/// What IEEET1's equations derive from its parameters (a square root and several divisions),
/// computed once per unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ieeet1Consts {
    sat: Option<QuadraticSaturation>,
    /// (VRMIN, VRMAX) after the VRMAX = 0 rule.
    limits: (f64, f64),
    /// TR, TA, TF with their reciprocals, and 1/TE (0 when TE = 0: EFD frozen).
    tr: TimeConstant,
    ta: TimeConstant,
    tf: TimeConstant,
    inv_te: f64,
}

impl Ieeet1Params {
    pub fn consts(&self) -> Ieeet1Consts {
        let tc = TimeConstant::new;
        Ieeet1Consts {
            sat: self.saturation(),
            limits: self.regulator_limits(),
            tr: tc(self.tr),
            ta: tc(self.ta),
            tf: tc(self.tf),
            inv_te: tc(self.te).inv,
        }
    }

    /// [`ExciterModel::efd_and_derivatives`] with the constants computed once.
    #[inline]
    pub fn efd_and_derivatives_with(&self, c: &Ieeet1Consts, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) -> f64 {
        self.derivatives_with(c, x, inputs, dx);
        x[EFD]
    }

    pub(crate) fn derivatives_with(&self, c: &Ieeet1Consts, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let sat = c.sat;
        let (lo, hi) = c.limits;
        let efd = x[EFD];
        let ke = x[KE];
        let vm = lag_tc(x[VM], inputs.ecomp, 1.0, c.tr);
        let vf = washout_tc(x[VF], efd, self.kf, c.tf);
        let vs = inputs.vothsg + summing(inputs.voel) + summing(inputs.vuel);
        let verr = inputs.vref + vs - vm.y - vf.y;
        let vr = lag_nonwindup_tc(x[VR], verr, self.ka, c.ta, lo, hi);
        let defd = (vr.y - ke * efd - saturation_excess(&sat, efd)) * c.inv_te;
        dx[VM] = vm.dx;
        dx[VR] = vr.dx;
        dx[EFD] = defd;
        dx[VF] = vf.dx;
        dx[KE] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  4045 'IEEET1' 1  0  25  0.2  1  -1  0  0.646  0.103  1  0  2.9479  0.0822  3.9306  0.3766  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Ieeet1(p)) = parse_one(RECORD) else {
            panic!("not a IEEET1 record");
        };
        assert_eq!(p.ka, 25.0);
        assert_eq!(p.vrmin, -1.0);
        assert_eq!(p.ke, 0.0);
        assert_eq!(p.te, 0.646);
        assert_eq!(p.switch, 0.0);
        assert_eq!(p.se2, 0.3766);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Ieeet1Params::ICON_COUNT, Ieeet1Params::CON_COUNT), (0, 14));
        for n in [Ieeet1Params::VALUE_COUNT - 1, Ieeet1Params::VALUE_COUNT + 1] {
            let e = Ieeet1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::{DynamicModel, ExciterModel};

    fn record() -> Ieeet1Params {
        let ModelParams::Exciter(ExciterParams::Ieeet1(p)) = parse_one(RECORD) else {
            panic!("not a IEEET1 record");
        };
        p
    }

    #[test]
    fn initialises_at_rest_with_the_ke_rule() {
        let p = record();
        let efd0 = 2.0;
        let (x, _inp, viol) = init_at_rest(&p, efd0, inputs(efd0));
        // KE = 0 in the data: VR0 = VRMAX/10 (PSS/E Model Library special value; docs/models.md#exciters).
        assert!((x[VR] - 0.1 * p.vrmax).abs() < 1e-12, "VR0 {}", x[VR]);
        assert!(x[KE] > 0.0 && x[KE] < 0.1, "KE in use {}", x[KE]);
        assert!(viol.is_empty(), "{viol:?}");
    }

    #[test]
    fn literal_ke_is_used_when_given() {
        let mut p = record();
        p.ke = 0.3;
        let efd0 = 2.0;
        let (x, _, _) = init_at_rest(&p, efd0, inputs(efd0));
        let sat = p.saturation().unwrap();
        assert!((x[VR] - (0.3 * efd0 + sat.excess(efd0))).abs() < 1e-12);
        assert_eq!(x[KE], 0.3);
    }

    #[test]
    fn vref_step_moves_the_regulator() {
        let p = record();
        let efd0 = 2.0;
        let (x, mut inp, _) = init_at_rest(&p, efd0, inputs(efd0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[VR] - p.ka * 0.01 / p.ta).abs() < 1e-12, "dVR/dt {}", dx[VR]);
        assert_eq!(dx[EFD], 0.0);
        assert_eq!(dx[VM], 0.0);
        assert_eq!(dx[VF], 0.0);
    }

    #[test]
    fn regulator_is_non_windup() {
        let p = record();
        let efd0 = 2.0;
        let (mut x, mut inp, _) = init_at_rest(&p, efd0, inputs(efd0));
        x[VR] = 50.0;
        p.enforce_limits(&mut x);
        assert_eq!(x[VR], p.vrmax);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0, "pushed outward at VRMAX");
        inp.vref -= 2.0;
        assert!(derivs(&p, &x, &inp)[1] < 0.0, "leaves VRMAX when the error turns back");
        // The exciter sees the clamped VR.
        let dx = derivs(&p, &x, &inp);
        let sat = p.saturation().unwrap();
        assert!((dx[EFD] - (p.vrmax - x[KE] * efd0 - sat.excess(efd0)) / p.te).abs() < 1e-12);
    }

    #[test]
    fn initial_violation_is_reported_not_moved() {
        let mut p = record();
        p.ke = 1.0;
        let efd0 = 2.0;
        let mut x = vec![0.0; p.n_states()];
        let mut viol = Vec::new();
        p.init(efd0, &inputs(efd0), &mut x, &mut viol);
        assert_eq!(viol.len(), 1);
        assert_eq!(viol[0].quantity, "VR");
        assert!(x[VR] > p.vrmax);
    }

    #[test]
    fn vrmax_zero_rule() {
        let mut p = record();
        p.vrmax = 0.0;
        let (lo, hi) = p.regulator_limits();
        assert!((hi - p.se2 * p.e2).abs() < 1e-12 && lo == -hi);
    }
}
