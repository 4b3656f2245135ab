//! GAST: gas turbine-governor (PSS/E Model Library: GAST; docs/models.md#gast). 9 CONs.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::clamp_state;
use crate::models::blocks::{lag, lag_nonwindup, BlockOut};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// GAST: gas turbine-governor (PSS/E Model Library: GAST; docs/models.md#gast).
    pub struct GastParams = "GAST" {
        icons {}
        cons {
            /// speed droop, pu (0: no droop term).
            r = "R",
            /// fuel valve time constant, s (> 0).
            t1 = "T1",
            /// turbine time constant, s (> 0).
            t2 = "T2",
            /// exhaust-temperature (load-limit) measurement time constant, s (> 0).
            t3 = "T3",
            /// ambient temperature load limit, pu on MBASE.
            at = "AT",
            /// load-limit feedback gain.
            kt = "KT",
            /// valve maximum, pu on MBASE.
            vmax = "VMAX",
            /// valve minimum, pu on MBASE.
            vmin = "VMIN",
            /// turbine damping, pu on MBASE.
            dturb = "DTURB",
        }
    }
}

impl CheckParams for GastParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "T1", self.t1, "the fuel valve lag divides by it")?;
        positive(m, "T2", self.t2, "the turbine lag divides by it")?;
        positive(m, "T3", self.t3, "the load-limit measurement divides by it")?;
        limits_ordered(m, ("VMIN", self.vmin), ("VMAX", self.vmax))?;
        Ok(())
    }
}

/// GAST equations (PSS/E Model Library: GAST; docs/models.md#gast; agreed by PSID, OpenIPSL and ANDES).
///
/// Block diagram, in words:
///
/// ```text
/// u_gov = Pref − Δω/R                      (R = 0: no droop term)
/// u_lim = AT + KT·(AT − x3)                load limit from the exhaust-temperature lag
/// x1 = 1/(1+sT1) of min(u_gov, u_lim)      valve, non-windup [VMIN, VMAX]
/// x2 = 1/(1+sT2) of x1                     turbine power
/// x3 = 1/(1+sT3) of x2                     exhaust temperature (load-limit measurement)
/// PMECH = x2 − DTURB·Δω                    pu on MBASE
/// ```
///
/// * `pref` (returned by `init`, read from `GovernorInputs::pref`) is in power units: the valve
///   settles at Pref − Δω/R, so `Pref = PMECH0` at initialisation.
/// * The valve lag is non-windup (blocks::lag_nonwindup, clamped again by `enforce_limits`);
///   T1 = 0, T2 = 0 or T3 = 0 bypass their lags.
/// * Initial violations reported: "VALVE" (PMECH0 outside [VMIN, VMAX]) and "LOAD LIMIT"
///   (PMECH0 > AT: the low-value gate would pick the load limit at t = 0, so the unit cannot start
///   flat). The states are not moved.
impl DynamicModel for GastParams {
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

/// States of GAST, in slice order.
pub const STATES: &[&str] = &["valve", "turbine_power", "exhaust_temperature"];
const VALVE: usize = 0;
const TURBINE: usize = 1;
const EXHAUST: usize = 2;

impl GastParams {
    fn blocks(&self, x: &[f64], inputs: &GovernorInputs) -> [BlockOut; 3] {
        let droop = if self.r == 0.0 { 0.0 } else { inputs.speed_dev / self.r };
        let u_gov = inputs.pref - droop;
        let u_lim = self.at + self.kt * (self.at - x[EXHAUST]);
        let valve = lag_nonwindup(x[VALVE], u_gov.min(u_lim), 1.0, self.t1, self.vmin, self.vmax);
        let turbine = lag(x[TURBINE], valve.y, 1.0, self.t2);
        let exhaust = lag(x[EXHAUST], turbine.y, 1.0, self.t3);
        [valve, turbine, exhaust]
    }
}

impl GovernorModel for GastParams {
    fn init(&self, pmech0: f64, _inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        x[VALVE] = pmech0;
        x[TURBINE] = pmech0;
        x[EXHAUST] = pmech0;
        check_limit_fields(
            violations,
            "VALVE",
            pmech0,
            (self.vmin, Some(LimitField::of("vmin"))),
            (self.vmax, Some(LimitField::of("vmax"))),
        );
        check_limit_fields(violations, "LOAD LIMIT", pmech0, (f64::NEG_INFINITY, None), (self.at, Some(LimitField::of("at"))));
        pmech0
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        self.blocks(x, inputs)[TURBINE].y - self.dturb * inputs.speed_dev
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        let b = self.blocks(x, inputs);
        for k in 0..3 {
            dx[k] = b[k].dx;
        }
    }

