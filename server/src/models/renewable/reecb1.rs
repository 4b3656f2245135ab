//! REECB1: renewable electrical control, WECC REEC_B (PV plants; PSS/E Model Library: REECB1; docs/models.md#reecb1).
//! 5 ICONs + 25 CONs.
//!
//! **Network representation**: none of its own. It turns the plant controller's Pref and Qext
//! (or the constants initialisation sets) into the current commands Ipcmd, Iqcmd of the
//! converter model (REGCA1), which is the unit's current source.
//!
//! The parameters, then the states, initialisation and equations (see the doc comment on the
//! `ElectricalControlModel` implementation).

use super::common::ReecCore;
use crate::models::interface::{
    CurrentCommands, DynamicModel, ElectricalControlInputs, ElectricalControlModel, LimitViolation, PlantReferences,
};
use crate::models::params::dyr_params;
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// REECB1: renewable electrical control, type B (WECC REEC_B; PSS/E Model Library: REECB1; docs/models.md#reecb1).
    pub struct Reecb1Params = "REECB1" {
        icons {
            /// bus whose voltage is controlled (0: the unit's terminal; only 0 is supported).
            ireg = "IREG",
            /// 1: constant power factor (Q = P·tan(pfaref)); 0: Q reference Qext.
            pfflag = "PFFLAG",
            /// 1: reactive-power PI ahead of the voltage PI; 0: Qext is the voltage reference.
            vflag = "VFLAG",
            /// 1: closed-loop voltage/reactive control (PIs); 0: Iq = Q/V through the Tiq lag.
            qflag = "QFLAG",
            /// 0: reactive-current priority; 1: active-current priority in the current limiter.
            pqflag = "PQFLAG",
        }
        cons {
            /// voltage below which the unit is in a voltage dip, pu.
            vdip = "Vdip",
            /// voltage above which the unit is in a voltage dip (over-voltage), pu.
            vup = "Vup",
            /// terminal-voltage filter, s.
            trv = "Trv",
            /// voltage-error deadband, low side, pu (≤ 0).
            dbd1 = "dbd1",
            /// voltage-error deadband, high side, pu (≥ 0).
            dbd2 = "dbd2",
            /// reactive-current injection gain during a dip, pu/pu.
            kqv = "Kqv",
            /// dip injection maximum, pu.
            iqh1 = "Iqh1",
            /// dip injection minimum, pu.
            iql1 = "Iql1",
            /// reference voltage of the dip injection, pu (0: the initial terminal voltage).
            vref0 = "Vref0",
            /// electrical-power filter, s.
            tp = "Tp",
            /// reactive-power limit (VFLAG = 1 path), pu.
            qmax = "Qmax",
            qmin = "Qmin",
            /// voltage-command limits, pu.
            vmax = "Vmax",
            vmin = "Vmin",
            /// reactive-power PI gains.
            kqp = "Kqp",
            kqi = "Kqi",
            /// voltage PI gains.
            kvp = "Kvp",
            kvi = "Kvi",
            /// reactive-current lag (QFLAG = 0), s.
            tiq = "Tiq",
            /// Pord rate limits, pu/s.
            dpmax = "dPmax",
            dpmin = "dPmin",
            /// Pord limits, pu.
            pmax = "Pmax",
            pmin = "Pmin",
            /// converter current limit, pu.
            imax = "Imax",
            /// Pord lag, s.
            tpord = "Tpord",
        }
    }
}

impl CheckParams for Reecb1Params {
    /// The shared electrical-control checks ([`ReecCore::check`]).
    fn check(&self) -> Result<(), ParamError> {
        self.core().check(Self::NAME)
    }
}

pub use super::common::REEC_STATES as STATES;

impl Reecb1Params {
    /// The shared REEC equations with this record's data (no VDL tables, no voltage bias).
    pub fn core(&self) -> ReecCore {
        ReecCore {
            pfflag: self.pfflag,
            vflag: self.vflag,
            qflag: self.qflag,
            pqflag: self.pqflag,
            vdip: self.vdip,
            vup: self.vup,
            trv: self.trv,
            dbd1: self.dbd1,
            dbd2: self.dbd2,
            kqv: self.kqv,
            iqh1: self.iqh1,
            iql1: self.iql1,
            vref0: self.vref0,
            tp: self.tp,
            qmax: self.qmax,
            qmin: self.qmin,
            vmax: self.vmax,
            vmin: self.vmin,
            kqp: self.kqp,
            kqi: self.kqi,
            kvp: self.kvp,
            kvi: self.kvi,
            tiq: self.tiq,
            dpmax: self.dpmax,
            dpmin: self.dpmin,
            pmax: self.pmax,
            pmin: self.pmin,
            imax: self.imax,
            tpord: self.tpord,
            vref1: 0.0,
            vdl: None,
        }
    }
}

impl DynamicModel for Reecb1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        self.core().enforce_limits(x);
    }
}

