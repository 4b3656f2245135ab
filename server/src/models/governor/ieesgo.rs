//! IEESGO: IEEE standard turbine-governor (IEEE 1973 working-group report; PSS/E Model Library: IEESGO; docs/models.md#ieesgo).
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use crate::models::blocks::{lag_tc, lead_lag_tc, BlockOut, TimeConstant};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, CheckParams, ParamError};

dyr_params! {
    /// IEESGO: IEEE standard turbine-governor (IEEE 1973 working-group report; PSS/E Model Library: IEESGO; docs/models.md#ieesgo).
    pub struct IeesgoParams = "IEESGO" {
        icons {}
        cons {
            /// controller lag time constant, s.
            t1 = "T1",
            /// controller lead compensation time constant, s.
            t2 = "T2",
            /// governor lag time constant, s.
            t3 = "T3",
            /// delay due to steam inlet volumes, s.
            t4 = "T4",
            /// reheater delay, s.
            t5 = "T5",
            /// crossover delay, s.
            t6 = "T6",
            /// governor gain (reciprocal of droop), pu.
            k1 = "K1",
            /// fraction of power after the high-pressure stage.
            k2 = "K2",
            /// fraction of power after the intermediate stage.
            k3 = "K3",
            /// upper power limit, pu on MBASE.
            pmax = "PMAX",
            /// lower power limit, pu on MBASE.
            pmin = "PMIN",
        }
    }
}

impl CheckParams for IeesgoParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        limits_ordered(m, ("PMIN", self.pmin), ("PMAX", self.pmax))?;
        Ok(())
    }
}

/// IEESGO equations (IEEE 1973 working-group report; PSS/E Model Library: IEESGO; docs/models.md#ieesgo;
/// agreed by three implementations, no PSS/E trace).
///
/// Block diagram, in words:
///
/// ```text
/// Δω ─► K1/(1+sT1) ─► (1+sT2)/(1+sT3) ─► u2 ;  P1 = clamp(Pref − u2, PMIN, PMAX)
/// P1 ─► 1/(1+sT4) ─► y1 ─► K2/(1+sT5) ─► y2 ─► K3/(1+sT6) ─► y3
/// PMECH = (1 − K2)·y1 + (1 − K3)·y2 + y3
/// ```
///
/// * The [PMIN, PMAX] limit is a **static (windup) clamp** on the power demand P1 ([O] Limiter,
///   [A] GainLimiter): no state sits behind it, so `enforce_limits` has nothing to do; the
///   controller states keep moving while P1 is clamped.
/// * `pref` is the power reference P0 in pu on MBASE: at steady state P1 = Pref = PMECH0.
/// * A zero time constant bypasses its block (docs/models.md#zero-time-constants); its state is set to the steady value and
///   its derivative is 0.
/// * Initial violation reported: "P1" (PMECH0 outside [PMIN, PMAX]).
impl DynamicModel for IeesgoParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// States of IEESGO, in slice order.
pub const STATES: &[&str] = &["speed_lag", "speed_leadlag", "steam_inlet", "reheater", "crossover"];
const U1: usize = 0;
const U2: usize = 1;
const Y1: usize = 2;
const Y2: usize = 3;
const Y3: usize = 4;

/// IEESGO's lag time constants with their reciprocals, computed once per unit
/// ([`super::GovernorConsts`]): the blocks then multiply where they would divide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IeesgoConsts {
    t1: TimeConstant,
    t3: TimeConstant,
    t4: TimeConstant,
    t5: TimeConstant,
    t6: TimeConstant,
}

impl IeesgoParams {
    pub fn consts(&self) -> IeesgoConsts {
        let tc = TimeConstant::new;
        IeesgoConsts { t1: tc(self.t1), t3: tc(self.t3), t4: tc(self.t4), t5: tc(self.t5), t6: tc(self.t6) }
    }

    fn blocks(&self, c: &IeesgoConsts, x: &[f64], inputs: &GovernorInputs) -> [BlockOut; 5] {
        let u1 = lag_tc(x[U1], inputs.speed_dev, self.k1, c.t1);
        let u2 = lead_lag_tc(x[U2], u1.y, self.t2, c.t3);
        let p1 = (inputs.pref - u2.y).clamp(self.pmin.min(self.pmax), self.pmax.max(self.pmin));
        let y1 = lag_tc(x[Y1], p1, 1.0, c.t4);
        let y2 = lag_tc(x[Y2], y1.y, self.k2, c.t5);
        let y3 = lag_tc(x[Y3], y2.y, self.k3, c.t6);
        [u1, u2, y1, y2, y3]
    }

