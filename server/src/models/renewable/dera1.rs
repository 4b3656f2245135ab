//! DERA1: aggregated distributed energy resources, WECC DER_A (psse-models-2.md §14).
//! 6 ICONs + 41 CONs, in the order of PowerSystems.jl's PSS/E parser (not checked against PSS/E's
//! own documentation, MANIFEST.md).
//!
//! **Network representation**: a current source, like REGCA1 (the converter family): the unit
//! injects `I = (Ip − j·Iq)·V/|V|` (pu on MBASE) with no source admittance; the RAW's ZSORCE is
//! not used. The model is its own electrical control: it takes no current commands.
//!
//! Not supported yet (the engine refuses such a record, [`Dera1Params::unsupported`]): voltage
//! and frequency tripping (VTRIPFLAG, FTRIPFLAG = 1), whose timer logic no source implements
//! (§14.2); the trip multiplier is 1.
//!
//! The parameters, then the states, initialisation and equations (see the doc comment on the
//! `ConverterModel` implementation).

use faer::c64;

use crate::models::blocks::{deadband, pi_nonwindup};
use crate::models::interface::{check_limit, ConverterModel, CurrentCommands, DynamicModel, LimitViolation};
use crate::models::params::dyr_params;

dyr_params! {
    /// DERA1: aggregated distributed energy resources, DER_A (psse-models-2.md §14).
    pub struct Dera1Params = "DERA1" {
        icons {
            /// 1: constant power factor; 0: constant reactive power.
            pfflag = "PfFlag",
            /// 1: active-power frequency response on.
            freqflag = "FreqFlag",
            /// 0: reactive-current priority; 1: active-current priority.
            pqflag = "PQFlag",
            /// 1: generator (Ipmin = 0); 0: storage (Ipmin = −Ipmax).
            genflag = "GenFlag",
            /// 1: voltage tripping on (not supported yet).
            vtripflag = "VtripFlag",
            /// 1: frequency tripping on (not supported yet).
            ftripflag = "FtripFlag",
        }
        cons {
            /// voltage measurement filter, s.
            trv = "Trv",
            /// frequency measurement filter, s.
            trf = "Trf",
            /// voltage deadband of the reactive injection, pu.
            dbd1 = "dbd1",
            dbd2 = "dbd2",
            /// reactive-current injection gain, pu/pu.
            kqv = "Kqv",
            /// reference voltage of the injection, pu (0: the initial voltage).
            vref0 = "Vref0",
            /// active-power measurement filter, s.
            tp = "Tp",
            /// reactive-current reference lag, s.
            tiq = "Tiq",
            /// droop for over-frequency (down) and under-frequency (up), pu/pu.
            ddn = "Ddn",
            dup = "Dup",
            /// frequency deadband, pu.
            fdbd1 = "fdbd1",
            fdbd2 = "fdbd2",
            /// active-power error limits, pu.
            femax = "femax",
            femin = "femin",
            /// active-power limits, pu.
            pmax = "Pmax",
            pmin = "Pmin",
            /// Pord rate limits, pu/s.
            dpmax = "dPmax",
            dpmin = "dPmin",
            /// Pord lag, s.
            tpord = "Tpord",
            /// active-power PI gains.
            kpg = "Kpg",
            kig = "Kig",
            /// current limit, pu.
            imax = "Imax",
            /// voltage-trip break points and timers (tripping not supported yet).
            vl0 = "vl0",
            vl1 = "vl1",
            vh0 = "vh0",
            vh1 = "vh1",
            tvl0 = "tvl0",
            tvl1 = "tvl1",
            tvh0 = "tvh0",
            tvh1 = "tvh1",
            /// fraction that reconnects after a voltage trip.
            vrfrac = "Vrfrac",
            /// frequency-trip points (Hz) and timers (s) (tripping not supported yet).
            fl = "fl",
            fh = "fh",
            tfl = "tfl",
            tfh = "tfh",
            /// converter current lag, s (> 0).
            tg = "Tg",
            /// active-current up-ramp limit, pu/s.
            rrpwr = "rrpwr",
            /// trip-multiplier lag, s.
            tv = "Tv",
            /// voltage below which frequency tripping is inhibited, pu.
            vpr = "Vpr",
            /// limits of the Kqv injection, pu.
            iqh1 = "Iqh1",
            iql1 = "Iql1",
        }
    }
}

