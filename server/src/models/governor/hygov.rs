//! HYGOV: hydro turbine-governor (IEEE 1992 working-group report; PSS/E Model Library: HYGOV; docs/models.md#hygov). No ICONs: 12 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::rate_limited_integrator;
use crate::models::blocks::{lag, limit, BlockOut};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// HYGOV: hydro turbine-governor (IEEE 1992 working-group report; PSS/E Model Library: HYGOV; docs/models.md#hygov). No ICONs: 12 CONs.
    pub struct HygovParams = "HYGOV" {
        icons {}
        cons {
            /// permanent droop, pu.
            r = "R",
            /// temporary droop, pu.
            r_temp = "r",
            /// governor time constant, s (> 0).
            tr = "Tr",
            /// filter time constant, s (> 0).
            tf = "Tf",
            /// servo time constant, s (> 0).
            tg = "Tg",
            /// gate velocity limit, pu/s.
            velm = "VELM",
            /// maximum gate opening, pu.
            gmax = "GMAX",
            /// minimum gate opening, pu.
            gmin = "GMIN",
            /// water time constant, s (> 0).
            tw = "TW",
            /// turbine gain, pu.
            at = "At",
            /// turbine damping, pu on MBASE.
            dturb = "Dturb",
            /// no-load flow, pu.
            qnl = "qNL",
        }
    }
}

impl CheckParams for HygovParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "r", self.r_temp, "the transient droop r·Tr divides the governor")?;
        positive(m, "Tr", self.tr, "the transient droop r·Tr divides the governor")?;
        positive(m, "Tf", self.tf, "the filter divides by it")?;
        positive(m, "Tg", self.tg, "the servo divides by it")?;
        positive(m, "TW", self.tw, "the water column divides by TW")?;
        positive(m, "At", self.at, "the turbine gain divides the initial gate")?;
        limits_ordered(m, ("GMIN", self.gmin), ("GMAX", self.gmax))?;
        Ok(())
    }
}

/// HYGOV equations (IEEE 1992 working-group report; PSS/E Model Library: HYGOV; docs/models.md#hygov;
/// confirmed against PSS/E traces, docs/models.md#validation).
///
/// Block diagram, in words:
///
/// ```text
/// nref − Δω − R·c ─► 1/(1+sTf) ─► e ─► (1+sTr)/(r·Tr·s) ─► c (desired gate)
///                     rate limit ±VELM, position limits [GMIN, GMAX]
/// c ─► 1/(1+sTg) ─► g (gate) ;  h = (q/g)² ;  dq/dt = (1 − h)/TW
/// PMECH = At·h·(q − qNL) − Dturb·Δω·g
/// ```
///
/// * The governor (1+sTr)/(r·Tr·s) is a **rate- and position-limited non-windup integrator**
///   driven by the lead `e + Tr·de/dt`; de/dt is the filter's derivative (no numerical
///   differentiation). c is held inside [GMIN, GMAX] (`enforce_limits` clamps it) and leaves a
///   limit as soon as the input turns back; |dc/dt| ≤ VELM.
/// * `pref` is the speed reference **nref** (pu): at steady state e = 0, so nref = R·c0.
/// * Tf, Tg, TW and r·Tr must be positive (PSS/E requires it). Guards, so that bad data does not
///   produce NaN: Tf = 0 makes the filter a pass-through with de/dt taken as 0; Tg = 0 makes
///   g = c; TW = 0 makes the flow follow the gate (q = g, h = 1); r·Tr = 0 makes the integrator
///   run at its rate limit in the direction of its input. |g| is floored at 1e-6 in (q/g)².
/// * Initial violation reported: "GATE" (c0 = PMECH0/At + qNL outside [GMIN, GMAX]).
impl DynamicModel for HygovParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE.with(C, self.gmin, self.gmax))
    }
}

/// States of HYGOV, in slice order.
pub const STATES: &[&str] = &["filter_output", "desired_gate", "gate", "water_flow"];
const E: usize = 0;
const C: usize = 1;
const G: usize = 2;
const Q: usize = 3;

/// Smallest |g| used in h = (q/g)².
const G_FLOOR: f64 = 1e-6;

struct HygovSignals {
    e: BlockOut,
    c: BlockOut,
    g: BlockOut,
    /// Flow used by the turbine and its derivative.
    q: f64,
    dq: f64,
    h: f64,
}

impl HygovParams {
    fn signals(&self, x: &[f64], inputs: &GovernorInputs) -> HygovSignals {
        let c_out = limit(x[C], self.gmin, self.gmax);
        let e = lag(x[E], inputs.pref - inputs.speed_dev - self.r * c_out, 1.0, self.tf);
        let lead = e.y + self.tr * e.dx;
        let rtr = self.r_temp * self.tr;
        let rate = if rtr != 0.0 {
            lead / rtr
        } else if lead == 0.0 {
            0.0
        } else {
            lead.signum() * f64::INFINITY
        };
        let c = rate_limited_integrator(x[C], rate, -self.velm, self.velm, self.gmin, self.gmax);
        let g = lag(x[G], c.y, 1.0, self.tg);
        let (q, dq, h) = if self.tw == 0.0 {
            (g.y, 0.0, 1.0)
        } else {
            let gg = if g.y.abs() < G_FLOOR { G_FLOOR.copysign(g.y) } else { g.y };
            let h = (x[Q] / gg).powi(2);
            (x[Q], (1.0 - h) / self.tw, h)
        };
        HygovSignals { e, c, g, q, dq, h }
    }
}

