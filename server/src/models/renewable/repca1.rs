//! REPCA1: renewable plant controller, WECC REPC_A (PSS/E Model Library: REPCA1; docs/models.md#repca1). 7 ICONs + 27 CONs.
//!
//! **Network representation**: none of its own. It measures the unit's output (or the
//! regulated-bus voltage) and hands the electrical controller (REECA1/REECB1) its Pref and
//! Qext; the converter model (REGCA1) is the unit's current source.
//!
//! The fourth ICON is the measured branch's circuit identifier, written quoted (`'0 '`); the DYR
//! reader reads it as a number. Only the unit's own output is supported as the measurement
//! (FROMBUS = TOBUS = 0), which the engine checks.
//!
//! The parameters, then the states, initialisation and equations (see the doc comment on the
//! `PlantControlModel` implementation).

use faer::c64;

use crate::models::blocks::{deadband, lead_lag, pi_nonwindup};
use crate::models::interface::{check_limit, DynamicModel, LimitViolation, PlantControlInputs, PlantControlModel, PlantReferences};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, CheckParams, ParamError};

dyr_params! {
    /// REPCA1: renewable plant controller, type A (WECC REPC_A; PSS/E Model Library: REPCA1; docs/models.md#repca1).
    pub struct Repca1Params = "REPCA1" {
        icons {
            /// regulated bus (0: the unit's terminal).
            ireg = "IREG",
            /// measured branch, from bus (0: the unit's own output; only 0 is supported).
            brch_from = "FROMBUS",
            /// measured branch, to bus.
            brch_to = "TOBUS",
            /// measured branch, circuit identifier (a quoted string in the DYR).
            brch_ckt = "CKT",
            /// 1: line-drop compensation |Vreg − (Rc + jXc)·I|; 0: reactive droop Vreg + Kc·Q.
            vcflag = "VCFLAG",
            /// 1: voltage control; 0: reactive-power control.
            refflag = "REFFLAG",
            /// 1: active-power/frequency control on; 0: off (Pref constant).
            fflag = "FFLAG",
        }
        cons {
            /// voltage / reactive-power measurement filter, s.
            tfltr = "Tfltr",
            /// V/Q PI gains.
            kp = "Kp",
            ki = "Ki",
            /// lead and lag of the Qext output, s.
            tft = "Tft",
            tfv = "Tfv",
            /// voltage below which the V/Q integrator is frozen, pu.
            vfrz = "Vfrz",
            /// line-drop compensation resistance and reactance, pu.
            rc = "Rc",
            xc = "Xc",
            /// reactive droop gain.
            kc = "Kc",
            /// V/Q error limits, pu.
            emax = "emax",
            emin = "emin",
            /// V/Q error deadband, pu.
            dbd1 = "dbd1",
            dbd2 = "dbd2",
            /// V/Q PI limits (Qext), pu.
            qmax = "Qmax",
            qmin = "Qmin",
            /// active-power PI gains.
            kpg = "Kpg",
            kig = "Kig",
            /// active-power measurement filter, s.
            tp = "Tp",
            /// frequency deadband, pu.
            fdbd1 = "fdbd1",
            fdbd2 = "fdbd2",
            /// active-power error limits, pu.
            femax = "femax",
            femin = "femin",
            /// active-power PI limits, pu.
            pmax = "Pmax",
            pmin = "Pmin",
            /// Pref output lag, s.
            tg = "Tg",
            /// droop for over-frequency (down-regulation) and under-frequency (up-regulation), pu/pu.
            ddn = "Ddn",
            dup = "Dup",
        }
    }
}

impl CheckParams for Repca1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        limits_ordered(m, ("emin", self.emin), ("emax", self.emax))?;
        limits_ordered(m, ("Qmin", self.qmin), ("Qmax", self.qmax))?;
        limits_ordered(m, ("femin", self.femin), ("femax", self.femax))?;
        limits_ordered(m, ("Pmin", self.pmin), ("Pmax", self.pmax))?;
        limits_ordered(m, ("dbd1", self.dbd1), ("dbd2", self.dbd2))?;
        limits_ordered(m, ("fdbd1", self.fdbd1), ("fdbd2", self.fdbd2))?;
        Ok(())
    }
}