    /// PMECH and the derivatives from one pass over the blocks (the step loop's call).
    #[inline]
    pub fn pmech_and_derivatives_with(&self, c: &IeesgoConsts, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        let blocks = self.blocks(c, x, inputs);
        for (d, b) in dx.iter_mut().zip(&blocks) {
            *d = b.dx;
        }
        let [_, _, y1, y2, y3] = blocks;
        (1.0 - self.k2) * y1.y + (1.0 - self.k3) * y2.y + y3.y
    }
}

impl GovernorModel for IeesgoParams {
    fn init(&self, pmech0: f64, _inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        x[U1] = 0.0;
        x[U2] = 0.0;
        x[Y1] = pmech0;
        x[Y2] = self.k2 * pmech0;
        x[Y3] = self.k3 * self.k2 * pmech0;
        check_limit_fields(violations, "P1", pmech0, (self.pmin, Some(LimitField::of("pmin"))), (self.pmax, Some(LimitField::of("pmax"))));
        pmech0
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        let [_, _, y1, y2, y3] = self.blocks(&self.consts(), x, inputs);
        (1.0 - self.k2) * y1.y + (1.0 - self.k3) * y2.y + y3.y
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        for (d, b) in dx.iter_mut().zip(self.blocks(&self.consts(), x, inputs)) {
            *d = b.dx;
        }
    }

    fn pmech_and_derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        self.pmech_and_derivatives_with(&self.consts(), x, inputs, dx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{GovernorParams, ModelParams};

    /// From no shared DYR file has an IEESGO record: values from a psspy `add_plant_model` call for IEESGO in a public PSS/E model-test script.
    const RECORD: &str = r#"1 'IEESGO' 1  0.01  0.0  0.15  0.3  8.0  0.4  0.1  0.7  0.43  1.0  0.0 /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Governor(GovernorParams::Ieesgo(p)) = parse_one(RECORD) else {
            panic!("not a IEESGO record");
        };
        assert_eq!(p.t1, 0.01);
        assert_eq!(p.t3, 0.15);
        assert_eq!(p.t5, 8.0);
        assert_eq!(p.k2, 0.7);
        assert_eq!(p.k3, 0.43);
        assert_eq!(p.pmax, 1.0);
        assert_eq!(p.pmin, 0.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((IeesgoParams::ICON_COUNT, IeesgoParams::CON_COUNT), (0, 11));
        for n in [IeesgoParams::VALUE_COUNT - 1, IeesgoParams::VALUE_COUNT + 1] {
            let e = IeesgoParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::interface::{GovernorInputs, GovernorModel};

    fn params() -> IeesgoParams {
        let ModelParams::Governor(GovernorParams::Ieesgo(p)) = parse_one(RECORD) else { unreachable!() };
        p
    }

    fn at_equilibrium(p: &IeesgoParams, pmech0: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: 100.0, pref: f64::NAN, delayed: 0.0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    #[test]
    fn init_is_an_equilibrium() {
        let p = params();
        for pm in [0.5, 0.75, 0.9] {
            let (x, inputs, v) = at_equilibrium(&p, pm);
            assert!(v.is_empty(), "{v:?}");
            assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10);
            assert!((p.pmech(&x, &inputs) - pm).abs() < 1e-10);
            assert_eq!(inputs.pref, pm);
        }
        assert_eq!(GovernorParams::Ieesgo(p).model().model_name(), "IEESGO");
    }

    #[test]
    fn speed_drop_moves_the_speed_lag_then_raises_pmech() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.6);
        inputs.speed_dev = -0.01;
        let mut dx = vec![0.0; 5];
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[0] - p.k1 * -0.01 / p.t1).abs() < 1e-12, "{dx:?}");
        assert!(dx[1..].iter().all(|d| *d == 0.0));
        let mut last = 0.0;
        simulate(&p, &mut x, &inputs, 1e-3, 60.0, |_, pm| last = pm);
        // Steady gain K1: PMECH rises by K1·0.01.
        assert!((last - (0.6 + p.k1 * 0.01)).abs() < 1e-6, "{last}");
    }

    #[test]
    fn pref_step_drives_the_steam_inlet() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.6);
        inputs.pref += 0.05;
        let mut dx = vec![0.0; 5];
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[2] - 0.05 / p.t4).abs() < 1e-12);
    }

    #[test]
    fn power_demand_is_clamped_under_a_large_speed_drop() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.9);
        inputs.speed_dev = -5.0; // K1·Δω = −0.5 would ask for 1.4 pu
        let mut max_pm = f64::MIN;
        simulate(&p, &mut x, &inputs, 1e-3, 60.0, |_, pm| max_pm = max_pm.max(pm));
        assert!(max_pm <= p.pmax + 1e-9 && max_pm > p.pmax - 1e-3, "{max_pm}");
    }
}
