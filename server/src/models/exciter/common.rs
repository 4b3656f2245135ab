//! Small pieces the exciter models share: how the limiter inputs enter, the DC-exciter
//! special values (PSS/E Model Library; docs/models.md#exciters) and the AC-exciter field current feedback. The
//! transfer-function blocks themselves live in [`crate::models::blocks`].

use crate::models::blocks::{lag, lag_nonwindup, lead_lag, saturation_excess, washout, QuadraticSaturation};
use crate::models::interface::{check_limit_fields, ExciterInputs, LimitField, LimitViolation, StateLimits};

/// A limiter signal at a summing point: non-finite ("no limiter") counts as 0.
pub(crate) fn summing(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// HV gate `max(u, VUEL)`; a non-finite VUEL means no under-excitation limiter.
/// The signals summed at the voltage-error junction of exciters whose limiter inputs are summing
/// inputs: stabilizer output plus VUEL plus VOEL (non-finite limiter signals count as 0).
pub(crate) fn summed_signals(inputs: &crate::models::interface::ExciterInputs) -> f64 {
    inputs.vothsg + summing(inputs.vuel) + summing(inputs.voel)
}

pub(crate) fn hv_gate(u: f64, vuel: f64) -> f64 {
    if vuel.is_finite() {
        u.max(vuel)
    } else {
        u
    }
}

/// LV gate `min(u, VOEL)`; a non-finite VOEL means no over-excitation limiter.
pub(crate) fn lv_gate(u: f64, voel: f64) -> f64 {
    if voel.is_finite() {
        u.min(voel)
    } else {
        u
    }
}

/// Exciter saturation through (E1, SE(E1)), (E2, SE(E2)) (docs/models.md#exciter-saturation).
pub(crate) fn exciter_saturation(e1: f64, se1: f64, e2: f64, se2: f64) -> Option<QuadraticSaturation> {
    QuadraticSaturation::from_points(e1, se1, e2, se2)
}

/// The regulator limits of the IEEE DC exciters (IEEET1, ESDC1A, ESDC2A) with PSS/E's
/// "VRMAX = 0" rule (PSS/E Model Library; docs/models.md#exciters): VRMAX = SE(E2)·E2 for KE ≤ 0, else (SE(E2) + KE)·E2,
/// and VRMIN = −VRMAX. The data-sheet text printed by [O] is "SE(E2) + KE"; the product with E2
/// is used here because only that is a voltage.
pub(crate) fn dc_regulator_limits(vrmax: f64, vrmin: f64, ke: f64, e2: f64, se2: f64) -> (f64, f64) {
    if vrmax != 0.0 {
        return (vrmin, vrmax);
    }
    let hi = if ke <= 0.0 { se2 * e2 } else { (se2 + ke) * e2 };
    (-hi, hi)
}

/// The parameters the DC exciters' regulator limits come from, for the initial-limit policy:
/// VRMIN/VRMAX (times `scale`, ETERM0 for DC2A). With VRMAX = 0 the limits are computed from the
/// saturation data (the VRMAX = 0 rule) and are tied to no single parameter: None.
pub(crate) fn dc_limit_fields(vrmax: f64, scale: f64) -> (Option<LimitField>, Option<LimitField>) {
    if vrmax == 0.0 {
        return (None, None);
    }
    (Some(LimitField::scaled("vrmin", scale, 0.0)), Some(LimitField::scaled("vrmax", scale, 0.0)))
}

/// The KE the DC exciters run with: the data value, or with KE = 0 the value that makes the
/// initial regulator output VR0 = VRMAX/10 (PSS/E Model Library special value; docs/models.md#exciters):
/// `KE = VRMAX/(10·EFD0) − SE(EFD0)`.
pub(crate) fn dc_effective_ke(ke: f64, vrmax: f64, efd0: f64, sat: &Option<QuadraticSaturation>) -> f64 {
    if ke != 0.0 || efd0 == 0.0 {
        return ke;
    }
    vrmax / (10.0 * efd0) - saturation_excess(sat, efd0) / efd0
}

/// AC exciter field current `VFE = VE·(KE + SE(VE)) + KD·XADIFD`.
pub(crate) fn ac_vfe(ve: f64, ke: f64, kd: f64, xadifd: f64, sat: &Option<QuadraticSaturation>) -> f64 {
    ke * ve + saturation_excess(sat, ve) + kd * xadifd
}

/// `a / b`, or 0 when `b` is 0 (degenerate data: a zero gain in front of a state).
pub(crate) fn div_or_zero(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        0.0
    } else {
        a / b
    }
}