/// REECB1 equations (WECC REEC_B; docs/models.md#reecb1: REECA1's with the differences of type B):
///
/// ```text
/// Vt_filt = 1/(1+sTrv) of |V| ;  Vp = max(Vt_filt, 0.01) ;  Pe_filt = 1/(1+sTp) of PELEC
/// dip     = |V| < Vdip or |V| > Vup                        (unfiltered voltage)
/// Iqinj   = clamp(Kqv·db(Vref0 − Vt_filt; dbd1, dbd2), Iql1, Iqh1) in a dip, else 0
/// Qsel    = Pe_filt·tan(pfaref) (PFFLAG = 1) | Qext (PFFLAG = 0)
/// QFLAG 0:  Iq_q = 1/(1+sTiq) of Qsel/Vp
/// QFLAG 1:  Vcmd = NW-PI(Kqp, Kqi)[Vmin, Vmax] of clamp(Qsel, Qmin, Qmax) − QELEC (VFLAG = 1)
///                | clamp(Qsel, Vmin, Vmax) (VFLAG = 0)
///           Iq_q = NW-PI(Kvp, Kvi)[−Iqmax, Iqmax] of Vcmd − Vt_filt
/// Iqcmd   = clamp(Iq_q + Iqinj, −Iqmax, Iqmax)
/// Pord    = NW lag 1/(1+sTpord) of Pref, [Pmin, Pmax], dPord/dt in [dPmin, dPmax]
/// Ipcmd   = clamp(Pord/Vp, 0, Ipmax)
/// PQFLAG 0: Iqmax = Imax, Ipmax = sqrt(Imax² − Iqcmd²) ;  1: Ipmax = Imax, Iqmax = sqrt(Imax² − Ipcmd²)
/// ```
///
/// In a dip the Tiq lag, both PIs and Pord are frozen (WECC REEC_B; docs/models.md#reecb1; PSID, the only
/// PSS/E-traced implementation, has no dip logic at all, docs/models.md#validation). Vref0 = 0 stands for the
/// initial terminal voltage. The priority axis is evaluated first, so the limiter has no
/// algebraic loop. Time constants of 0 bypass their lags.
///
/// Initialisation from the converter's commands: `Pord = Pref = Ipcmd0·V0`; QFLAG 0: the lag at
/// `Iqcmd0`, `Qext = Iqcmd0·V0`; QFLAG 1: the V-PI integrator at Iqcmd0 and Vcmd = V0 (VFLAG 1:
/// the Q-PI at V0 and `Qext = Q0`; VFLAG 0: `Qext = V0`); PFFLAG 1: `pfaref = atan2(Qsel0, P0)`.
/// Violations reported: "VOLTAGE DIP" (the unit starts in a dip), "PORD", "QSEL" (VFLAG 1),
/// "VCMD" (QFLAG 1), "IPCMD" and "IQCMD" (outside the current limits).
impl ElectricalControlModel for Reecb1Params {
    fn init(
        &self,
        u: &ElectricalControlInputs,
        cmd0: &CurrentCommands,
        x: &mut [f64],
        violations: &mut Vec<LimitViolation>,
    ) -> PlantReferences {
        self.core().init(u, cmd0, x, violations)
    }

