//! DEGOV: Woodward diesel governor (PSS/E Model Library: DEGOV; docs/models.md#degov). 10 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::clamp_state;
use crate::models::blocks::{integrator_nonwindup, lead_lag_2nd};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, CheckParams, ParamError};

dyr_params! {
    /// DEGOV: Woodward diesel governor (PSS/E Model Library: DEGOV; docs/models.md#degov).
    pub struct DegovParams = "DEGOV" {
        icons {}
        cons {
            /// electric control box, first time constant, s.
            t1 = "T1",
            /// electric control box, second time constant, s (the box's s² term is T1·T2).
            t2 = "T2",
            /// electric control box lead, s.
            t3 = "T3",
            /// actuator gain, pu torque / (pu speed · s).
            k = "K",
            /// actuator lead, s.
            t4 = "T4",
            /// actuator lag, s.
            t5 = "T5",
            /// actuator lag, s.
            t6 = "T6",
            /// engine dead time, s (0: none).
            td = "TD",
            /// actuator (torque) maximum, pu on MBASE.
            tmax = "TMAX",
            /// actuator (torque) minimum, pu on MBASE.
            tmin = "TMIN",
        }
    }
}

impl CheckParams for DegovParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        limits_ordered(m, ("TMIN", self.tmin), ("TMAX", self.tmax))?;
        Ok(())
    }
}

/// DEGOV equations (PSS/E Model Library: DEGOV; docs/models.md#degov; the linear part as PSID and OpenIPSL agree, the
/// output as PSID, see PMECH below).
///
/// Block diagram, in words:
///
/// ```text
/// e    = −Δω                                        isochronous: the speed reference is 0
/// ECB  = (1 + T3·s) / (1 + T1·s + T1·T2·s²) of e    electric control box, 2 states
/// y    = (1 + T4·s) / ((1 + T5·s)(1 + T6·s)) of ECB actuator dynamics, 2 states
/// Tact = K/s of y, non-windup [TMIN, TMAX]          actuator (torque) output, 1 state
/// Teng = Tact(t − TD)                               engine dead time
/// PMECH = Teng                                      pu on MBASE (see below)
/// ```
///
/// * Both second-order blocks are `blocks::lead_lag_2nd` (controllable canonical form). They
///   degenerate as that block does: T1·T2 = 0 makes the box first order (1 + T3·s)/(1 + T1·s),
///   T1 = 0 a gain of 1 (a lead without a lag cannot be realised and is dropped); T5·T6 = 0
///   makes the actuator (1 + T4·s)/(1 + (T5 + T6)·s), T5 = T6 = 0 a gain of 1.
/// * The limits: PSS/E's sheet names TMAX/TMIN the actuator limits; the integrator is the
///   actuator's output, so it is made non-windup at [TMIN, TMAX] (PSS/E Model Library: DEGOV; docs/models.md#degov; the adopted
///   reading; PSID has no limits, OpenIPSL limits a lag behind a winding-up integrator). The
///   validation trace does not reach them.
/// * The dead time is `blocks::DeadTime`: the engine keeps the history of Tact
///   ([`GovernorModel::delay_input`]) in a buffer sized at build time and passes Tact(t − TD) in
///   `GovernorInputs::delayed`; TD = 0 uses Tact itself.
/// * PMECH is the engine torque Teng itself, the τm = Teng that PSID gives its swing equation.
///   The PSS/E sheet multiplies the torque by speed (PMECH = Teng·(1 + Δω)); with the GENCLS
///   swing equation (2H·dΔω/dt = PMECH − PELEC − D·Δω, no division by speed) that adds a
///   negative damping of Teng·Δω (about 1 pu against D = 0.03 in the trace's data), and the only
///   DEGOV trace (GENCLS, PowerWorld's) is missed by 1.8× its tolerance (8.5e-5 against 4.7e-5
///   pu on speed) where PMECH = Teng meets it (4.5e-5, PSID's own margin). Machines whose swing
///   equation divides PMECH by 1 + Δω (GENROU, GENSAL, ...) then see Teng/(1 + Δω): an open
///   point until a PSS/E DEGOV trace on such a machine exists.
/// * The remaining 4.5e-5 against that trace is not numerical (an RK4 solution at 1/1920 s of
///   these equations misses by 4.6e-5) and not the network or the machine (the first 0.3 s after
///   the trip agree to 5e-8, before the governor has moved): it grows with the governor's
///   output. Rejected as causes, each worse or no better: PMECH = Teng·(1 + Δω), a torque swing
///   equation (PELEC/(1 + Δω)), both together, the speed voltage E'·(1 + Δω), a one-sample dead
///   time, PMECH from the previous evaluation (PSS/E's calling order), the actuator denominator
///   1 + T5·s + T5·T6·s², constant-current or constant-power load. Fitting the trace wants a
///   faster governor (less actuator lag, T6 ≈ 0.14 s alone), which no source's block diagram gives.
/// * Init (Δω0 = 0): every control-box and actuator state at 0 (their input is 0), Tact0 =
///   PMECH0 (history filled with it). There is no load reference: DEGOV is isochronous, so
///   `init` returns 0 as PREF and PREF is not read. Reported violation: "ACTUATOR" (PMECH0
///   outside [TMIN, TMAX]).
/// * Network: none (acts through PMECH).
impl DynamicModel for DegovParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        clamp_state(&mut x[ACTUATOR], self.tmin, self.tmax);
    }
}