/// State names. `vq_ref` and `plant_pref` hold the references initialisation sets (Vref or
/// Qref, and the plant's active-power reference): constant, zero derivatives. `freq_angle` is
/// the bus-frequency estimate's filtered voltage angle (rad).
pub const STATES: &[&str] = &["vq_meas", "vq_pi", "qext_lead_lag", "p_meas", "p_pi", "pref_lag", "vq_ref", "plant_pref", "freq_angle"];
const MEAS: usize = 0;
const QPI: usize = 1;
const LL: usize = 2;
const PMEAS: usize = 3;
const PPI: usize = 4;
const PREF: usize = 5;
const VQREF: usize = 6;
const PLANT: usize = 7;
const FANG: usize = 8;

/// Time constant of the bus-frequency estimate, s: Δf = (θ − θf)/(T·ω0) with θf the lag of the
/// regulated bus's voltage angle θ. (PSS/E computes the bus frequency in its network solution;
/// this filter is gridsim's stand-in, not a PSS/E parameter.)
pub const FREQ_FILTER_S: f64 = 0.02;

/// An angle difference brought into (−π, π] (DERA1's frequency estimate uses it too).
pub(crate) fn wrap(d: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (d + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}
impl Repca1Params {
    /// The quantity the V/Q channel regulates, before its filter: the compensated voltage
    /// (REFFLAG = 1) or the measured reactive power (REFFLAG = 0).
    fn regulated(&self, u: &PlantControlInputs) -> f64 {
        if self.refflag == 1 {
            if self.vcflag == 1 {
                (u.vreg - c64::new(self.rc, self.xc) * u.i).norm()
            } else {
                u.vreg.norm() + self.kc * u.q
            }
        } else {
            u.q
        }
    }

    /// The regulated bus's frequency deviation (pu) and the derivative of the angle filter.
    fn frequency(x: &[f64], u: &PlantControlInputs) -> (f64, f64) {
        let d = wrap(u.vreg.arg() - x[FANG]);
        (d / (FREQ_FILTER_S * u.omega0), d / FREQ_FILTER_S)
    }

    fn lag(x: f64, u: f64, t: f64) -> (f64, f64) {
        if t == 0.0 {
            (u, 0.0)
        } else {
            (x, (u - x) / t)
        }
    }
}

impl DynamicModel for Repca1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        x[QPI] = x[QPI].clamp(self.qmin.min(self.qmax), self.qmax.max(self.qmin));
        if self.fflag == 1 {
            x[PPI] = x[PPI].clamp(self.pmin.min(self.pmax), self.pmax.max(self.pmin));
        }
    }
}

/// REPCA1 equations (WECC REPC_A; PSS/E Model Library: REPCA1; docs/models.md#repca1):
///
/// ```text
/// Vc   = |Vreg − (Rc + jXc)·I| (VCFLAG 1) | |Vreg| + Kc·Q (VCFLAG 0)
/// e    = Vref − 1/(1+sTfltr) of Vc (REFFLAG 1) | Qref − 1/(1+sTfltr) of Q (REFFLAG 0)
/// Qpi  = NW-PI(Kp, Ki)[Qmin, Qmax] of clamp(db(e; dbd1, dbd2), emin, emax),
///        integrator frozen while |Vreg| < Vfrz
/// Qext = (1 + sTft)/(1 + sTfv) of Qpi
/// FFLAG 1: ferr = db(−Δf; fdbd1, fdbd2) ;  Pdroop = Ddn·min(ferr, 0) + Dup·max(ferr, 0)
///          Ppi  = NW-PI(Kpg, Kig)[Pmin, Pmax] of clamp(Plant_pref + Pdroop − 1/(1+sTp) of P, femin, femax)
///          Pref = 1/(1+sTg) of Ppi
/// FFLAG 0: Pref = its initial value
/// ```
///
/// P, Q and I are the unit's own output (pu on MBASE); Δf is the regulated bus's frequency
/// deviation, estimated from its voltage angle θ: `Δf = (θ − θf)/(T·ω0)`, θf = 1/(1+sT) of θ,
/// T = [`FREQ_FILTER_S`] (0 at initialisation). Initialisation from the electrical controller's references:
/// the lead-lag and the V/Q integrator at Qext0 (so e0 = 0: Vref or Qref is the filtered
/// measurement), the P filter and Plant_pref at P0, the P integrator and the Pref lag at Pref0.
/// Violations reported: "QEXT" (outside [Qmin, Qmax]) and, with FFLAG 1, "PREF" (outside
/// [Pmin, Pmax]).
impl PlantControlModel for Repca1Params {
    fn init(&self, u: &PlantControlInputs, refs0: &PlantReferences, x: &mut [f64], violations: &mut Vec<LimitViolation>) {
        let meas = self.regulated(u);
        x[MEAS] = meas;
        x[VQREF] = meas;
        x[QPI] = refs0.qext;
        x[LL] = refs0.qext;
        check_limit(violations, "QEXT", refs0.qext, self.qmin, self.qmax);
        x[PMEAS] = u.p;
        x[PLANT] = u.p;
        x[PPI] = refs0.pref;
        x[PREF] = refs0.pref;
        x[FANG] = u.vreg.arg();
        if self.fflag == 1 {
            check_limit(violations, "PREF", refs0.pref, self.pmin, self.pmax);
        }
    }

