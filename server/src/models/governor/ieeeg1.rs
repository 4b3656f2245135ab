//! IEEEG1: IEEE type 1 speed governor, steam turbine with up to four stages and two shafts
//! (IEEE 1973 working-group report; PSS/E Model Library: IEEEG1; docs/models.md#ieeeg1). 2 ICONs + 20 CONs; powers are pu on MBASE.
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use super::rate_limited_integrator;
use crate::models::blocks::{lag, lead_lag, limit, BlockOut};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// IEEEG1: IEEE type 1 speed governor, steam turbine with up to four stages and two shafts
    /// (IEEE 1973 working-group report; PSS/E Model Library: IEEEG1; docs/models.md#ieeeg1). 2 ICONs + 20 CONs; powers are pu on MBASE.
    pub struct Ieeeg1Params = "IEEEG1" {
        icons {
            /// bus of the low-pressure (second shaft) machine, 0 = single shaft.
            jbus = "JBUS",
            /// machine id of the low-pressure machine, 0 if none.
            m = "M",
        }
        cons {
            /// governor gain (reciprocal of droop), pu.
            k = "K",
            /// governor lag time constant, s.
            t1 = "T1",
            /// governor lead time constant, s.
            t2 = "T2",
            /// valve positioner time constant, s (> 0).
            t3 = "T3",
            /// maximum valve opening rate, pu/s.
            uo = "UO",
            /// maximum valve closing rate, pu/s (< 0).
            uc = "UC",
            /// maximum valve opening, pu on MBASE.
            pmax = "PMAX",
            /// minimum valve opening, pu on MBASE.
            pmin = "PMIN",
            /// stage 1 (steam chest) time constant, s.
            t4 = "T4",
            /// stage 1 fraction to the high-pressure shaft.
            k1 = "K1",
            /// stage 1 fraction to the low-pressure shaft.
            k2 = "K2",
            /// stage 2 time constant, s.
            t5 = "T5",
            /// stage 2 fraction to the high-pressure shaft.
            k3 = "K3",
            /// stage 2 fraction to the low-pressure shaft.
            k4 = "K4",
            /// stage 3 time constant, s.
            t6 = "T6",
            /// stage 3 fraction to the high-pressure shaft.
            k5 = "K5",
            /// stage 3 fraction to the low-pressure shaft.
            k6 = "K6",
            /// stage 4 time constant, s.
            t7 = "T7",
            /// stage 4 fraction to the high-pressure shaft.
            k7 = "K7",
            /// stage 4 fraction to the low-pressure shaft.
            k8 = "K8",
        }
    }
}

impl CheckParams for Ieeeg1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "T3", self.t3, "the valve rate is the error over T3")?;
        limits_ordered(m, ("UC", self.uc), ("UO", self.uo))?;
        limits_ordered(m, ("PMIN", self.pmin), ("PMAX", self.pmax))?;
        Ok(())
    }
}

/// IEEEG1 equations (IEEE 1973 working-group report; PSS/E Model Library: IEEEG1; docs/models.md#ieeeg1;
/// [O], [A], [S] agree on the structure, no PSS/E trace).
///
/// Block diagram, in words:
///
/// ```text
/// Δω ─► K·(1+sT2)/(1+sT1) ─► u
/// (Pref − u − GV)/T3 ─► rate limit [UC, UO] ─► ∫ ─► GV (valve), position limits [PMIN, PMAX]
/// GV ─► 1/(1+sT4) ─► y4 ─► 1/(1+sT5) ─► y5 ─► 1/(1+sT6) ─► y6 ─► 1/(1+sT7) ─► y7
/// PMECH = K1·y4 + K3·y5 + K5·y6 + K7·y7          (high-pressure shaft, this machine)
/// ```
///
/// * The valve is a **rate- and position-limited non-windup integrator**: |dGV/dt| within
///   [UC, UO], GV held inside [PMIN, PMAX] (`enforce_limits` clamps it) and leaving a limit as
///   soon as the input turns back. The other blocks have no limits.
/// * `pref` is the valve-position reference **P0** (pu on MBASE): at steady state GV = Pref.
/// * Decision (docs/models.md#ieeeg1): K1…K8 are used **as given**, not normalised by their sum. Hence
///   GV0 = PMECH0/(K1 + K3 + K5 + K7) (PMECH0 itself when that sum is 0, with PMECH then 0 —
///   reported as a violation of "K1+K3+K5+K7").
/// * Decision: only the high-pressure output (odd K) reaches this machine, whatever JBUS is,
///   as in [A] and [S]. The low-pressure output K2·y4 + K4·y5 + K6·y6 + K8·y7 would drive the
///   machine at (JBUS, M); the governor interface has one PMECH output, so a cross-compound
///   unit (JBUS ≠ 0, not in ACTIVSg2000) is not supported: its LP machine keeps PMECH0.
/// * T1, T4…T7 = 0 bypass their blocks (docs/models.md#zero-time-constants); T3 must be positive (T3 = 0 is treated as a
///   valve that moves at its rate limits).
/// * Initial violation reported: "GV" (GV0 outside [PMIN, PMAX]; 12 in-service ACTIVSg2000 units
///   start this way, docs/models.md#ieeeg1). `init` does not move the state; the position limit acts from the
///   first step (the output is the clamped GV), so such a unit does not start flat.
impl DynamicModel for Ieeeg1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE.with(GV, self.pmin, self.pmax))
    }
}