/// States of DEGOV, in slice order.
pub const STATES: &[&str] = &["control_box_z", "control_box_dz", "actuator_z", "actuator_dz", "actuator"];
const ECB: usize = 0;
const ACT: usize = 2;
const ACTUATOR: usize = 4;

impl DegovParams {
    /// Every state's derivative; returns Tact (the actuator output).
    fn evaluate(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        let (ecb, d_ecb) = lead_lag_2nd([x[ECB], x[ECB + 1]], -inputs.speed_dev, self.t3, 0.0, self.t1, self.t1 * self.t2);
        let (y, d_act) = lead_lag_2nd([x[ACT], x[ACT + 1]], ecb, self.t4, 0.0, self.t5 + self.t6, self.t5 * self.t6);
        let tact = integrator_nonwindup(x[ACTUATOR], y, self.k, self.tmin, self.tmax);
        dx[ECB..ECB + 2].copy_from_slice(&d_ecb);
        dx[ACT..ACT + 2].copy_from_slice(&d_act);
        dx[ACTUATOR] = tact.dx;
        tact.y
    }

    /// PMECH, the engine torque: the actuator output at this instant (`tact`), or TD earlier.
    fn pmech_from(&self, tact: f64, inputs: &GovernorInputs) -> f64 {
        if self.td > 0.0 {
            inputs.delayed
        } else {
            tact
        }
    }
}

impl GovernorModel for DegovParams {
    fn init(&self, pmech0: f64, _inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        x[..ACTUATOR].fill(0.0);
        x[ACTUATOR] = pmech0;
        check_limit_fields(
            violations,
            "ACTUATOR",
            pmech0,
            (self.tmin, Some(LimitField::of("tmin"))),
            (self.tmax, Some(LimitField::of("tmax"))),
        );
        0.0
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        self.pmech_and_derivatives(x, inputs, &mut [0.0; 5])
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        self.evaluate(x, inputs, dx);
    }

