//! TGOV1: steam turbine-governor (PSS/E Model Library: TGOV1; docs/models.md#tgov1).
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::clamp_state;
use crate::models::blocks::{lag_nonwindup, lead_lag, BlockOut};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// TGOV1: steam turbine-governor (PSS/E Model Library: TGOV1; docs/models.md#tgov1).
    pub struct Tgov1Params = "TGOV1" {
        icons {}
        cons {
            /// permanent droop, pu on MBASE.
            r = "R",
            /// governor/valve time constant, s (> 0).
            t1 = "T1",
            /// maximum valve position, pu on MBASE.
            vmax = "VMAX",
            /// minimum valve position, pu on MBASE.
            vmin = "VMIN",
            /// reheater lead time constant, s.
            t2 = "T2",
            /// reheater lag time constant, s (> 0).
            t3 = "T3",
            /// turbine damping coefficient, pu on MBASE.
            dt = "Dt",
        }
    }
}

impl CheckParams for Tgov1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "R", self.r, "the droop divides the speed error by R")?;
        limits_ordered(m, ("VMIN", self.vmin), ("VMAX", self.vmax))?;
        Ok(())
    }
}

/// TGOV1 equations (PSS/E Model Library: TGOV1; docs/models.md#tgov1; confirmed against PSS/E traces, docs/models.md#validation).
///
/// Block diagram, in words:
///
/// ```text
/// Pref − Δω ─► 1/R ─► 1/(1+sT1) [VMIN, VMAX] ─► x1 (valve) ─► (1+sT2)/(1+sT3) ─► − Dt·Δω ─► PMECH
/// ```
///
/// * The valve lag is **non-windup**: its state is held inside [VMIN, VMAX] (blocks::lag_nonwindup,
///   clamped again by `enforce_limits`). The reheater lead-lag has no limits.
/// * `pref` (the load reference returned by `init`, read from `GovernorInputs::pref`) is in the
///   speed-reference units of the PSS/E diagram: the valve settles at (Pref − Δω)/R, so
///   `Pref = R·PMECH0` at initialisation (a change ΔPref moves the steady output by ΔPref/R).
/// * R must be non-zero (PSS/E requires it); T1 = 0 or T3 = 0 bypass their blocks (docs/models.md#zero-time-constants).
/// * Initial violation reported: "VALVE" (x1 = PMECH0 outside [VMIN, VMAX]); the state is not
///   moved by `init`, but the limit acts from the first step.
impl DynamicModel for Tgov1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        if self.t1 != 0.0 {
            clamp_state(&mut x[VALVE], self.vmin, self.vmax);
        }
    }
}

/// States of TGOV1, in slice order.
pub const STATES: &[&str] = &["valve_position", "reheater_leadlag"];
const VALVE: usize = 0;
const REHEAT: usize = 1;

impl Tgov1Params {
    fn blocks(&self, x: &[f64], inputs: &GovernorInputs) -> (BlockOut, BlockOut) {
        let valve = lag_nonwindup(x[VALVE], (inputs.pref - inputs.speed_dev) / self.r, 1.0, self.t1, self.vmin, self.vmax);
        let reheat = lead_lag(x[REHEAT], valve.y, self.t2, self.t3);
        (valve, reheat)
    }
}