/// States of IEEEG1, in slice order.
pub const STATES: &[&str] = &["speed_leadlag", "valve_position", "stage1", "stage2", "stage3", "stage4"];
const XLL: usize = 0;
const GV: usize = 1;
const Y4: usize = 2;

impl Ieeeg1Params {
    fn hp_fraction(&self) -> f64 {
        self.k1 + self.k3 + self.k5 + self.k7
    }

    /// Blocks in state order.
    fn blocks(&self, x: &[f64], inputs: &GovernorInputs) -> [BlockOut; 6] {
        let ll = lead_lag(x[XLL], inputs.speed_dev, self.t2, self.t1);
        let u = self.k * ll.y;
        let gv_out = limit(x[GV], self.pmin, self.pmax);
        let err = inputs.pref - u - gv_out;
        let rate = if self.t3 != 0.0 {
            err / self.t3
        } else if err == 0.0 {
            0.0
        } else {
            err.signum() * f64::INFINITY
        };
        let gv = rate_limited_integrator(x[GV], rate, self.uc, self.uo, self.pmin, self.pmax);
        let y4 = lag(x[Y4], gv.y, 1.0, self.t4);
        let y5 = lag(x[Y4 + 1], y4.y, 1.0, self.t5);
        let y6 = lag(x[Y4 + 2], y5.y, 1.0, self.t6);
        let y7 = lag(x[Y4 + 3], y6.y, 1.0, self.t7);
        [ll, gv, y4, y5, y6, y7]
    }
}