    fn pmech_and_derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        let b = self.blocks(x, inputs);
        for k in 0..3 {
            dx[k] = b[k].dx;
        }
        b[TURBINE].y - self.dturb * inputs.speed_dev
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::params::test_util::parse_one;
    use crate::models::{GovernorParams, ModelParams};

    /// From shared/validation/psse/GAST/ThreeBus_GAST.dyr.
    const RECORD: &str = r#"    102 'GAST'   1    0.50000E-01  0.20000      0.20000       2.0000
          1.0000       2.5000       1.1000      0.10000E-01   0.0000      /"#;

    fn params() -> GastParams {
        let ModelParams::Governor(GovernorParams::Gast(p)) = parse_one(RECORD) else {
            panic!("not a GAST record");
        };
        p
    }

    fn at_equilibrium(p: &GastParams, pmech0: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: 100.0, pref: f64::NAN, delayed: 0.0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((GastParams::ICON_COUNT, GastParams::CON_COUNT), (0, 9));
        assert_eq!((p.r, p.t3, p.at, p.kt, p.vmax, p.vmin, p.dturb), (0.05, 2.0, 1.0, 2.5, 1.1, 0.01, 0.0));
    }

    #[test]
    fn init_is_an_equilibrium() {
        let p = params();
        let (x, inputs, v) = at_equilibrium(&p, 0.7);
        assert!(v.is_empty(), "{v:?}");
        assert_eq!(max_abs_derivative(&p, &x, &inputs), 0.0);
        assert_eq!(p.pmech(&x, &inputs), 0.7);
        assert_eq!(inputs.pref, 0.7);
    }

    #[test]
    fn speed_drop_opens_the_valve_at_the_droop_slope() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.7);
        inputs.speed_dev = -0.002;
        let mut dx = vec![0.0; 3];
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[VALVE] - 0.002 / p.r / p.t1).abs() < 1e-12, "{dx:?}");
        assert_eq!((dx[TURBINE], dx[EXHAUST]), (0.0, 0.0));
        // Settles 0.04 pu higher (the load limit AT = 1.0 is not reached).
        let mut x = x;
        let mut last = 0.0;
        simulate(&p, &mut x, &inputs, 1e-3, 20.0, |_, pm| last = pm);
        assert!((last - 0.74).abs() < 1e-4, "{last}");
    }

    #[test]
    fn load_limit_caps_the_output_at_at() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.9);
        // A large speed drop asks for 0.9 + 0.05/0.05 = 1.9 pu; the temperature loop holds AT.
        inputs.speed_dev = -0.05;
        let mut last = 0.0;
        simulate(&p, &mut x, &inputs, 1e-3, 40.0, |_, pm| last = pm);
        assert!((last - p.at).abs() < 1e-3, "{last}");
    }

    #[test]
    fn initial_violations_are_reported() {
        let p = params();
        let (x, _, v) = at_equilibrium(&p, 1.05);
        assert_eq!(x[VALVE], 1.05);
        assert_eq!(v.iter().map(|v| v.quantity).collect::<Vec<_>>(), ["LOAD LIMIT"]);
        let (_, _, v) = at_equilibrium(&p, 1.2);
        assert_eq!(v.iter().map(|v| v.quantity).collect::<Vec<_>>(), ["VALVE", "LOAD LIMIT"]);
    }
}
