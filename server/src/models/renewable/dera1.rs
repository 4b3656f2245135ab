//! DERA1: aggregated distributed energy resources, WECC DER_A (PSS/E Model Library: DERA1; docs/models.md#dera1).
//! 6 ICONs + 41 CONs, in the order of PowerSystems.jl's PSS/E parser (not checked against PSS/E's
//! own documentation, MANIFEST.md).
//!
//! **Network representation**: a current source, like REGCA1 (the converter family): the unit
//! injects `I = (Ip − j·Iq)·V/|V|` (pu on MBASE) with no source admittance; the RAW's ZSORCE is
//! not used. The model is its own electrical control: it takes no current commands.
//!
//! Voltage and frequency tripping (VTRIPFLAG, FTRIPFLAG = 1) are discrete states that the engine
//! updates once per accepted step ([`ConverterModel::update_discrete`]); see the trip section of
//! the doc comment on the `ConverterModel` implementation.
//!
//! The parameters, then the states, initialisation and equations (see the doc comment on the
//! `ConverterModel` implementation).

use faer::c64;

use crate::models::blocks::{deadband, pi_nonwindup};
use crate::models::interface::{check_limit, ConverterModel, CurrentCommands, DynamicModel, LimitViolation};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};
use crate::models::renewable::repca1::{wrap, FREQ_FILTER_S};

dyr_params! {
    /// DERA1: aggregated distributed energy resources, DER_A (PSS/E Model Library: DERA1; docs/models.md#dera1).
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
            /// 1: voltage tripping on.
            vtripflag = "VtripFlag",
            /// 1: frequency tripping on.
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
            /// voltage-trip break points (pu: vl0 < vl1 low side, vh1 < vh0 high side) and the
            /// timers of each (s).
            vl0 = "vl0",
            vl1 = "vl1",
            vh0 = "vh0",
            vh1 = "vh1",
            tvl0 = "tvl0",
            tvl1 = "tvl1",
            tvh0 = "tvh0",
            tvh1 = "tvh1",
            /// fraction of the units cut out by a voltage excursion that reconnect once the
            /// voltage is back inside (vl1, vh1).
            vrfrac = "Vrfrac",
            /// frequency-trip points (Hz) and timers (s).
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

impl CheckParams for Dera1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "Tg", self.tg, "the converter current lag divides by Tg")?;
        limits_ordered(m, ("Iql1", self.iql1), ("Iqh1", self.iqh1))?;
        limits_ordered(m, ("Pmin", self.pmin), ("Pmax", self.pmax))?;
        limits_ordered(m, ("dPmin", self.dpmin), ("dPmax", self.dpmax))?;
        limits_ordered(m, ("femin", self.femin), ("femax", self.femax))?;
        limits_ordered(m, ("dbd1", self.dbd1), ("dbd2", self.dbd2))?;
        limits_ordered(m, ("fdbd1", self.fdbd1), ("fdbd2", self.fdbd2))?;
        limits_ordered(m, ("vl0", self.vl0), ("vl1", self.vl1))?;
        limits_ordered(m, ("vh1", self.vh1), ("vh0", self.vh0))?;
        Ok(())
    }
}

/// State names. `pref`, `q_ref` (Qref, or the power-factor angle with PfFlag = 1) and `vref0`
/// hold what initialisation sets: constant, zero derivatives. `freq_angle` is the bus-frequency
/// transducer's filtered voltage angle (rad). The last thirteen are the discrete trip states
/// (zero derivatives, moved by `update_discrete`): per voltage side, the time beyond the
/// `1` break point and beyond the `0` break point (s), the deepest voltage of the present
/// excursion (pu), whether the excursion's partial trip is latched (0/1) and the share of the
/// units still connected after earlier excursions; then the time below fl and above fh (s) and
/// the frequency-trip multiplier (1, or 0 once tripped).
pub const STATES: &[&str] = &[
    "vmeas",
    "freq_angle",
    "pmeas",
    "iq_ref",
    "iq",
    "ip",
    "mult",
    "p_pi",
    "pord",
    "pref",
    "q_ref",
    "vref0",
    "vl1_time",
    "vl0_time",
    "vl_min",
    "vl_latched",
    "vl_share",
    "vh1_time",
    "vh0_time",
    "vh_max",
    "vh_latched",
    "vh_share",
    "fl_time",
    "fh_time",
    "fmult",
];
const VM: usize = 0;
const FANG: usize = 1;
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
/// First state of the low- and of the high-voltage side (five each, in [`TripSide`] order).
const VL: usize = 12;
const VH: usize = 17;
const FLT: usize = 22;
const FHT: usize = 23;
const FMULT: usize = 24;