    fn commands_and_derivatives(&self, x: &[f64], inputs: &ElectricalControlInputs, dx: &mut [f64]) -> CurrentCommands {
        self.core().evaluate(x, inputs, dx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::renewable::RenewableParams;
    use crate::models::ModelParams;

    const VT: usize = 0;
    const VPI: usize = 3;
    const IQL: usize = 4;
    const PORD: usize = 5;

    /// shared/validation/psse/RENA/ThreeBus_REN_A_DEFAULT_FLAG.dyr.
    const RECORD: &str = "103 'REECB1' 1  0 0 0 0 0  -99.0 99.0 0.02 -0.01 0.01 1.0 1.1 -1.1 0.0 0.0 \
                          0.44 -0.44 1.05 0.9 0.0 0.01 10.0 60.0 0.02 99.0 -99.0 1.2 0.0 1.11 0.02 /";

    fn params() -> Reecb1Params {
        let ModelParams::Renewable(RenewableParams::Reecb1(p)) = parse_one(RECORD) else { panic!("not a REECB1 record") };
        p
    }

    fn inputs() -> ElectricalControlInputs {
        ElectricalControlInputs { vt: 1.015, pelec: 0.4, qelec: 0.0995231, pref: 0.0, qext: 0.0 }
    }

    /// Initialises `p` for the RENA operating point and checks that the commands come back and
    /// every derivative is zero. Returns the states and the inputs with the references set.
    fn check_equilibrium(p: &Reecb1Params) -> (Vec<f64>, ElectricalControlInputs) {
        let mut u = inputs();
        let cmd0 = CurrentCommands { ipcmd: u.pelec / u.vt, iqcmd: u.qelec / u.vt };
        let mut x = vec![f64::NAN; STATES.len()];
        let mut violations = Vec::new();
        let refs = p.init(&u, &cmd0, &mut x, &mut violations);
        assert!(violations.is_empty(), "{violations:?}");
        u.pref = refs.pref;
        u.qext = refs.qext;
        let mut dx = vec![f64::NAN; STATES.len()];
        let cmd = p.commands_and_derivatives(&x, &u, &mut dx);
        assert!((cmd.ipcmd - cmd0.ipcmd).abs() < 1e-14 && (cmd.iqcmd - cmd0.iqcmd).abs() < 1e-14, "{cmd:?} vs {cmd0:?}");
        assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        (x, u)
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((Reecb1Params::ICON_COUNT, Reecb1Params::CON_COUNT), (5, 25));
        assert_eq!((p.vdip, p.trv, p.kvi, p.imax, p.tpord), (-99.0, 0.02, 60.0, 1.11, 0.02));
    }

    #[test]
    fn every_flag_combination_initialises_at_equilibrium() {
        for pfflag in 0..2 {
            for vflag in 0..2 {
                for qflag in 0..2 {
                    for pqflag in 0..2 {
                        let p = Reecb1Params { pfflag, vflag, qflag, pqflag, kqp: 0.5, ..params() };
                        let (_, u) = check_equilibrium(&p);
                        if qflag == 1 && vflag == 0 {
                            assert_eq!(u.qext, u.vt, "Qext is the voltage reference");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn reference_steps_move_the_commands_the_right_way() {
        // QFLAG 0: more Qext raises the Iq lag's target; more Pref raises Pord.
        let p = params();
        let (x, mut u) = check_equilibrium(&p);
        u.qext += 0.1;
        u.pref += 0.1;
        let mut dx = vec![0.0; STATES.len()];
        p.commands_and_derivatives(&x, &u, &mut dx);
        assert!((dx[IQL] - 0.1 / 1.015 / 0.02).abs() < 1e-9, "{dx:?}");
        assert!((dx[PORD] - 0.1 / 0.02).abs() < 1e-9);
        // QFLAG 1, VFLAG 0: a voltage reference above the filtered voltage raises Iq at once
        // (Kvp) and through the integrator (Kvi).
        let p = Reecb1Params { qflag: 1, ..params() };
        let (x, mut u) = check_equilibrium(&p);
        let iq0 = p.commands_and_derivatives(&x, &u, &mut dx).iqcmd;
        u.qext += 0.01;
        let iq = p.commands_and_derivatives(&x, &u, &mut dx).iqcmd;
        assert!((iq - iq0 - p.kvp * 0.01).abs() < 1e-12 && (dx[VPI] - p.kvi * 0.01).abs() < 1e-12);
    }

    #[test]
    fn current_limits_follow_the_priority_flag() {
        // A large command: Q priority keeps Iq at Imax and leaves no room for Ip; P priority
        // the reverse.
        let p = Reecb1Params { qflag: 1, tiq: 0.0, ..params() };
        let (mut x, u) = check_equilibrium(&p);
        x[VPI] = 5.0;
        let mut dx = vec![0.0; STATES.len()];
        let q = p.commands_and_derivatives(&x, &u, &mut dx);
        assert!((q.iqcmd - 1.11).abs() < 1e-12 && q.ipcmd.abs() < 1e-12, "{q:?}");
        let pp = Reecb1Params { pqflag: 1, ..p };
        let c = pp.commands_and_derivatives(&x, &u, &mut dx);
        let ip = 0.4 / 1.015;
        assert!((c.ipcmd - ip).abs() < 1e-12 && (c.iqcmd - (1.11f64 * 1.11 - ip * ip).sqrt()).abs() < 1e-12, "{c:?}");
        // A Pord at its limit does not integrate further up.
        let (mut x, mut u) = check_equilibrium(&params());
        x[PORD] = 1.2;
        u.pref = 2.0;
        params().commands_and_derivatives(&x, &u, &mut dx);
        assert_eq!(dx[PORD], 0.0);
    }

    #[test]
    fn a_voltage_dip_injects_reactive_current_and_freezes_the_integrators() {
        let p = Reecb1Params { vdip: 0.9, vup: 1.1, ..params() };
        let (x, mut u) = check_equilibrium(&p);
        u.vt = 0.5;
        u.pref += 0.1;
        let mut dx = vec![0.0; STATES.len()];
        let before = p.commands_and_derivatives(&x, &inputs_with_refs(&u, 1.015), &mut dx).iqcmd;
        let c = p.commands_and_derivatives(&x, &u, &mut dx);
        // Vt_filt has not moved yet (still V0 = Vref0): the deadbanded error is 0 at t = 0+...
        assert_eq!(c.iqcmd, before);
        assert_eq!((dx[PORD], dx[IQL]), (0.0, 0.0), "frozen in the dip");
        assert!(dx[VT] < 0.0);
        // ...and once the filter has followed, Kqv·(Vref0 − Vt − dbd2) is injected, capped at Iqh1.
        let mut x2 = x.clone();
        x2[VT] = 0.8;
        let c = p.commands_and_derivatives(&x2, &u, &mut dx);
        let expected = x2[IQL] + (1.015f64 - 0.8 - 0.01).min(1.1);
        assert!((c.iqcmd - expected).abs() < 1e-12, "{c:?}");
    }

    fn inputs_with_refs(u: &ElectricalControlInputs, vt: f64) -> ElectricalControlInputs {
        ElectricalControlInputs { vt, ..*u }
    }
}