/// State names. `pref`, `q_ref` (Qref, or the power-factor angle with PfFlag = 1) and `vref0`
/// hold what initialisation sets: constant, zero derivatives.
pub const STATES: &[&str] = &["vmeas", "fmeas", "pmeas", "iq_ref", "iq", "ip", "mult", "p_pi", "pord", "pref", "q_ref", "vref0"];
const VM: usize = 0;
const FM: usize = 1;
const PM: usize = 2;
const IQREF: usize = 3;
const IQ: usize = 4;
const IP: usize = 5;
const MULT: usize = 6;
const PPI: usize = 7;
const PORD: usize = 8;
const PREF: usize = 9;
const QREF: usize = 10;
const VREF0: usize = 11;

fn ordered(a: f64, b: f64) -> (f64, f64) {
    (a.min(b), a.max(b))
}

fn lag(x: f64, u: f64, t: f64) -> (f64, f64) {
    if t == 0.0 {
        (u, 0.0)
    } else {
        (x, (u - x) / t)
    }
}

impl Dera1Params {
    /// Why the engine cannot run this record yet, if it cannot.
    pub fn unsupported(&self) -> Option<&'static str> {
        (self.vtripflag != 0 || self.ftripflag != 0).then_some("voltage and frequency tripping (VtripFlag, FtripFlag) are not supported yet; set them to 0")
    }

    /// The Kqv injection at filtered voltage `vmeas`.
    fn iqv(&self, vref0: f64, vmeas: f64) -> f64 {
        let (lo, hi) = ordered(self.iql1, self.iqh1);
        (self.kqv * deadband(vref0 - vmeas, self.dbd1, self.dbd2)).clamp(lo, hi)
    }

    /// The current commands at state `x` and terminal voltage `vm`, with the derivatives of the
    /// control states (everything but Ip and Iq) into `dx`.
    fn commands(&self, x: &[f64], vm: f64, pelec: f64, dx: &mut [f64]) -> CurrentCommands {
        let (vmeas, dvm) = lag(x[VM], vm, self.trv);
        dx[VM] = dvm;
        // Bus frequency is not estimated here: Fmeas follows 1 pu.
        let (fmeas, dfm) = lag(x[FM], 1.0, self.trf);
        dx[FM] = dfm;
        let (pmeas, dpm) = lag(x[PM], pelec, self.tp);
        dx[PM] = dpm;
        let vp = vmeas.max(0.01);
        // Reactive.
        let qcmd = if self.pfflag == 1 { pmeas * x[QREF].tan() } else { x[QREF] };
        let (iq_ref, diqref) = lag(x[IQREF], qcmd / vp, self.tiq);
        dx[IQREF] = diqref;
        let iqv = self.iqv(x[VREF0], vmeas);
        // Active.
        let (pmin, pmax) = ordered(self.pmin, self.pmax);
        let pord = if self.freqflag == 1 {
            let ferr = deadband(1.0 - fmeas, self.fdbd1, self.fdbd2);
            let droop = self.ddn * ferr.min(0.0) + self.dup * ferr.max(0.0);
            let (emin, emax) = ordered(self.femin, self.femax);
            let pi = pi_nonwindup(x[PPI], (x[PREF] + droop - pmeas).clamp(emin, emax), self.kpg, self.kig, pmin, pmax);
            dx[PPI] = pi.dx;
            if self.tpord == 0.0 {
                dx[PORD] = 0.0;
                pi.y
            } else {
                let (rmin, rmax) = ordered(self.dpmin, self.dpmax);
                let mut d = ((pi.y - x[PORD]) / self.tpord).clamp(rmin, rmax);
                if (x[PORD] >= pmax && d > 0.0) || (x[PORD] <= pmin && d < 0.0) {
                    d = 0.0;
                }
                dx[PORD] = d;
                x[PORD].clamp(pmin, pmax)
            }
        } else {
            dx[PPI] = 0.0;
            dx[PORD] = 0.0;
            x[PREF]
        };
        let ip_wanted = pord / vp;
        // Current limits, the priority axis first.
        let imax = self.imax;
        let rest = |i: f64| (imax * imax - i * i).max(0.0).sqrt();
        let ipmin_of = |ipmax: f64| if self.genflag == 1 { 0.0 } else { -ipmax };
        let (ipcmd, iqcmd) = if self.pqflag == 1 {
            let ipcmd = ip_wanted.clamp(ipmin_of(imax), imax);
            let iqmax = rest(ipcmd);
            (ipcmd, (iq_ref + iqv).clamp(-iqmax, iqmax))
        } else {
            let iqcmd = (iq_ref + iqv).clamp(-imax, imax);
            let ipmax = rest(iqcmd);
            (ip_wanted.clamp(ipmin_of(ipmax), ipmax), iqcmd)
        };
        dx[MULT] = 0.0;
        dx[PREF] = 0.0;
        dx[QREF] = 0.0;
        dx[VREF0] = 0.0;
        CurrentCommands { ipcmd, iqcmd }
    }
}