/// The IEEE 421.5 DC1A/DC2A structure shared by ESDC1A and ESDC2A (IEEE 421.5-1992; docs/models.md#esdc1a, docs/models.md#esdc2a).
/// States: `[vm, xll, vr, efd, vf, ke]`; `ke` is the constant KE in use (the KE = 0 rule).
pub(crate) struct DcCore {
    pub tr: f64,
    pub ka: f64,
    pub ta: f64,
    pub tb: f64,
    pub tc: f64,
    pub vrmax: f64,
    pub vrmin: f64,
    pub ke: f64,
    pub te: f64,
    pub kf: f64,
    pub tf: f64,
    pub e1: f64,
    pub se1: f64,
    pub e2: f64,
    pub se2: f64,
    /// Regulator limits multiplied by ETERM (DC2A).
    pub scale_by_eterm: bool,
}

/// Indices of the states in the model's slice, in [`DcCore::STATES`] order.
const VM: usize = 0;
const XLL: usize = 1;
const VR: usize = 2;
pub(crate) const EFD: usize = 3;
const VF: usize = 4;
const KE: usize = 5;

impl DcCore {
    pub const STATES: &'static [&'static str] = &["vm", "xll", "vr", "efd", "vf", "ke"];

    fn sat(&self) -> Option<QuadraticSaturation> {
        exciter_saturation(self.e1, self.se1, self.e2, self.se2)
    }

    /// (low, high) regulator limits before the ETERM scaling.
    pub fn base_limits(&self) -> (f64, f64) {
        dc_regulator_limits(self.vrmax, self.vrmin, self.ke, self.e2, self.se2)
    }

    fn limits(&self, eterm: f64) -> (f64, f64) {
        let (lo, hi) = self.base_limits();
        if self.scale_by_eterm {
            (lo * eterm, hi * eterm)
        } else {
            (lo, hi)
        }
    }

    fn vs(inputs: &ExciterInputs) -> f64 {
        inputs.vothsg + summing(inputs.voel)
    }

    pub fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let sat = self.sat();
        // The KE = 0 rule uses the data VRMAX (after the VRMAX = 0 rule), not the ETERM-scaled one.
        let ke = dc_effective_ke(self.ke, self.base_limits().1, efd0, &sat);
        let vr0 = ke * efd0 + saturation_excess(&sat, efd0);
        let vll0 = div_or_zero(vr0, self.ka);
        x[VM] = inputs.ecomp;
        x[XLL] = vll0;
        x[VR] = vr0;
        x[EFD] = efd0;
        x[VF] = efd0;
        x[KE] = ke;
        let (lo, hi) = self.limits(inputs.eterm);
        let scale = if self.scale_by_eterm { inputs.eterm } else { 1.0 };
        let (lo_from, hi_from) = dc_limit_fields(self.vrmax, scale);
        check_limit_fields(violations, "VR", vr0, (lo, lo_from), (hi, hi_from));
        inputs.ecomp - Self::vs(inputs) + vll0
    }

    pub fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let sat = self.sat();
        let (lo, hi) = self.limits(inputs.eterm);
        let efd = x[EFD];
        let vm = lag(x[VM], inputs.ecomp, 1.0, self.tr);
        let vf = washout(x[VF], efd, self.kf, self.tf);
        let verr = inputs.vref + Self::vs(inputs) - vm.y - vf.y;
        let ll = lead_lag(x[XLL], verr, self.tc, self.tb);
        let vr = lag_nonwindup(x[VR], hv_gate(ll.y, inputs.vuel), self.ka, self.ta, lo, hi);
        dx[VM] = vm.dx;
        dx[XLL] = ll.dx;
        dx[VR] = vr.dx;
        dx[EFD] = if self.te == 0.0 { 0.0 } else { (vr.y - x[KE] * efd - saturation_excess(&sat, efd)) / self.te };
        dx[VF] = vf.dx;
        dx[KE] = 0.0;
    }

    /// VR's fixed limits (DC1A only: DC2A limits move with ETERM, which `enforce_limits` does
    /// not see; there the block output is clamped and the state frozen).
    pub fn state_limits(&self) -> StateLimits {
        let (lo, hi) = self.base_limits();
        StateLimits::NONE.with_if(self.ta != 0.0 && !self.scale_by_eterm, VR, lo, hi)
    }
}

