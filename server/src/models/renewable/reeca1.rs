//! REECA1: renewable electrical control, WECC REEC_A (wind and general; PSS/E Model Library: REECA1; docs/models.md#reeca1).
//! 6 ICONs + 45 CONs.
//!
//! **Network representation**: none of its own. It turns the plant controller's Pref and Qext
//! (or the constants initialisation sets) into the current commands Ipcmd, Iqcmd of the
//! converter model (REGCA1), which is the unit's current source.
//!
//! The equations are REECB1's ([`super::common::ReecCore`]) plus the voltage-dependent current
//! limits VDL1/VDL2 and the voltage bias Vref1 of the VFLAG = 0 path. Not supported yet (the
//! engine refuses such a record, [`Reeca1Params::unsupported`]): the post-dip timers Thld and
//! Thld2 (with Iqfrz), which need a timer outside the state equations. PFLAG multiplies Pref
//! by the drive-train speed, which is 1 without a drive-train model.
//!
//! The parameters, then the states, initialisation and equations (see the doc comment on the
//! `ElectricalControlModel` implementation).

use super::common::{ReecCore, VdlTable};
use crate::models::interface::{
    CurrentCommands, DynamicModel, ElectricalControlInputs, ElectricalControlModel, LimitViolation, PlantReferences,
};
use crate::models::params::dyr_params;
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// REECA1: renewable electrical control, type A (WECC REEC_A; PSS/E Model Library: REECA1; docs/models.md#reeca1).
    pub struct Reeca1Params = "REECA1" {
        icons {
            /// bus whose voltage is controlled (0: the unit's terminal; only 0 is supported).
            ireg = "IREG",
            /// 1: constant power factor (Q = P·tan(pfaref)); 0: Q reference Qext.
            pfflag = "PFFLAG",
            /// 1: reactive-power PI ahead of the voltage PI; 0: Vref1 + Qext is the voltage reference.
            vflag = "VFLAG",
            /// 1: closed-loop voltage/reactive control (PIs); 0: Iq = Q/V through the Tiq lag.
            qflag = "QFLAG",
            /// 1: Pref multiplied by the drive-train speed (1 without a drive-train model).
            pflag = "PFLAG",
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
            /// reactive current held after a dip (with Thld > 0), pu.
            iqfrz = "Iqfrz",
            /// time Iqfrz is held after a dip, s (only 0 is supported).
            thld = "Thld",
            /// time the active-current limit is held after a dip, s (only 0 is supported).
            thld2 = "Thld2",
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
            /// voltage bias of the VFLAG = 0 path, pu.
            vref1 = "Vref1",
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
            /// VDL1: reactive-current limit against filtered voltage, four (V, I) points.
            vq1 = "Vq1",
            iq1 = "Iq1",
            vq2 = "Vq2",
            iq2 = "Iq2",
            vq3 = "Vq3",
            iq3 = "Iq3",
            vq4 = "Vq4",
            iq4 = "Iq4",
            /// VDL2: active-current limit against filtered voltage, four (V, I) points.
            vp1 = "Vp1",
            ip1 = "Ip1",
            vp2 = "Vp2",
            ip2 = "Ip2",
            vp3 = "Vp3",
            ip3 = "Ip3",
            vp4 = "Vp4",
            ip4 = "Ip4",
        }
    }
}

impl CheckParams for Reeca1Params {
    /// The shared electrical-control checks ([`ReecCore::check`]).
    fn check(&self) -> Result<(), ParamError> {
        self.core().check(Self::NAME)
    }
}

pub use super::common::REEC_STATES as STATES;

impl Reeca1Params {
    /// Why the engine cannot run this record yet, if it cannot.
    pub fn unsupported(&self) -> Option<&'static str> {
        (self.thld != 0.0 || self.thld2 != 0.0).then_some("the post-dip timers Thld and Thld2 are not supported yet; set them to 0")
    }

    /// The shared REEC equations with this record's data.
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
            vref1: self.vref1,
            vdl: Some((
                VdlTable::new([(self.vq1, self.iq1), (self.vq2, self.iq2), (self.vq3, self.iq3), (self.vq4, self.iq4)]),
                VdlTable::new([(self.vp1, self.ip1), (self.vp2, self.ip2), (self.vp3, self.ip3), (self.vp4, self.ip4)]),
            )),
        }
    }
}