impl GovernorModel for Tgov1Params {
    fn init(&self, pmech0: f64, _inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        x[VALVE] = pmech0;
        x[REHEAT] = pmech0;
        check_limit_fields(
            violations,
            "VALVE",
            pmech0,
            (self.vmin, Some(LimitField::of("vmin"))),
            (self.vmax, Some(LimitField::of("vmax"))),
        );
        self.r * pmech0
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        let (_, reheat) = self.blocks(x, inputs);
        reheat.y - self.dt * inputs.speed_dev
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        let (valve, reheat) = self.blocks(x, inputs);
        dx[VALVE] = valve.dx;
        dx[REHEAT] = reheat.dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{GovernorParams, ModelParams};

    /// From shared/validation/psse/TGOV1/ThreeBus_TGOV1.dyr.
    const RECORD: &str = r#"    102 'TGOV1'  1   0.05  0.2  1.2  0.1  0.3  0.8  0 /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Governor(GovernorParams::Tgov1(p)) = parse_one(RECORD) else {
            panic!("not a TGOV1 record");
        };
        assert_eq!(p.r, 0.05);
        assert_eq!(p.t1, 0.2);
        assert_eq!(p.vmax, 1.2);
        assert_eq!(p.vmin, 0.1);
        assert_eq!(p.t3, 0.8);
        assert_eq!(p.dt, 0.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Tgov1Params::ICON_COUNT, Tgov1Params::CON_COUNT), (0, 7));
        for n in [Tgov1Params::VALUE_COUNT - 1, Tgov1Params::VALUE_COUNT + 1] {
            let e = Tgov1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::interface::{GovernorInputs, GovernorModel};

    fn params() -> Tgov1Params {
        let ModelParams::Governor(GovernorParams::Tgov1(p)) = parse_one(RECORD) else { unreachable!() };
        p
    }

    fn at_equilibrium(p: &Tgov1Params, pmech0: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: 100.0, pref: f64::NAN, delayed: 0.0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    #[test]
    fn init_is_an_equilibrium() {
        let p = params();
        let (x, inputs, v) = at_equilibrium(&p, 0.7);
        assert!(v.is_empty(), "{v:?}");
        assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10);
        assert!((p.pmech(&x, &inputs) - 0.7).abs() < 1e-10);
        assert!((inputs.pref - p.r * 0.7).abs() < 1e-15);
        assert_eq!(GovernorParams::Tgov1(p.clone()).model().n_states(), 2);
    }

    #[test]
    fn speed_drop_opens_the_valve_at_the_droop_slope() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.7);
        inputs.speed_dev = -0.01;
        let mut dx = vec![0.0; 2];
        p.derivatives(&x, &inputs, &mut dx);
        // ΔP from droop = 0.01/R = 0.2 pu, reached with time constant T1.
        assert!((dx[0] - 0.01 / p.r / p.t1).abs() < 1e-12, "{dx:?}");
        assert_eq!(dx[1], 0.0);
        // Settles 0.2 pu higher (still inside VMAX = 1.2).
        let mut x = x;
        let mut last = 0.0;
        simulate(&p, &mut x, &inputs, 1e-3, 10.0, |_, pm| last = pm);
        assert!((last - 0.9).abs() < 1e-3, "{last}");
    }

    #[test]
    fn pref_step_raises_the_valve() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.7);
        inputs.pref += 0.005;
        let mut dx = vec![0.0; 2];
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[0] - 0.005 / p.r / p.t1).abs() < 1e-12);
    }

    #[test]
    fn valve_stays_inside_its_limits() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.7);
        inputs.speed_dev = -0.1;
        let mut max_valve = f64::MIN;
        simulate(&p, &mut x, &inputs, 1e-3, 10.0, |x, _| max_valve = max_valve.max(x[0]));
        assert!(max_valve <= p.vmax + 1e-12 && max_valve > p.vmax - 1e-6, "{max_valve}");
        // A large speed rise closes it to VMIN, and it leaves VMIN as soon as the speed recovers.
        inputs.speed_dev = 0.1;
        let mut min_valve = f64::MAX;
        simulate(&p, &mut x, &inputs, 1e-3, 10.0, |x, _| min_valve = min_valve.min(x[0]));
        assert!(min_valve >= p.vmin - 1e-12);
        inputs.speed_dev = 0.0;
        let mut dx = vec![0.0; 2];
        p.derivatives(&x, &inputs, &mut dx);
        assert!(dx[0] > 0.0);
    }

    #[test]
    fn initial_violation_is_reported_and_state_not_moved() {
        let p = params();
        let (x, _, v) = at_equilibrium(&p, 1.3);
        assert_eq!(x[0], 1.3);
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].quantity, "VALVE");
    }
}