#[cfg(test)]
pub(crate) mod test_util {
    use crate::models::interface::{ExciterInputs, ExciterModel, LimitViolation};
    use crate::models::{ExciterParams, ModelParams};
    use faer::c64;

    /// A realistic operating point: v = 1.02∠0.3 rad, i = 0.8∠0.1 rad (pu on MBASE).
    pub fn inputs(xadifd: f64) -> ExciterInputs {
        let v = c64::from_polar(1.02, 0.3);
        let i = c64::from_polar(0.8, 0.1);
        ExciterInputs {
            ecomp: v.norm(),
            eterm: v.norm(),
            v,
            i,
            xadifd,
            vothsg: 0.0,
            vuel: f64::NEG_INFINITY,
            voel: f64::INFINITY,
            vref: f64::NAN,
        }
    }

    /// Initialises `m` at `efd0` and checks that it is at rest and gives back `efd0`. Returns the
    /// states, the inputs with VREF set, and the initial limit violations.
    pub fn init_at_rest(m: &dyn ExciterModel, efd0: f64, inp: ExciterInputs) -> (Vec<f64>, ExciterInputs, Vec<LimitViolation>) {
        let mut x = vec![f64::NAN; m.n_states()];
        let mut viol = Vec::new();
        let mut inp = inp;
        inp.vref = m.init(efd0, &inp, &mut x, &mut viol);
        assert!(inp.vref.is_finite(), "{}: VREF {}", m.model_name(), inp.vref);
        assert!(x.iter().all(|v| v.is_finite()), "{}: states {x:?}", m.model_name());
        let mut dx = vec![f64::NAN; m.n_states()];
        m.derivatives(&x, &inp, &mut dx);
        for (k, d) in dx.iter().enumerate() {
            assert!(d.abs() < 1e-10, "{}: d{}/dt = {d}", m.model_name(), m.state_names()[k]);
        }
        let efd = m.efd(&x, &inp);
        assert!((efd - efd0).abs() < 1e-10, "{}: EFD {efd} vs {efd0}", m.model_name());
        // enforce_limits does not move an equilibrium inside its limits.
        let mut y = x.clone();
        m.enforce_limits(&mut y);
        assert_eq!(x, y, "{}: enforce_limits moved the initial state", m.model_name());
        (x, inp, viol)
    }

    /// An EFD and derivatives as bits, to compare evaluations exactly.
    pub fn efd_and_dx_bits(efd: f64, dx: &[f64]) -> (u64, Vec<u64>) {
        (efd.to_bits(), dx.iter().map(|d| d.to_bits()).collect())
    }