impl GovernorModel for Ieeeg1Params {
    fn init(&self, pmech0: f64, _inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let ksum = self.hp_fraction();
        let gv0 = if ksum != 0.0 {
            pmech0 / ksum
        } else {
            violations.push(LimitViolation {
                quantity: "K1+K3+K5+K7",
                value: ksum,
                low: f64::MIN_POSITIVE,
                high: f64::INFINITY,
                low_from: None,
                high_from: None,
            });
            pmech0
        };
        x[XLL] = 0.0;
        x[GV..].fill(gv0);
        check_limit_fields(violations, "GV", gv0, (self.pmin, Some(LimitField::of("pmin"))), (self.pmax, Some(LimitField::of("pmax"))));
        gv0
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        let [_, _, y4, y5, y6, y7] = self.blocks(x, inputs);
        self.k1 * y4.y + self.k3 * y5.y + self.k5 * y6.y + self.k7 * y7.y
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        for (d, b) in dx.iter_mut().zip(self.blocks(x, inputs)) {
            *d = b.dx;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{GovernorParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str =
        r#"  2056 'IEEEG1' 1 0 0  20  0.2511  0  0.2  2  -2  1.1911  0  0.4242  1  0  8.5669  0.3471  0  0.5  0.3093  0  0  0  0  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Governor(GovernorParams::Ieeeg1(p)) = parse_one(RECORD) else {
            panic!("not a IEEEG1 record");
        };
        assert_eq!(p.jbus, 0);
        assert_eq!(p.m, 0);
        assert_eq!(p.k, 20.0);
        assert_eq!(p.t1, 0.2511);
        assert_eq!(p.uc, -2.0);
        assert_eq!(p.pmax, 1.1911);
        assert_eq!(p.t5, 8.5669);
        assert_eq!(p.k5, 0.3093);
        assert_eq!(p.k8, 0.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Ieeeg1Params::ICON_COUNT, Ieeeg1Params::CON_COUNT), (2, 20));
        for n in [Ieeeg1Params::VALUE_COUNT - 1, Ieeeg1Params::VALUE_COUNT + 1] {
            let e = Ieeeg1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::interface::{GovernorInputs, GovernorModel};

    fn params() -> Ieeeg1Params {
        let ModelParams::Governor(GovernorParams::Ieeeg1(p)) = parse_one(RECORD) else { unreachable!() };
        p
    }

    fn at_equilibrium(p: &Ieeeg1Params, pmech0: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: 100.0, pref: f64::NAN, delayed: 0.0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    #[test]
    fn init_is_an_equilibrium_with_k_as_given() {
        let p = params();
        let ksum = p.k1 + p.k3 + p.k5 + p.k7; // 1.6564 in this record: not normalised
        for pm in [0.5, 0.9, 1.5] {
            let (x, inputs, v) = at_equilibrium(&p, pm);
            assert!(v.is_empty(), "{v:?}");
            assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10);
            assert!((p.pmech(&x, &inputs) - pm).abs() < 1e-10);
            assert!((inputs.pref - pm / ksum).abs() < 1e-15);
        }
        assert_eq!(GovernorParams::Ieeeg1(p).model().model_name(), "IEEEG1");
    }

    #[test]
    fn speed_drop_drives_the_governor_lag_then_opens_the_valve() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.8);
        inputs.speed_dev = -0.01;
        let mut dx = vec![0.0; 6];
        p.derivatives(&x, &inputs, &mut dx);
        // T2 = 0: a pure lag K/(1+sT1); the valve does not move until the lag does.
        assert!((dx[0] - -0.01 / p.t1).abs() < 1e-12, "{dx:?}");
        assert!(dx[1..].iter().all(|d| *d == 0.0), "{dx:?}");
        let mut x = x;
        let gv0 = x[1];
        simulate(&p, &mut x, &inputs, 1e-3, 1.0, |_, _| ());
        assert!(x[1] > gv0);
        // Settles at GV0 + K·0.01 (droop 1/K).
        simulate(&p, &mut x, &inputs, 1e-3, 20.0, |_, _| ());
        assert!((x[1] - (gv0 + p.k * 0.01)).abs() < 1e-6, "{x:?}");
    }

    #[test]
    fn pref_step_opens_the_valve_at_the_servo_rate_then_at_uo() {
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.8);
        let mut dx = vec![0.0; 6];
        inputs.pref += 0.05;
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[1] - 0.05 / p.t3).abs() < 1e-12);
        inputs.pref += 1.0; // asks for 5.25 pu/s
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[1] - p.uo).abs() < 1e-12);
        inputs.pref -= 3.0;
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[1] - p.uc).abs() < 1e-12);
    }

    #[test]
    fn valve_stays_inside_its_limits_under_a_large_speed_drop() {
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 1.5);
        inputs.speed_dev = -0.05;
        let mut max_gv = f64::MIN;
        simulate(&p, &mut x, &inputs, 1e-3, 20.0, |x, _| max_gv = max_gv.max(x[1]));
        assert!(max_gv <= p.pmax + 1e-12 && max_gv > p.pmax - 1e-6, "{max_gv}");
        // ... and it comes off PMAX at once when the speed recovers.
        inputs.speed_dev = 0.0;
        let mut dx = vec![0.0; 6];
        p.derivatives(&x, &inputs, &mut dx);
        assert!(dx[0] > 0.0);
        simulate(&p, &mut x, &inputs, 1e-3, 2.0, |_, _| ());
        assert!(x[1] < p.pmax);
    }

    #[test]
    fn valve_above_pmax_at_init_is_reported_not_moved() {
        // ACTIVSg2000 bus 2057 (shipped ACTIVSg2000.dyr): PMECH0 = 0.664, ΣK = 0.341, PMAX = 0.52.
        let p = Ieeeg1Params { k1: 0.341, k3: 0.0, k5: 0.0, pmax: 0.52, ..params() };
        let (x, _, v) = at_equilibrium(&p, 0.664);
        assert!((x[1] - 0.664 / 0.341).abs() < 1e-12);
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].quantity, v[0].high), ("GV", 0.52));
        // Tied to the PMAX parameter, for the "widen the limit" policy.
        assert_eq!(v[0].high_from, Some(crate::models::interface::LimitField::of("pmax")));
        assert!(Ieeeg1Params::FIELD_NAMES.contains(&"pmax"));
    }
}