/// A timer has run out when it is within this of its setting (the sum of steps of h s is not
/// exact in binary).
const TIMER_SLACK_S: f64 = 1e-9;

/// One side of the voltage trip, written for the low side: the voltage seen is `u = sign·Vmeas`
/// (sign −1 on the high side, whose break points are then −vh0 < −vh1), the units still
/// connected at `u` are `r(u) = (u − a0)/(a1 − a0)` clamped to [0, 1] (all above a1, none below
/// a0). Its five states from `at`: time beyond a1, time beyond a0, deepest u of the excursion
/// (stored as a voltage, sign·u), latched (0/1), share kept from earlier excursions.
#[derive(Debug, Clone, Copy)]
struct TripSide {
    sign: f64,
    a0: f64,
    a1: f64,
    t0: f64,
    t1: f64,
    at: usize,
}

impl TripSide {
    /// Units connected at `u`, as a fraction.
    fn r(&self, u: f64) -> f64 {
        if self.a1 > self.a0 {
            ((u - self.a0) / (self.a1 - self.a0)).clamp(0.0, 1.0)
        } else if u >= self.a1 {
            1.0
        } else {
            0.0
        }
    }

    /// The share connected at measured voltage `vm`: within an excursion that has not lasted
    /// t1, r(u) (the units cut out come back with the voltage); once latched, of the units cut
    /// out at the deepest point only the fraction `vrfrac` come back as the voltage recovers.
    fn share(&self, x: &[f64], vm: f64, vrfrac: f64) -> f64 {
        let u = self.sign * vm;
        let now = self.r(u);
        let this = if x[self.at + 3] != 0.0 {
            let deepest = now.min(self.r(self.sign * x[self.at + 2]));
            deepest + vrfrac * (now - deepest)
        } else {
            now
        };
        x[self.at + 4] * this
    }

    /// Moves the side's timers and latches by one accepted step of `h` s at measured voltage
    /// `vm`; true when the share's formula changed.
    fn update(&self, x: &mut [f64], vm: f64, h: f64, vrfrac: f64) -> bool {
        let at = self.at;
        if x[at + 4] == 0.0 {
            return false; // every unit on this side is out for good
        }
        let u = self.sign * vm;
        let mut changed = false;
        if u < self.a0 {
            x[at + 1] += h;
            if x[at + 1] >= self.t0 - TIMER_SLACK_S {
                // Beyond the 0 break point for its timer: all units trip and stay out.
                x[at + 4] = 0.0;
                x[at + 3] = 0.0;
                return true;
            }
        } else {
            x[at + 1] = 0.0;
        }
        if u < self.a1 {
            x[at] += h;
            x[at + 2] = self.sign * u.min(self.sign * x[at + 2]);
            if x[at + 3] == 0.0 && x[at] >= self.t1 - TIMER_SLACK_S {
                x[at + 3] = 1.0;
                changed = true;
            }
        } else {
            if x[at + 3] != 0.0 {
                // Back inside after a latched excursion: what it left connected is kept.
                let deepest = self.r(self.sign * x[at + 2]);
                x[at + 4] *= deepest + vrfrac * (1.0 - deepest);
                x[at + 3] = 0.0;
                changed = true;
            }
            x[at] = 0.0;
            x[at + 2] = self.sign * self.a1;
        }
        changed
    }