    /// The contract of the shared evaluations: [`ExciterModel::efd_lagged_and_derivatives`] and
    /// [`ExciterModel::efd_and_derivatives`] give the bits of `derivatives` and `efd` called
    /// apart (the lagged one with EFD at `lagged`).
    pub fn assert_shared_evaluations_match(m: &dyn ExciterModel, x: &[f64], now: &ExciterInputs, lagged: &ExciterInputs) {
        let bits = efd_and_dx_bits;
        let mut dx_apart = vec![f64::NAN; m.n_states()];
        m.derivatives(x, now, &mut dx_apart);
        let mut dx = vec![f64::NAN; m.n_states()];
        let efd = m.efd_lagged_and_derivatives(x, now, lagged, &mut dx);
        assert_eq!(bits(efd, &dx), bits(m.efd(x, lagged), &dx_apart), "{}: lagged evaluation at {x:?}", m.model_name());
        let mut dx = vec![f64::NAN; m.n_states()];
        let efd = m.efd_and_derivatives(x, now, &mut dx);
        assert_eq!(bits(efd, &dx), bits(m.efd(x, now), &dx_apart), "{}: evaluation at {x:?}", m.model_name());
    }

    /// States moved off `x` by a few percent each (and off zero), and the inputs of a later
    /// network solution, `now`, beside `lagged` (its controls, as the engine builds it): a point
    /// where the shared evaluations are checked away from equilibrium.
    pub fn moved_point(x: &[f64], lagged: &ExciterInputs) -> (Vec<f64>, ExciterInputs, ExciterInputs) {
        let x: Vec<f64> = x.iter().enumerate().map(|(k, &s)| s * (1.0 + 0.013 * (k + 1) as f64) + 0.002).collect();
        let now = ExciterInputs {
            vref: lagged.vref + 0.01,
            vothsg: 0.004,
            ..inputs_at(c64::from_polar(0.97, 0.25), c64::from_polar(0.9, 0.02), lagged.xadifd * 1.05)
        };
        let lagged = ExciterInputs { vref: now.vref, vothsg: now.vothsg, ..*lagged };
        (x, now, lagged)
    }

    /// Exciter inputs at a real operating point (terminal phasors on MBASE, field current).
    pub fn inputs_at(v: c64, i: c64, xadifd: f64) -> ExciterInputs {
        ExciterInputs { ecomp: v.norm(), eterm: v.norm(), v, i, xadifd, ..inputs(xadifd) }
    }

    /// The "widen the violated limit" policy on one exciter, as the engine applies it: `p` is
    /// initialised at `efd0`; every violation it reports must name the parameter its bound comes
    /// from, and with those bounds widened the model must start at rest and give back `efd0`.
    /// Returns the violations found first and the derivatives of the unwidened model at its
    /// initial state (which show the t = 0+ jump the violation causes).
    pub fn widened_at_rest(p: &ExciterParams, efd0: f64, inp: ExciterInputs) -> (Vec<LimitViolation>, Vec<f64>, f64) {
        let m = p.model();
        let mut x = vec![f64::NAN; m.n_states()];
        let mut viol = Vec::new();
        let mut inp0 = inp;
        inp0.vref = m.init(efd0, &inp, &mut x, &mut viol);
        assert!(!viol.is_empty(), "{}: no violation at this operating point", m.model_name());
        for v in &viol {
            let violated = if v.value > v.high { v.high_from } else { v.low_from };
            assert!(violated.is_some(), "{}: {} bound has no source parameter", m.model_name(), v.quantity);
        }
        let mut dx = vec![f64::NAN; m.n_states()];
        m.derivatives(&x, &inp0, &mut dx);
        let efd_unwidened = m.efd(&x, &inp0);
        let ModelParams::Exciter(w) = ModelParams::Exciter(p.clone()).with_limits_widened(&viol) else { unreachable!() };
        let (_, _, left) = init_at_rest(w.model(), efd0, inp);
        assert!(left.is_empty(), "{}: violations left after widening: {left:?}", m.model_name());
        (viol, dx, efd_unwidened)
    }

    /// Derivatives at `x` for `inp`.
    pub fn derivs(m: &dyn ExciterModel, x: &[f64], inp: &ExciterInputs) -> Vec<f64> {
        let mut dx = vec![f64::NAN; m.n_states()];
        m.derivatives(x, inp, &mut dx);
        dx
    }
}