    fn references_and_derivatives(&self, x: &[f64], u: &PlantControlInputs, dx: &mut [f64]) -> PlantReferences {
        // Reactive / voltage channel.
        let (meas, dmeas) = Self::lag(x[MEAS], self.regulated(u), self.tfltr);
        dx[MEAS] = dmeas;
        let e = deadband(x[VQREF] - meas, self.dbd1, self.dbd2).clamp(self.emin.min(self.emax), self.emax.max(self.emin));
        let pi = pi_nonwindup(x[QPI], e, self.kp, self.ki, self.qmin, self.qmax);
        dx[QPI] = if u.vreg.norm() < self.vfrz { 0.0 } else { pi.dx };
        let ll = lead_lag(x[LL], pi.y, self.tft, self.tfv);
        dx[LL] = ll.dx;
        dx[VQREF] = 0.0;
        dx[PLANT] = 0.0;
        let (freq_dev, dfang) = Self::frequency(x, u);
        dx[FANG] = dfang;
        // Active power / frequency channel.
        let pref = if self.fflag == 1 {
            let (pm, dpm) = Self::lag(x[PMEAS], u.p, self.tp);
            dx[PMEAS] = dpm;
            let ferr = deadband(-freq_dev, self.fdbd1, self.fdbd2);
            let droop = self.ddn * ferr.min(0.0) + self.dup * ferr.max(0.0);
            let pe = (x[PLANT] + droop - pm).clamp(self.femin.min(self.femax), self.femax.max(self.femin));
            let ppi = pi_nonwindup(x[PPI], pe, self.kpg, self.kig, self.pmin, self.pmax);
            dx[PPI] = ppi.dx;
            let (pref, dpref) = Self::lag(x[PREF], ppi.y, self.tg);
            dx[PREF] = dpref;
            pref
        } else {
            dx[PMEAS] = 0.0;
            dx[PPI] = 0.0;
            dx[PREF] = 0.0;
            x[PREF]
        };
        PlantReferences { pref, qext: ll.y }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::renewable::RenewableParams;
    use crate::models::ModelParams;

    /// shared/validation/psse/RENA/ThreeBus_REN_A_FREQ_FLAG.dyr (FFLAG = 1).
    const RECORD: &str = "103 'REPCA1' 1  0 0 0 '0 ' 0 0 1  0.02 18.0 5.0 0.0 0.05 0.0 0.0 0.0 0.0 0.1 -0.1 -0.01 0.01 \
                          0.43 -0.43 1.0 0.05 0.25 -0.01 0.01 99.0 -99.0 1.2 0.0 0.1 0.0 0.0 /";

    fn params() -> Repca1Params {
        let ModelParams::Renewable(RenewableParams::Repca1(p)) = parse_one(RECORD) else { panic!("not a REPCA1 record") };
        p
    }

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;

    fn inputs() -> PlantControlInputs {
        let vreg = c64::from_polar(1.015, 0.005);
        let s = c64::new(0.4, 0.0995231);
        PlantControlInputs { vreg, i: (s / vreg).conj(), p: s.re, q: s.im, omega0: OMEGA0 }
    }

    fn check_equilibrium(p: &Repca1Params) -> Vec<f64> {
        let refs0 = PlantReferences { pref: 0.4, qext: 0.0995231 };
        let mut x = vec![f64::NAN; STATES.len()];
        let mut violations = Vec::new();
        p.init(&inputs(), &refs0, &mut x, &mut violations);
        assert!(violations.is_empty(), "{violations:?}");
        let mut dx = vec![f64::NAN; STATES.len()];
        let refs = p.references_and_derivatives(&x, &inputs(), &mut dx);
        assert!((refs.pref - refs0.pref).abs() < 1e-15 && (refs.qext - refs0.qext).abs() < 1e-15, "{refs:?}");
        assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        x
    }

    #[test]
    fn parses_a_real_record_with_a_quoted_circuit() {
        let p = params();
        assert_eq!((Repca1Params::ICON_COUNT, Repca1Params::CON_COUNT), (7, 27));
        assert_eq!((p.brch_ckt, p.fflag, p.kp, p.tg, p.dup), (0, 1, 18.0, 0.1, 0.0));
    }

    #[test]
    fn every_flag_combination_initialises_at_equilibrium() {
        for vcflag in 0..2 {
            for refflag in 0..2 {
                for fflag in 0..2 {
                    check_equilibrium(&Repca1Params { vcflag, refflag, fflag, rc: 0.01, xc: 0.05, kc: 0.02, ..params() });
                }
            }
        }
    }

    #[test]
    fn deadband_and_limits_shape_the_reactive_channel() {
        // Voltage control: a drop of 5 mV in the filtered voltage is inside dbd = ±10 mV...
        let p = Repca1Params { refflag: 1, ..params() };
        let mut x = check_equilibrium(&p);
        let mut dx = vec![0.0; STATES.len()];
        x[MEAS] -= 0.005;
        let q0 = p.references_and_derivatives(&x, &inputs(), &mut dx).qext;
        assert_eq!(dx[QPI], 0.0);
        // ...30 mV is 20 mV outside it: the PI moves by Kp·0.02 at once and integrates Ki·0.02.
        x[MEAS] -= 0.025;
        p.references_and_derivatives(&x, &inputs(), &mut dx);
        assert!((dx[QPI] - 5.0 * 0.02).abs() < 1e-12, "{dx:?}");
        // The output leads through Tft = 0 / Tfv = 0.05: Qext has not moved yet.
        let q = p.references_and_derivatives(&x, &inputs(), &mut dx).qext;
        assert!((q - q0).abs() < 1e-15 && dx[LL] > 0.0);
        // An error beyond emax is clamped; the PI output stays in [Qmin, Qmax].
        x[MEAS] -= 1.0;
        x[QPI] = 0.43;
        p.references_and_derivatives(&x, &inputs(), &mut dx);
        assert_eq!(dx[QPI], 0.0);
        // Vfrz: below it the integrator is frozen.
        let frozen = Repca1Params { vfrz: 1.1, ..p };
        x[QPI] = 0.1;
        frozen.references_and_derivatives(&x, &inputs(), &mut dx);
        assert_eq!(dx[QPI], 0.0);
    }

    #[test]
    fn frequency_droop_acts_outside_the_deadband_with_the_right_sign() {
        let p = Repca1Params { ddn: 20.0, dup: 10.0, ..params() };
        let x0 = check_equilibrium(&p);
        let mut dx = vec![0.0; STATES.len()];
        // The bus angle has run ahead of its filtered value as at a frequency deviation of Δf:
        // θ − θf = Δf·T·ω0.
        let at = |df: f64| {
            let mut x = x0.clone();
            x[FANG] = inputs().vreg.arg() - df * FREQ_FILTER_S * OMEGA0;
            x
        };
        // Under-frequency by 0.02 pu (0.01 beyond fdbd): Dup·0.01 more power.
        p.references_and_derivatives(&at(-0.02), &inputs(), &mut dx);
        assert!((dx[PPI] - 0.05 * 10.0 * 0.01).abs() < 1e-12, "{dx:?}");
        assert!((dx[FANG] + 0.02 * OMEGA0).abs() < 1e-9, "the filter follows the angle");
        // Over-frequency: Ddn·0.01 less.
        p.references_and_derivatives(&at(0.02), &inputs(), &mut dx);
        assert!((dx[PPI] + 0.05 * 20.0 * 0.01).abs() < 1e-12, "{dx:?}");
        // Across the ±π cut of the angle the estimate is the same.
        let mut x = at(0.02);
        x[FANG] += 2.0 * std::f64::consts::PI;
        p.references_and_derivatives(&x, &inputs(), &mut dx);
        assert!((dx[PPI] + 0.05 * 20.0 * 0.01).abs() < 1e-12, "{dx:?}");
        let u = inputs();
        // FFLAG 0: Pref stays at its initial value whatever happens.
        let off = Repca1Params { fflag: 0, ..p };
        let x = check_equilibrium(&off);
        let r = off.references_and_derivatives(&x, &PlantControlInputs { p: 0.2, ..u }, &mut dx);
        assert_eq!((r.pref, dx[PPI], dx[PREF]), (0.4, 0.0, 0.0));
    }
}