    /// States at rest (no excursion, everything connected).
    fn init(&self, x: &mut [f64]) {
        x[self.at..self.at + 5].copy_from_slice(&[0.0, 0.0, self.sign * self.a1, 0.0, 1.0]);
    }
}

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
    /// Why the engine cannot run this record, if it cannot: every flag combination runs.
    pub fn unsupported(&self) -> Option<&'static str> {
        None
    }

    fn low_side(&self) -> TripSide {
        TripSide { sign: 1.0, a0: self.vl0, a1: self.vl1, t0: self.tvl0, t1: self.tvl1, at: VL }
    }

    fn high_side(&self) -> TripSide {
        TripSide { sign: -1.0, a0: -self.vh0, a1: -self.vh1, t0: self.tvh0, t1: self.tvh1, at: VH }
    }

    /// The trip multiplier's input Vmult·Fmult at measured voltage `vmeas` (1 with both trip
    /// flags off).
    fn trip_target(&self, x: &[f64], vmeas: f64) -> f64 {
        let vmult = if self.vtripflag == 1 {
            self.low_side().share(x, vmeas, self.vrfrac) * self.high_side().share(x, vmeas, self.vrfrac)
        } else {
            1.0
        };
        let fmult = if self.ftripflag == 1 { x[FMULT] } else { 1.0 };
        vmult * fmult
    }

    /// The frequency transducer's time constant (Trf; gridsim's REPCA1 estimate filter when
    /// Trf = 0, since a bus frequency without a filter has no state to come from).
    fn tf(&self) -> f64 {
        if self.trf > 0.0 {
            self.trf
        } else {
            FREQ_FILTER_S
        }
    }

    /// Fmeas (pu) at terminal voltage `v`, and the derivative of the filtered angle: Fmeas =
    /// 1 + (θ − θf)/(Tf·ω0) with θf = 1/(1 + s·Tf) of θ, which is 1/(1 + s·Tf) of the bus
    /// frequency 1 + (dθ/dt)/ω0.
    fn fmeas(&self, x: &[f64], v: c64, omega0: f64) -> (f64, f64) {
        let d = wrap(v.arg() - x[FANG]);
        (1.0 + d / (self.tf() * omega0), d / self.tf())
    }

    /// The Kqv injection at filtered voltage `vmeas`.
    fn iqv(&self, vref0: f64, vmeas: f64) -> f64 {
        let (lo, hi) = ordered(self.iql1, self.iqh1);
        (self.kqv * deadband(vref0 - vmeas, self.dbd1, self.dbd2)).clamp(lo, hi)
    }

    /// The current commands and the trip multiplier's input at state `x` and terminal voltage
    /// `v`, with the derivatives of the control states (everything but Ip, Iq and Mult) into
    /// `dx`.
    fn commands(&self, x: &[f64], v: c64, omega0: f64, pelec: f64, dx: &mut [f64]) -> (CurrentCommands, f64) {
        let vm = v.norm();
        let (vmeas, dvm) = lag(x[VM], vm, self.trv);
        dx[VM] = dvm;
        let (fmeas, dfang) = self.fmeas(x, v, omega0);
        dx[FANG] = dfang;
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
        dx[PREF] = 0.0;
        dx[QREF] = 0.0;
        dx[VREF0] = 0.0;
        dx[VL..].iter_mut().for_each(|d| *d = 0.0);
        (CurrentCommands { ipcmd, iqcmd }, self.trip_target(x, vmeas))
    }

    /// The measured voltage at state `x` and terminal voltage magnitude `vm`.
    fn vmeas(&self, x: &[f64], vm: f64) -> f64 {
        lag(x[VM], vm, self.trv).0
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

/// DERA1 equations (WECC DER_A; PSS/E Model Library: DERA1; docs/models.md#dera1, with its three corrections of PSID's form):
///
/// ```text
/// Vmeas = 1/(1+sTrv) of |V| ;  Vp = max(Vmeas, 0.01) ;  Pmeas = 1/(1+sTp) of PELEC
/// Fmeas = 1/(1+sTrf) of the bus frequency 1 + (dθ/dt)/ω0 (θ the terminal voltage angle)
/// Qcmd  = Pmeas·tan(pfaref) (PfFlag 1) | Qref (PfFlag 0) ;  Iq_ref = 1/(1+sTiq) of Qcmd/Vp
/// Iqv   = clamp(Kqv·db(Vref0 − Vmeas; dbd1, dbd2), Iql1, Iqh1)
/// FreqFlag 0: Pord = Pref
/// FreqFlag 1: Pord = NW lag (Tpord) [Pmin, Pmax], rate [dPmin, dPmax], of
///             NW-PI(Kpg, Kig)[Pmin, Pmax] of clamp(Pref + Ddn·min(ferr, 0) + Dup·max(ferr, 0) − Pmeas, femin, femax),
///             ferr = db(1 − Fmeas; fdbd1, fdbd2)
/// Ipcmd = clamp(Pord/Vp, Ipmin, Ipmax) ;  Iqcmd = clamp(Iq_ref + Iqv, −Iqmax, Iqmax)
/// PQFlag 0: Iqmax = Imax, Ipmax = sqrt(Imax² − Iqcmd²) ;  1: Ipmax = Imax, Iqmax = sqrt(Imax² − Ipcmd²)
/// Ipmin = 0 (GenFlag 1) | −Ipmax (GenFlag 0)
/// Mult = 1/(1+sTv) of Vmult·Fmult (both 1 with the trip flags off; Tv = 0: Mult = Vmult·Fmult)
/// Ip = 1/(1+sTg) of Ipcmd·Mult, dIp/dt ≤ rrpwr ;  Iq = 1/(1+sTg) of Iqcmd·Mult
/// I  = (Ip − j·Iq)·V/|V|
/// ```
///
/// The bus frequency is estimated from the terminal voltage angle, which turns at ω0·Δf in the
/// network frame: the Trf transducer is realised on the angle (state `freq_angle` = θf, Fmeas =
/// 1 + (θ − θf)/(Trf·ω0)); with Trf = 0 REPCA1's 20 ms estimate filter stands in. Vref0 = 0
/// stands for the initial voltage.
///
/// **Voltage trip** (VtripFlag = 1; Vmult = low side × high side, on Vmeas). On the low side,
/// `r(V) = (V − vl0)/(vl1 − vl0)` clamped to [0, 1] is the fraction of the units connected at V
/// (the piecewise-linear cut-out characteristic between the break points); the high side is the
/// mirror image, `(vh0 − V)/(vh0 − vh1)`. An excursion starts when Vmeas falls below vl1 (rises
/// above vh1):
/// * until it has lasted tvl1 (tvh1) the share follows r(V): the units cut out return with the
///   voltage (they have ceased output, not tripped);
/// * once it has lasted tvl1 (tvh1), the units cut out at the excursion's deepest voltage Vd
///   have tripped and only the fraction Vrfrac of them return, gradually as r(V) rises:
///   share = r(Vd) + Vrfrac·(r(V) − r(Vd)); when the voltage is back inside, that share,
///   r(Vd) + Vrfrac·(1 − r(Vd)), is kept for good (later excursions act on what is left);
/// * beyond vl0 (vh0) for tvl0 (tvh0) seconds without a break, every unit trips for good.
///
/// **Frequency trip** (FtripFlag = 1): Fmult = 1 until the measured frequency Fmeas·f0 (Hz) has
/// stayed below fl for tfl seconds or above fh for tfh seconds, then 0 for good. The timers run
/// only while Vmeas ≥ Vpr (frequency tripping is inhibited at low voltage; a dip below Vpr
/// restarts them).
///
/// Timers count accepted steps (the engine's `update_discrete`, once per step at the accepted
/// state): a timer setting is met to within one step, and a state that trips acts from the next
/// step on. These are the meanings of the DER_A parameters as the WECC specification's parameter
/// list describes them (WECC DER_A; docs/models.md#dera1), with the timer roles read as in Dynawo's der_a
/// (tvl1: after it, the units cut out at vl1..vl0 that will not recover stay out; tvl0: after
/// it, all stay out); no PSS/E trace exercises them (the DERA case's voltage stays within 5e-3
/// pu of 1 and its frequency timers are 99 s).
///
/// Initialisation: Vmeas = |V0|, θf = θ0 (Fmeas = 1), Pmeas = P0, Ip = P0/|V0|, Iq = Q0/|V0|,
/// Iq_ref = Iq − Iqv0, Pref = Pord = P0, the PI at P0; pfaref = atan2(Iq_ref·V0, P0) (PfFlag 1)
/// or Qref = Iq_ref·V0; Mult = 1, no excursion, nothing tripped. Violations reported: "PORD"
/// (P0 outside [Pmin, Pmax]), "CURRENT" (|I0| above Imax) and, with VtripFlag = 1, "VTRIP" (|V0|
/// outside (vl1, vh1): the trip logic starts in an excursion).
impl ConverterModel for Dera1Params {
    fn init(&self, v: c64, s: c64, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> CurrentCommands {
        let vm = v.norm();
        x.iter_mut().take(STATES.len()).for_each(|s| *s = 0.0);
        x[VM] = vm;
        x[FANG] = v.arg();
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
        self.low_side().init(x);
        self.high_side().init(x);
        x[FMULT] = 1.0;
        check_limit(violations, "PORD", pord, self.pmin, self.pmax);
        check_limit(violations, "CURRENT", ip.hypot(iq), 0.0, self.imax);
        if self.vtripflag == 1 && !(vm > self.vl1 && vm < self.vh1) {
            check_limit(violations, "VTRIP", vm, self.vl1, self.vh1);
        }
        CurrentCommands { ipcmd: ip, iqcmd: iq }
    }

    fn current(&self, x: &[f64], v: c64) -> c64 {
        let vm = v.norm();
        if vm < 1e-9 {
            return c64::new(0.0, 0.0);
        }
        c64::new(x[IP], -x[IQ]) * (v / vm)
    }

    fn derivatives(&self, x: &[f64], v: c64, _cmd: &CurrentCommands, omega0: f64, dx: &mut [f64]) {
        let vm = v.norm();
        let (cmd, target) = self.commands(x, v, omega0, vm * x[IP], dx);
        let mult = if self.tv == 0.0 {
            dx[MULT] = 0.0;
            target
        } else {
            dx[MULT] = (target - x[MULT]) / self.tv;
            x[MULT]
        };
        dx[IP] = ((cmd.ipcmd * mult - x[IP]) / self.tg).min(self.rrpwr);
        dx[IQ] = (cmd.iqcmd * mult - x[IQ]) / self.tg;
    }

    fn has_discrete_states(&self) -> bool {
        self.vtripflag == 1 || self.ftripflag == 1
    }

    fn update_discrete(&self, x: &mut [f64], v: c64, omega0: f64, h: f64) -> bool {
        let vmeas = self.vmeas(x, v.norm());
        let mut changed = false;
        if self.vtripflag == 1 {
            changed |= self.low_side().update(x, vmeas, h, self.vrfrac);
            changed |= self.high_side().update(x, vmeas, h, self.vrfrac);
        }
        if self.ftripflag == 1 && x[FMULT] != 0.0 {
            let f_hz = self.fmeas(x, v, omega0).0 * omega0 / std::f64::consts::TAU;
            let armed = vmeas >= self.vpr;
            for (at, beyond, limit) in [(FLT, f_hz < self.fl, self.tfl), (FHT, f_hz > self.fh, self.tfh)] {
                if armed && beyond {
                    x[at] += h;
                    if x[at] >= limit - TIMER_SLACK_S {
                        x[FMULT] = 0.0;
                        changed = true;
                    }
                } else {
                    x[at] = 0.0;
                }
            }
        }
        changed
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

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;
    const H: f64 = 0.005;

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
        p.derivatives(&x, v, &CurrentCommands::default(), OMEGA0, &mut dx);
        assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        x
    }

    #[test]
    fn parses_the_derived_record() {
        let p = params();
        assert_eq!((Dera1Params::ICON_COUNT, Dera1Params::CON_COUNT), (6, 41));
        assert_eq!((p.pfflag, p.genflag, p.kqv, p.ddn, p.imax, p.tg, p.iql1), (1, 1, 5.0, 20.0, 1.2, 0.02, -1.0));
        for (vtripflag, ftripflag) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            assert_eq!(Dera1Params { vtripflag, ftripflag, ..p }.unsupported(), None);
        }
        assert!(!p.has_discrete_states() && Dera1Params { ftripflag: 1, ..p }.has_discrete_states());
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
        let (cmd, _) = p.commands(&x, v, OMEGA0, v.norm() * x[IP], &mut dx);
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
        p.commands(&x, v, OMEGA0, v.norm() * x[IP], &mut dx);
        assert!((dx[PPI] + 10.0 * 0.01).abs() < 1e-12 && dx[PORD] < 0.0, "{dx:?}");
    }

    /// The record's trip settings (vl0 0.44, vl1 0.49, vh1 1.15, vh0 1.2, all timers 0.16 s,
    /// Vrfrac 0.7), with frequency trip points in Hz about 60.
    fn tripping() -> Dera1Params {
        Dera1Params { vtripflag: 1, ftripflag: 1, fl: 59.5, fh: 60.5, tfl: 0.1, tfh: 0.1, ..params() }
    }

    /// Holds the measured voltage at `vm` (the terminal voltage's magnitude too) for `seconds`,
    /// updating the discrete states every step; returns the trip multiplier's input at the end.
    fn hold(p: &Dera1Params, x: &mut [f64], vm: f64, seconds: f64) -> f64 {
        let v = c64::from_polar(vm, x[FANG]);
        x[VM] = vm;
        for _ in 0..(seconds / H).round() as usize {
            p.update_discrete(x, v, OMEGA0, H);
        }
        p.trip_target(x, vm)
    }

    #[test]
    fn trip_logic_starts_at_rest_in_equilibrium() {
        let p = tripping();
        let mut x = check_equilibrium(&p);
        let (v, _) = operating_point();
        assert!(!p.update_discrete(&mut x, v, OMEGA0, H));
        assert_eq!(p.trip_target(&x, v.norm()), 1.0);
        // Starting outside (vl1, vh1) is reported.
        let mut violations = Vec::new();
        p.init(c64::new(0.45, 0.0), c64::new(0.3, 0.0), &mut vec![0.0; STATES.len()], &mut violations);
        assert_eq!(violations.len(), 1, "{violations:?}");
        assert_eq!(violations[0].quantity, "VTRIP");
    }

    #[test]
    fn a_short_dip_cuts_units_out_and_all_come_back() {
        let p = tripping();
        let mut x = check_equilibrium(&p);
        // Half-way between vl0 and vl1 half the units are out, for less than tvl1 = 0.16 s.
        assert!((hold(&p, &mut x, 0.465, 0.1) - 0.5).abs() < 1e-12);
        assert_eq!(hold(&p, &mut x, 1.0, 0.05), 1.0);
        // The timer starts again with the next dip.
        assert!((hold(&p, &mut x, 0.465, 0.1) - 0.5).abs() < 1e-12);
        assert_eq!(hold(&p, &mut x, 1.0, 0.05), 1.0);
    }

    #[test]
    fn a_long_dip_trips_units_and_only_vrfrac_of_them_return() {
        let p = tripping();
        let mut x = check_equilibrium(&p);
        // 0.465 pu for 0.2 s (beyond tvl1): half the units out, of which 0.7 return.
        assert!((hold(&p, &mut x, 0.465, 0.2) - 0.5).abs() < 1e-12);
        assert!(x[VL + 3] == 1.0, "latched");
        // On the way back (r = 0.8 at 0.48 pu): 0.5 + 0.7·0.3.
        assert!((hold(&p, &mut x, 0.48, 0.01) - 0.71).abs() < 1e-12);
        let kept = 0.5 + 0.7 * 0.5;
        assert!((hold(&p, &mut x, 1.0, 0.1) - kept).abs() < 1e-12);
        assert!((x[VL + 4] - kept).abs() < 1e-12 && x[VL + 3] == 0.0);
        // A second long dip acts on what is left.
        assert!((hold(&p, &mut x, 0.465, 0.2) - kept * 0.5).abs() < 1e-12);
        assert!((hold(&p, &mut x, 1.0, 0.1) - kept * kept).abs() < 1e-12);
    }

    #[test]
    fn beyond_the_zero_break_points_every_unit_trips_for_good() {
        let p = tripping();
        let mut x = check_equilibrium(&p);
        // Below vl0 for less than tvl0: all out, all back.
        assert_eq!(hold(&p, &mut x, 0.3, 0.1), 0.0);
        assert_eq!(hold(&p, &mut x, 1.0, 0.05), 1.0);
        // For tvl0: out for good.
        assert_eq!(hold(&p, &mut x, 0.3, 0.2), 0.0);
        assert_eq!(hold(&p, &mut x, 1.0, 1.0), 0.0);
        // The high side mirrors it: 1.175 pu is half-way between vh1 and vh0.
        let mut x = check_equilibrium(&p);
        assert!((hold(&p, &mut x, 1.175, 0.1) - 0.5).abs() < 1e-12);
        assert_eq!(hold(&p, &mut x, 1.0, 0.05), 1.0);
        assert!((hold(&p, &mut x, 1.175, 0.2) - 0.5).abs() < 1e-12);
        assert!((hold(&p, &mut x, 1.0, 0.1) - 0.85).abs() < 1e-12);
        assert_eq!(hold(&p, &mut x, 1.25, 0.2), 0.0);
        assert_eq!(hold(&p, &mut x, 1.0, 0.1), 0.0);
        // With VtripFlag = 0 nothing happens.
        let p = Dera1Params { vtripflag: 0, ..p };
        let mut x = check_equilibrium(&p);
        assert_eq!(hold(&p, &mut x, 0.3, 1.0), 1.0);
    }

    #[test]
    fn the_multiplier_scales_both_currents() {
        let p = tripping();
        let mut x = check_equilibrium(&p);
        let (v, _) = operating_point();
        x[MULT] = 0.5;
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, v, &CurrentCommands::default(), OMEGA0, &mut dx);
        // Mult follows its target (1 at rest) through Tv; Ip, Iq head for half their commands.
        assert!((dx[MULT] - 0.5 / p.tv).abs() < 1e-9, "{dx:?}");
        assert!((dx[IP] - (0.5 * x[IP] - x[IP]) / p.tg).abs() < 1e-9 && (dx[IQ] - (0.5 * x[IQ] - x[IQ]) / p.tg).abs() < 1e-9, "{dx:?}");
    }

    #[test]
    fn frequency_is_measured_from_the_voltage_angle_and_trips_the_unit() {
        let p = tripping();
        let mut x = check_equilibrium(&p);
        let (v, _) = operating_point();
        // The angle ahead of its filtered value as at 59 Hz.
        let df = 59.0 / 60.0 - 1.0;
        x[FANG] = v.arg() - df * p.trf * OMEGA0;
        let (fmeas, dfang) = p.fmeas(&x, v, OMEGA0);
        assert!((fmeas - 59.0 / 60.0).abs() < 1e-12 && (dfang - df * OMEGA0).abs() < 1e-9);
        // Below fl = 59.5 Hz for tfl = 0.1 s, but at a voltage below Vpr = 0.8: inhibited.
        let low = c64::from_polar(0.7, v.arg());
        x[VM] = 0.7;
        for _ in 0..40 {
            p.update_discrete(&mut x, low, OMEGA0, H);
        }
        assert_eq!(x[FMULT], 1.0);
        // At normal voltage the timer runs out after tfl.
        x[VM] = 1.0;
        let at = c64::from_polar(1.0, v.arg());
        let steps = (0..40).take_while(|_| !p.update_discrete(&mut x, at, OMEGA0, H)).count() + 1;
        assert_eq!((steps, x[FMULT]), (20, 0.0));
        assert_eq!(p.trip_target(&x, 1.0), 0.0);
    }
}