    fn pmech_and_derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        let tact = self.evaluate(x, inputs, dx);
        self.pmech_from(tact, inputs)
    }

    fn dead_time(&self) -> f64 {
        self.td.max(0.0)
    }

    fn delay_input(&self, x: &[f64], _inputs: &GovernorInputs) -> f64 {
        x[ACTUATOR].clamp(self.tmin.min(self.tmax), self.tmax.max(self.tmin))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::blocks::DeadTime;
    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::params::test_util::parse_one;
    use crate::models::{GovernorParams, ModelParams};

    /// From shared/validation/psse/DEGOV/ThreeBus_DEGOV_nodelay.dyr.
    const RECORD: &str = "102 'DEGOV' 1  0 0 0 18 12 5 0.2 0 2 -0.1 /";

    fn params() -> DegovParams {
        let ModelParams::Governor(GovernorParams::Degov(p)) = parse_one(RECORD) else {
            panic!("not a DEGOV record");
        };
        p
    }

    fn at_equilibrium(p: &DegovParams, pmech0: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: 100.0, pref: f64::NAN, delayed: pmech0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((DegovParams::ICON_COUNT, DegovParams::CON_COUNT), (0, 10));
        assert_eq!((p.t1, p.t2, p.t3, p.k, p.t4, p.t5, p.t6, p.td, p.tmax, p.tmin), (0.0, 0.0, 0.0, 18.0, 12.0, 5.0, 0.2, 0.0, 2.0, -0.1));
    }

    #[test]
    fn init_is_an_equilibrium() {
        // The trace's data, and a full control box with a dead time.
        let full = DegovParams { t1: 0.2, t2: 0.1, t3: 0.5, td: 0.5, ..params() };
        for p in [params(), full] {
            let (x, inputs, v) = at_equilibrium(&p, 0.8);
            assert!(v.is_empty(), "{v:?}");
            assert_eq!(max_abs_derivative(&p, &x, &inputs), 0.0);
            assert_eq!(p.pmech(&x, &inputs), 0.8);
            assert_eq!(p.delay_input(&x, &inputs), 0.8);
        }
    }

    #[test]
    fn speed_step_drives_the_actuator_through_the_lead_lag() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.8);
        inputs.speed_dev = 1e-3;
        // ECB is a gain of 1 (T1 = T2 = T3 = 0). The actuator's second-order lag starts with
        // zero output: only its second state moves, at −Δω/(T5·T6).
        let mut dx = [0.0; 5];
        let pm = p.pmech_and_derivatives(&x, &inputs, &mut dx);
        assert_eq!(dx[ECB..ECB + 2], [0.0, 0.0]);
        assert!((dx[ACT + 1] - (-1e-3 / (p.t5 * p.t6))).abs() < 1e-15, "{dx:?}");
        assert_eq!((dx[ACT], dx[ACTUATOR]), (0.0, 0.0));
        // PMECH is the engine torque, which has not moved yet.
        assert_eq!(pm, 0.8);
        // Held for 1 s, the isochronous integrator keeps lowering the torque: by K·Δω times the
        // integral of the step response of (1 + T4 s)/((1 + T5 s)(1 + T6 s)).
        let mut x = x;
        let mut tact = 0.0;
        simulate(&p, &mut x, &inputs, 1e-5, 1.0, |x, _| tact = x[ACTUATOR]);
        // That integral in closed form (partial fractions of (1 + T4 s)/(s²(1 + T5 s)(1 + T6 s))).
        let (t, a, b) = (1.0, p.t5, p.t6);
        let exact = {
            let ka = (a - p.t4) * a / (a - b);
            let kb = (b - p.t4) * b / (b - a);
            t + p.t4 - a - b + ka * (-t / a).exp() + kb * (-t / b).exp()
        };
        let expect = 0.8 - p.k * 1e-3 * exact;
        assert!((tact - expect).abs() < 1e-6, "{tact} vs {expect}");
    }

    #[test]
    fn actuator_stops_at_its_limits() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 1.9);
        inputs.speed_dev = -0.05; // asks for ever more torque
        let mut last = 0.0;
        simulate(&p, &mut x, &inputs, 1e-3, 5.0, |x, _| last = x[ACTUATOR]);
        assert_eq!(last, p.tmax);
        // ... and leaves the limit as soon as the input turns back (non-windup).
        inputs.speed_dev = 0.05;
        let mut dx = [0.0; 5];
        simulate(&p, &mut x, &inputs, 1e-3, 0.2, |_, _| {});
        p.derivatives(&x, &inputs, &mut dx);
        assert!(x[ACTUATOR] < p.tmax && dx[ACTUATOR] < 0.0, "{x:?} {dx:?}");
        let (_, _, v) = at_equilibrium(&p, 2.5);
        assert_eq!(v.iter().map(|v| v.quantity).collect::<Vec<_>>(), ["ACTUATOR"]);
    }

    #[test]
    fn dead_time_delays_the_torque() {
        // TD = 0.25 s: the engine sees the actuator's output a quarter second late.
        let p = DegovParams { td: 0.25, ..params() };
        assert_eq!(p.dead_time(), 0.25);
        let h = 1e-3;
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.8);
        let mut line = DeadTime::new(p.dead_time(), h, p.delay_input(&x, &inputs));
        inputs.speed_dev = 1e-3;
        let mut dx = [0.0; 5];
        let (mut tact, mut pm) = (Vec::new(), Vec::new());
        for _ in 0..1000 {
            p.derivatives(&x, &inputs, &mut dx);
            for (s, d) in x.iter_mut().zip(&dx) {
                *s += h * d;
            }
            p.enforce_limits(&mut x);
            // As the engine does at an accepted step: store the new actuator output, then read
            // the one TD before it.
            let now = p.delay_input(&x, &inputs);
            line.push(now);
            inputs.delayed = line.read(0.0, now);
            tact.push(now);
            pm.push(p.pmech(&x, &inputs));
        }
        // Until TD has passed PMECH is the initial torque.
        assert_eq!(pm[200], 0.8);
        assert!(tact[200] < 0.8);
        // Then it is the actuator output of TD earlier.
        for k in [400, 999] {
            assert!((pm[k] - tact[k - 250]).abs() < 1e-12, "{k}: {} vs {}", pm[k], tact[k - 250]);
        }
    }
}