impl DynamicModel for Dera1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        if self.freqflag == 1 {
            let (lo, hi) = ordered(self.pmin, self.pmax);
            x[PPI] = x[PPI].clamp(lo, hi);
            if self.tpord != 0.0 {
                x[PORD] = x[PORD].clamp(lo, hi);
            }
        }
    }
}

/// DERA1 equations (psse-models-2.md §14.2, with its three corrections of PSID's form):
///
/// ```text
/// Vmeas = 1/(1+sTrv) of |V| ;  Vp = max(Vmeas, 0.01) ;  Pmeas = 1/(1+sTp) of PELEC
/// Qcmd  = Pmeas·tan(pfaref) (PfFlag 1) | Qref (PfFlag 0) ;  Iq_ref = 1/(1+sTiq) of Qcmd/Vp
/// Iqv   = clamp(Kqv·db(Vref0 − Vmeas; dbd1, dbd2), Iql1, Iqh1)
/// FreqFlag 0: Pord = Pref
/// FreqFlag 1: Pord = NW lag (Tpord) [Pmin, Pmax], rate [dPmin, dPmax], of
///             NW-PI(Kpg, Kig)[Pmin, Pmax] of clamp(Pref + Ddn·min(ferr, 0) + Dup·max(ferr, 0) − Pmeas, femin, femax),
///             ferr = db(1 − Fmeas; fdbd1, fdbd2)
/// Ipcmd = clamp(Pord/Vp, Ipmin, Ipmax) ;  Iqcmd = clamp(Iq_ref + Iqv, −Iqmax, Iqmax)
/// PQFlag 0: Iqmax = Imax, Ipmax = sqrt(Imax² − Iqcmd²) ;  1: Ipmax = Imax, Iqmax = sqrt(Imax² − Ipcmd²)
/// Ipmin = 0 (GenFlag 1) | −Ipmax (GenFlag 0)
/// Ip = 1/(1+sTg) of Ipcmd·Mult, dIp/dt ≤ rrpwr ;  Iq = 1/(1+sTg) of Iqcmd·Mult ;  Mult = 1
/// I  = (Ip − j·Iq)·V/|V|
/// ```
///
/// Fmeas follows 1 pu (no bus-frequency estimate), so the droop acts only through Pmeas. Vref0 = 0
/// stands for the initial voltage. Initialisation: Vmeas = |V0|, Pmeas = P0, Ip = P0/|V0|,
/// Iq = Q0/|V0|, Iq_ref = Iq − Iqv0, Pref = Pord = P0, the PI at P0; pfaref = atan2(Iq_ref·V0,
/// P0) (PfFlag 1) or Qref = Iq_ref·V0. Violations reported: "PORD" (P0 outside [Pmin, Pmax]) and
/// "CURRENT" (|I0| above Imax).
impl ConverterModel for Dera1Params {
    fn init(&self, v: c64, s: c64, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> CurrentCommands {
        let vm = v.norm();
        x.iter_mut().take(STATES.len()).for_each(|s| *s = 0.0);
        x[VM] = vm;
        x[FM] = 1.0;
        x[PM] = s.re;
        x[MULT] = 1.0;
        let ip = s.re / vm;
        let iq = s.im / vm;
        x[IP] = ip;
        x[IQ] = iq;
        x[VREF0] = if self.vref0 == 0.0 { vm } else { self.vref0 };
        let iq_ref = iq - self.iqv(x[VREF0], vm);
        x[IQREF] = iq_ref;
        let vp = vm.max(0.01);
        let qcmd = iq_ref * vp;
        x[QREF] = if self.pfflag == 1 { qcmd.atan2(s.re) } else { qcmd };
        let pord = ip * vp;
        x[PREF] = pord;
        x[PPI] = pord;
        x[PORD] = pord;
        check_limit(violations, "PORD", pord, self.pmin, self.pmax);
        check_limit(violations, "CURRENT", ip.hypot(iq), 0.0, self.imax);
        CurrentCommands { ipcmd: ip, iqcmd: iq }
    }

    fn current(&self, x: &[f64], v: c64) -> c64 {
        let vm = v.norm();
        if vm < 1e-9 {
            return c64::new(0.0, 0.0);
        }
        c64::new(x[IP], -x[IQ]) * (v / vm)
    }

    fn derivatives(&self, x: &[f64], v: c64, _cmd: &CurrentCommands, dx: &mut [f64]) {
        let vm = v.norm();
        let cmd = self.commands(x, vm, vm * x[IP], dx);
        let mult = x[MULT];
        dx[IP] = ((cmd.ipcmd * mult - x[IP]) / self.tg).min(self.rrpwr);
        dx[IQ] = (cmd.iqcmd * mult - x[IQ]) / self.tg;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::renewable::RenewableParams;
    use crate::models::ModelParams;

    /// shared/validation/psse/DERA/ThreeBus_DERA1_FreqFlag0_psid.dyr, with the trip flags off.
    const RECORD: &str = "102 'DERA1' 1   1 0 0 1 0 0   0.02 0.02 -99.0 99.0 5.0 0.0 0.02 0.02 20.0 0.0 \
                          -0.0006 0.0006 99.0 -99.0 1.1 0.0 0.5 -0.5 0.02 0.1  10.0 1.2 0.44 0.49 1.2 1.15 0.16 0.16 0.16 0.16 \
                          0.7 0.0 2.0 99.0 99.0 0.02 99.0 0.02 0.8 1.0 -1.0 /";

    fn params() -> Dera1Params {
        let ModelParams::Renewable(RenewableParams::Dera1(p)) = parse_one(RECORD) else { panic!("not a DERA1 record") };
        p
    }

    fn operating_point() -> (c64, c64) {
        (c64::from_polar(1.0, -1.2535f64.to_radians()), c64::new(1.0, 0.36983))
    }

    fn check_equilibrium(p: &Dera1Params) -> Vec<f64> {
        let (v, s) = operating_point();
        let mut x = vec![f64::NAN; STATES.len()];
        let mut violations = Vec::new();
        p.init(v, s, &mut x, &mut violations);
        assert!(violations.is_empty(), "{violations:?}");
        assert!((v * p.current(&x, v).conj() - s).norm() < 1e-14);
        let mut dx = vec![f64::NAN; STATES.len()];
        p.derivatives(&x, v, &CurrentCommands::default(), &mut dx);
        assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        x
    }

    #[test]
    fn parses_the_derived_record() {
        let p = params();
        assert_eq!((Dera1Params::ICON_COUNT, Dera1Params::CON_COUNT), (6, 41));
        assert_eq!((p.pfflag, p.genflag, p.kqv, p.ddn, p.imax, p.tg, p.iql1), (1, 1, 5.0, 20.0, 1.2, 0.02, -1.0));
        assert_eq!(p.unsupported(), None);
        assert!(Dera1Params { vtripflag: 1, ..p }.unsupported().is_some());
    }

    #[test]
    fn every_flag_combination_initialises_at_equilibrium() {
        for pfflag in 0..2 {
            for freqflag in 0..2 {
                for pqflag in 0..2 {
                    for genflag in 0..2 {
                        check_equilibrium(&Dera1Params { pfflag, freqflag, pqflag, genflag, dbd1: -0.01, dbd2: 0.01, ..params() });
                    }
                }
            }
        }
    }

    #[test]
    fn a_voltage_drop_raises_reactive_current_and_keeps_power() {
        // Kqv = 5 outside a ±0.01 deadband: 0.05 pu below Vref0 the injection adds 5·0.04.
        let p = Dera1Params { dbd1: -0.01, dbd2: 0.01, ..params() };
        let mut x = check_equilibrium(&p);
        x[VM] -= 0.05;
        let (v, _) = operating_point();
        let mut dx = vec![0.0; STATES.len()];
        let cmd = p.commands(&x, v.norm(), v.norm() * x[IP], &mut dx);
        assert!((cmd.iqcmd - (x[IQREF] + 5.0 * 0.04)).abs() < 1e-12, "{cmd:?}");
        // Constant power: Ipcmd = Pord/Vmeas rises as the measured voltage falls (within the
        // current left by Q priority).
        let ipmax = (1.2f64 * 1.2 - cmd.iqcmd * cmd.iqcmd).sqrt();
        assert!((cmd.ipcmd - (1.0 / 0.95f64).min(ipmax)).abs() < 1e-12, "{cmd:?}");
    }

    #[test]
    fn frequency_response_follows_measured_power() {
        // FreqFlag 1: Pmeas above Pref lowers Pord through the PI (Kpg = 0.1, Kig = 10).
        let p = Dera1Params { freqflag: 1, ..params() };
        let mut x = check_equilibrium(&p);
        x[PM] += 0.01;
        let (v, _) = operating_point();
        let mut dx = vec![0.0; STATES.len()];
        p.commands(&x, v.norm(), v.norm() * x[IP], &mut dx);
        assert!((dx[PPI] + 10.0 * 0.01).abs() < 1e-12 && dx[PORD] < 0.0, "{dx:?}");
    }
}