impl DynamicModel for Reeca1Params {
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

/// REECA1 equations (WECC REEC_A; PSS/E Model Library: REECA1; docs/models.md#reeca1): REECB1's (see [`super::reecb1`]) with
///
/// ```text
/// QFLAG 1, VFLAG 0:  Vcmd = clamp(Vref1 + Qsel, Vmin, Vmax)
/// PQFLAG 0: Iqmax = min(VDL1(Vt_filt), Imax),  Ipmax = min(VDL2(Vt_filt), sqrt(Imax² − Iqcmd²))
/// PQFLAG 1: Ipmax = min(VDL2(Vt_filt), Imax),  Iqmax = min(VDL1(Vt_filt), sqrt(Imax² − Ipcmd²))
/// ```
///
/// The VDL tables are piecewise linear through their points while the voltages increase
/// (points after that, usually left at 0, are dropped; ANDES instead disables a table whose
/// points are not increasing) and constant beyond the end points. With Thld = 0 the dip
/// injection is Iqv during the dip and 0 after it, as in REECB1. Initialisation as REECB1's,
/// with `Qext = V0 − Vref1` on the QFLAG 1, VFLAG 0 path.
impl ElectricalControlModel for Reeca1Params {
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

    /// GridPACK's `case9_REGCA1_REECA1_REPCA1.dyr` record (its VDL tables are (−1, 1), (2, 1)
    /// and unused zeros).
    const RECORD: &str = "3 'REECA1' '1 ' 0 0 1 0 0 0  -99 99 0.02 0.0 0.0  0.0 1.1 -1.0 0.0 0.0  0.0 0.0 0.05 0.44 -0.44 \
                          1.05 0.9 0.0 0.01 10  60 0 0.02 99 -99  1 0 1.11 0.02 -1  1 2 1 0 0  0 0 -1 1 2  1 0 0 0 0 /";

    fn params() -> Reeca1Params {
        let ModelParams::Renewable(RenewableParams::Reeca1(p)) = parse_one(RECORD) else { panic!("not a REECA1 record") };
        p
    }

    fn check_equilibrium(p: &Reeca1Params, u: &ElectricalControlInputs) -> (Vec<f64>, ElectricalControlInputs) {
        let mut u = *u;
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
        assert_eq!((Reeca1Params::ICON_COUNT, Reeca1Params::CON_COUNT), (6, 45));
        assert_eq!((p.vflag, p.tp, p.kvi, p.imax, p.vq1, p.ip2), (1, 0.05, 60.0, 1.11, -1.0, 1.0));
        assert_eq!(p.unsupported(), None);
        assert!(Reeca1Params { thld: 0.1, ..p }.unsupported().is_some());
    }

    #[test]
    fn every_flag_combination_initialises_at_equilibrium() {
        let u = ElectricalControlInputs { vt: 1.0, pelec: 0.6, qelec: 0.1, pref: 0.0, qext: 0.0 };
        for pfflag in 0..2 {
            for vflag in 0..2 {
                for qflag in 0..2 {
                    for pqflag in 0..2 {
                        let p = Reeca1Params { pfflag, vflag, qflag, pqflag, kqp: 0.5, vref1: 0.02, ..params() };
                        let (_, u) = check_equilibrium(&p, &u);
                        if qflag == 1 && vflag == 0 {
                            assert!((u.qext - (1.0 - 0.02)).abs() < 1e-15, "Vref1 + Qext is the voltage reference");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn vdl_tables_limit_the_currents() {
        // VDL1 = 1 (below Imax = 1.11): with Q priority a large Iq demand stops at 1, and the
        // active current gets sqrt(Imax² − 1).
        let p = Reeca1Params { qflag: 1, vflag: 0, ..params() };
        let u = ElectricalControlInputs { vt: 1.0, pelec: 0.6, qelec: 0.1, pref: 0.0, qext: 0.0 };
        let (mut x, u) = check_equilibrium(&p, &u);
        x[3] = 5.0; // V-PI integrator far above its limit
        let mut dx = vec![0.0; STATES.len()];
        let c = p.commands_and_derivatives(&x, &u, &mut dx);
        assert!((c.iqcmd - 1.0).abs() < 1e-12, "{c:?}");
        assert!((c.ipcmd - 0.6f64.min((1.11f64 * 1.11 - 1.0).sqrt())).abs() < 1e-12, "{c:?}");
        // A VDL2 that falls with voltage caps Ip at low voltage.
        let p = Reeca1Params { vp1: 0.5, ip1: 0.2, vp2: 1.0, ip2: 1.1, vp3: 0.0, ..params() };
        let (mut x, u) = check_equilibrium(&p, &u);
        x[0] = 0.6; // filtered voltage
        let c = p.commands_and_derivatives(&x, &u, &mut dx);
        assert!((c.ipcmd - (0.2 + 0.9 * 0.1 / 0.5)).abs() < 1e-12, "{c:?}");
    }
}