impl GovernorModel for HygovParams {
    fn init(&self, pmech0: f64, _inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let q0 = if self.at != 0.0 { pmech0 / self.at + self.qnl } else { self.qnl };
        x[E] = 0.0;
        x[C] = q0;
        x[G] = q0;
        x[Q] = q0;
        check_limit_fields(violations, "GATE", q0, (self.gmin, Some(LimitField::of("gmin"))), (self.gmax, Some(LimitField::of("gmax"))));
        self.r * q0
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        let s = self.signals(x, inputs);
        self.at * s.h * (s.q - self.qnl) - self.dturb * inputs.speed_dev * s.g.y
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        let s = self.signals(x, inputs);
        dx[E] = s.e.dx;
        dx[C] = s.c.dx;
        dx[G] = s.g.dx;
        dx[Q] = s.dq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{GovernorParams, ModelParams};

    /// From shared/validation/psse/EXST1/TVC_System.dyr.
    const RECORD: &str = r#"2 'HYGOV'   1   0.04  0.5    1.0     0.05   0.20   0.10    1.0        0.00    1        1.0   0.0   0.0/"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Governor(GovernorParams::Hygov(p)) = parse_one(RECORD) else {
            panic!("not a HYGOV record");
        };
        assert_eq!(p.r, 0.04);
        assert_eq!(p.r_temp, 0.5);
        assert_eq!(p.tr, 1.0);
        assert_eq!(p.velm, 0.1);
        assert_eq!(p.tw, 1.0);
        assert_eq!(p.at, 1.0);
        assert_eq!(p.qnl, 0.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((HygovParams::ICON_COUNT, HygovParams::CON_COUNT), (0, 12));
        for n in [HygovParams::VALUE_COUNT - 1, HygovParams::VALUE_COUNT + 1] {
            let e = HygovParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::interface::{GovernorInputs, GovernorModel};

    fn params() -> HygovParams {
        let ModelParams::Governor(GovernorParams::Hygov(p)) = parse_one(RECORD) else { unreachable!() };
        p
    }

    /// The record with a non-zero no-load flow and turbine gain, to exercise them.
    fn params_with_qnl() -> HygovParams {
        HygovParams { at: 1.2, qnl: 0.08, dturb: 0.5, ..params() }
    }

    fn at_equilibrium(p: &HygovParams, pmech0: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: 100.0, pref: f64::NAN, delayed: 0.0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    #[test]
    fn init_is_an_equilibrium() {
        for p in [params(), params_with_qnl()] {
            for pm in [0.5, 0.8] {
                let (x, inputs, v) = at_equilibrium(&p, pm);
                assert!(v.is_empty(), "{v:?}");
                assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10);
                assert!((p.pmech(&x, &inputs) - pm).abs() < 1e-10);
                assert!((inputs.pref - p.r * (pm / p.at + p.qnl)).abs() < 1e-15);
            }
        }
        assert_eq!(GovernorParams::Hygov(params()).model().model_name(), "HYGOV");
    }

    #[test]
    fn speed_drop_opens_the_gate_at_the_expected_rate() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.6);
        // Small step: de/dt = 1e-4/Tf, dc/dt = Tr·de/dt/(r·Tr), below VELM.
        inputs.speed_dev = -1e-4;
        let mut dx = vec![0.0; 4];
        p.derivatives(&x, &inputs, &mut dx);
        let de = 1e-4 / p.tf;
        assert!((dx[0] - de).abs() < 1e-12, "{dx:?}");
        assert!((dx[1] - p.tr * de / (p.r_temp * p.tr)).abs() < 1e-12, "{dx:?}");
        assert_eq!((dx[2], dx[3]), (0.0, 0.0));
        // The −0.01 step of the brief asks for 0.4 pu/s: held at VELM.
        inputs.speed_dev = -0.01;
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[1] - p.velm).abs() < 1e-12, "{dx:?}");
        // Settles at the droop: Δc = 0.01/R (the gate reaches 0.85 < GMAX).
        let mut x = x;
        simulate(&p, &mut x, &inputs, 2e-3, 200.0, |_, _| ()); // closed-loop τ ≈ r·Tr/R = 12.5 s
        assert!((x[1] - (0.6 + 0.01 / p.r)).abs() < 1e-4, "{x:?}");
        assert!((p.pmech(&x, &inputs) - (0.6 + 0.01 / p.r)).abs() < 1e-4);
    }

    #[test]
    fn nref_step_opens_the_gate() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.6);
        inputs.pref += 1e-4;
        let mut dx = vec![0.0; 4];
        p.derivatives(&x, &inputs, &mut dx);
        assert!(dx[0] > 0.0 && dx[1] > 0.0);
    }

    #[test]
    fn gate_stays_inside_its_limits_and_rate() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.8);
        inputs.speed_dev = -0.1;
        let (mut max_c, mut max_g) = (f64::MIN, f64::MIN);
        let mut prev = x[1];
        simulate(&p, &mut x, &inputs, 1e-3, 30.0, |x, _| {
            assert!((x[1] - prev) / 1e-3 <= p.velm + 1e-9);
            prev = x[1];
            max_c = max_c.max(x[1]);
            max_g = max_g.max(x[2]);
        });
        assert!(max_c <= p.gmax + 1e-12 && max_c > p.gmax - 1e-6, "{max_c}");
        assert!(max_g <= p.gmax + 1e-12);
    }

    #[test]
    fn initial_violation_is_reported() {
        let p = params();
        let (x, _, v) = at_equilibrium(&p, 1.1);
        assert_eq!(x[1], 1.1);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].quantity, "GATE");
    }
}
