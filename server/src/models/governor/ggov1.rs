//! GGOV1: GE general governor/turbine model (GE/WECC GGOV1; PSS/E Model Library: GGOV1; docs/models.md#ggov1). 2 ICONs + 33 CONs;
//! powers are pu of Trate (MBASE when Trate = 0).
//!
//! The DYR parameters, then the states, initialisation and equations (see the doc comment on
//! the `DynamicModel` implementation).

use crate::models::blocks::{integrator_nonwindup, lag_tc, lead_lag_tc, limit, washout_tc, BlockOut, TimeConstant};
use crate::models::interface::{check_limit_fields, DynamicModel, GovernorInputs, GovernorModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// GGOV1: GE general governor/turbine model (GE/WECC GGOV1; PSS/E Model Library: GGOV1; docs/models.md#ggov1). 2 ICONs + 33 CONs;
    /// powers are pu of Trate (MBASE when Trate = 0).
    pub struct Ggov1Params = "GGOV1" {
        icons {
            /// droop feedback signal: 1 electrical power, -1 valve stroke, -2 governor output, 0 isochronous.
            rselect = "Rselect",
            /// 1: fuel flow proportional to speed, 0: independent of speed.
            flag = "Flag",
        }
        cons {
            /// permanent droop, pu.
            r = "R",
            /// electrical power transducer time constant, s.
            tpelec = "Tpelec",
            /// maximum speed error signal, pu.
            maxerr = "maxerr",
            /// minimum speed error signal, pu.
            minerr = "minerr",
            /// governor proportional gain, pu.
            kpgov = "Kpgov",
            /// governor integral gain, pu/s.
            kigov = "Kigov",
            /// governor derivative gain, pu·s.
            kdgov = "Kdgov",
            /// governor derivative controller time constant, s.
            tdgov = "Tdgov",
            /// maximum valve position (FSR), pu.
            vmax = "Vmax",
            /// minimum valve position (FSR), pu.
            vmin = "Vmin",
            /// actuator time constant, s.
            tact = "Tact",
            /// turbine gain, pu.
            kturb = "Kturb",
            /// no-load fuel flow, pu.
            wfnl = "Wfnl",
            /// turbine lag time constant, s.
            tb = "Tb",
            /// turbine lead time constant, s.
            tc = "Tc",
            /// engine transport delay, s.
            teng = "Teng",
            /// load limiter time constant, s.
            tfload = "Tfload",
            /// load limiter proportional gain, pu.
            kpload = "Kpload",
            /// load limiter integral gain, pu/s.
            kiload = "Kiload",
            /// load limiter reference value, pu of Trate.
            ldref = "Ldref",
            /// mechanical damping / speed sensitivity coefficient, pu.
            dm = "Dm",
            /// maximum valve opening rate, pu/s.
            ropen = "Ropen",
            /// maximum valve closing rate, pu/s.
            rclose = "Rclose",
            /// power controller (reset) gain, pu/s.
            kimw = "Kimw",
            /// acceleration limiter setpoint, pu/s.
            aset = "Aset",
            /// acceleration limiter gain, pu.
            ka = "Ka",
            /// acceleration limiter time constant, s.
            ta = "Ta",
            /// turbine rating, MW (0: MBASE).
            trate = "Trate",
            /// speed governor deadband, pu.
            db = "db",
            /// temperature detection lead time constant, s.
            tsa = "Tsa",
            /// temperature detection lag time constant, s.
            tsb = "Tsb",
            /// maximum rate of load limit increase, pu/s.
            rup = "Rup",
            /// maximum rate of load limit decrease, pu/s.
            rdown = "Rdown",
        }
    }
}

impl CheckParams for Ggov1Params {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "Kturb", self.kturb, "the turbine power divides by it")?;
        limits_ordered(m, ("minerr", self.minerr), ("maxerr", self.maxerr))?;
        limits_ordered(m, ("Vmin", self.vmin), ("Vmax", self.vmax))?;
        Ok(())
    }
}

/// GGOV1 equations (GE/WECC GGOV1; PSS/E Model Library: GGOV1; docs/models.md#ggov1, with the decisions below). Not checked against PSS/E.
///
/// All signals are pu of the turbine rating Trate (MBASE when Trate = 0):
/// `PELEC_t = PELEC·MBASE/Trate`, `PMECH = PMECH_t·Trate/MBASE`.
///
/// Block diagram, in words:
///
/// ```text
/// PELEC_t ─► 1/(1+sTpelec) ─► Pe_m ;  x_mw = ∫ Kimw·(Pmwset − Pe_m), NW-limited to ±1.1·R
/// err  = clamp( deadband_db(Pref + x_mw − Δω − R·fb), minerr, maxerr )
///        fb = Pe_m (Rselect 1) | x_act (−1) | FSR (−2) | 0 (0, isochronous)
/// FSRN = Kpgov·err + xI + Kdgov·s/(1+sTdgov)·err                       (governor PID)
/// acc  = s/(1+sTa)·Δω ;  FSRA = acceleration limiter (below)
/// wf   = x_act·(1+Δω) (Flag 1) | x_act (Flag 0)                        (fuel flow)
/// TEXM = 1/(1+sTfload) · (1+sTsa)/(1+sTsb) · wf·m_D,  m_D = (1+Δω)^Dm for Dm < 0, else 1
/// FSRT = min( Kpload·(Ldref/Kturb + Wfnl − TEXM) + xL , max(1, Vmax) )  (load limiter PI)
/// FSR  = clamp( min(FSRN, FSRT, FSRA), Vmin, Vmax )                    (LV gate)
/// dx_act/dt = clamp( (FSR − x_act)/Tact, Rclose, Ropen )               (valve stroke)
/// PMECH_t = (1+sTc)/(1+sTb) · Kturb·(wf − Wfnl)  − Dm·Δω (Dm > 0 only)
/// ```
///
/// Limits: [Vmin, Vmax] and the cap on FSRT (1.0, or VMAX when above) are **static clamps** on signals; the actuator
/// is rate-limited ([Rclose, Ropen]) but has no position limit of its own (it follows FSR, which
/// is bounded); x_mw is a **non-windup** integrator (`enforce_limits` clamps it); minerr/maxerr
/// clamp the speed error statically.
///
/// Decisions on the open points:
///
/// * Integrator form: the **tracking (GE/PowerWorld/GridPACK) form**, the only one with a
///   steady initial state. Written as back-calculation so that it is exact with Kdgov ≠ 0 too:
///   `dxI/dt = Kigov·err + (Kigov/Kpgov)·(FSR − FSRN)` (= Kigov·err while FSRN is selected and
///   not clamped; = (Kigov/Kpgov)·(FSR − xI − D) otherwise, which is GridPACK's form when the
///   derivative term D is 0, as in all ACTIVSg2000 data), and
///   `dxL/dt = (Kiload/Kpload)·(FSR − xL)` (GridPACK's form exactly). Kpgov = 0 (Kpload = 0)
///   falls back to the plain integrator `Kigov·err` (`Kiload·(Ldref/Kturb + Wfnl − TEXM)`).
/// * Dm: Dm > 0 subtracts Dm·Δω from PMECH_t; Dm < 0 multiplies the fuel flow seen by
///   the temperature path by (1+Δω)^Dm.
/// * Acceleration limiter: PSS/E's discrete `FSRA = FSR_prev + Ka·DELT·(Aset − acc)` is
///   realised in continuous time by a state FSRA with
///   `dFSRA/dt = Ka·(Aset − acc) + (FSR − FSRA)/T_acc`, T_acc = [`ACC_LIMITER_T`] (standing for
///   DELT, which the governor interface does not carry). While FSRA is selected, FSR rises at
///   exactly Ka·(Aset − acc) as in the discrete form; otherwise FSRA sits Ka·T_acc·Aset above FSR
///   at steady state, as the discrete form sits Ka·DELT·Aset above (and a forward-Euler step of
///   length T_acc reproduces the discrete formula exactly). Ka = 0 switches the limiter off.
/// * Load-limiter cap: the diagram caps FSRT at a fixed 1.0 that no parameter carries, so the
///   "widen the violated bound" policy could not remove an initial FSRT violation (ACTIVSg2000
///   buses 4083 and 5423 start with FSR0 = 1.0005 and 1.0062 > 1.0). Because FSR is clamped to
///   [Vmin, Vmax] after the LV gate and the load-limiter integrator tracks FSR (not FSRT), the cap
///   cannot change FSR while VMAX ≤ 1: there it is redundant. Decision: the cap is
///   **max(1.0, VMAX)** - exactly the diagram for every VMAX ≤ 1 (all 367 ACTIVSg2000 records),
///   and it moves with VMAX when the policy widens VMAX to FSR0, so those two units start at
///   rest. A record with VMAX > 1 in its data would run with the load limiter capped at VMAX
///   instead of 1.0 (a deviation from the diagram; no such record in the study's data). The FSRT
///   violation names its source: VMAX when the cap binds, Ldref (FSRT = Kpload·(Ldref/Kturb +
///   Wfnl − FSR0) + FSR0) when the PI output is below FSR0.
/// * Rup/Rdown (rate limits of the load-limiter reference) are not modelled.
/// * Teng (engine transport delay) is not modelled (it would need a delay line, not a state;
///   Teng = 0 in all ACTIVSg2000 records): the turbine sees wf undelayed.
/// * Rselect = −2 (feedback from FSR itself; PSS/E uses the previous step's FSR): the algebraic
///   loop is solved by fixed-point iteration on FSR (it converges when Kpgov·R < 1). Tact = 0
///   makes the actuator a pass-through (x_act = FSR) and is solved the same way.
/// * Deadband db: the continuous (no-jump) form, 0 inside ±db and u ∓ db outside.
/// * Pmwset, the MW controller's set point, is Pe_m at t = 0; it is held as a state with zero
///   derivative (the governor interface has one reference only), so a Pref step is not fought
///   by the MW controller only when Kimw = 0.
/// * `pref` is **Pref**, the speed/load reference at the governor's summing point, in turbine
///   base: R·Pe_m0 (Rselect 1), R·FSR0 (−1, −2), 0 (0).
///
/// Init (Δω = 0): FSR0 = x_act0 = xI0 = x_ts0 = TEXM0 = xL0 = PMECH_t0/Kturb + Wfnl,
/// Pe_m0 = Pmwset = PELEC_t0, x_tb0 = Kturb·(FSR0 − Wfnl), FSRA0 = FSR0 + Ka·T_acc·Aset, others 0.
/// Initial violations reported (the states are not moved; the shipped ACTIVSg2000.dyr has two units with
/// FSR0 > Vmax): "FSR" (FSR0 outside [Vmin, Vmax]), "FSRT" (the load limiter below FSR0, i.e.
/// PMECH_t0 above Ldref or FSR0 > 1), "FSRA" (Aset < 0).
impl DynamicModel for Ggov1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        let lim = 1.1 * self.r.abs();
        Some(StateLimits::NONE.with(MW, -lim, lim))
    }
}

/// States of GGOV1, in slice order.
pub const STATES: &[&str] = &[
    "pelec_measured",
    "governor_derivative",
    "governor_integral",
    "valve_stroke",
    "turbine_leadlag",
    "temperature_leadlag",
    "exhaust_temperature",
    "load_limiter_integral",
    "mw_controller",
    "acceleration_filter",
    "acceleration_limiter",
    "mw_setpoint",
];
const PE: usize = 0;
const XD: usize = 1;
const XI: usize = 2;
const ACT: usize = 3;
const TB: usize = 4;
const TS: usize = 5;
const TEXM: usize = 6;
const XL: usize = 7;
const MW: usize = 8;
const ACC: usize = 9;
const FSRA: usize = 10;
const PMWSET: usize = 11;

/// Time constant standing for PSS/E's DELT in the acceleration limiter, s (see the decisions).
pub const ACC_LIMITER_T: f64 = 0.01;

/// Fixed-point iterations for the FSR loop (Rselect = −2 or Tact = 0).
const LOOP_ITERATIONS: usize = 50;

/// Every signal of one evaluation.
struct Ggov1Signals {
    pe: BlockOut,
    mw: BlockOut,
    acc: BlockOut,
    err: f64,
    d: BlockOut,
    fsrn: f64,
    ts: BlockOut,
    texm: BlockOut,
    load_err: f64,
    fsr: f64,
    /// Valve stroke used downstream (the state, or FSR when Tact = 0).
    act: f64,
    tb: BlockOut,
}

fn deadband(u: f64, db: f64) -> f64 {
    let db = db.abs();
    if u > db {
        u - db
    } else if u < -db {
        u + db
    } else {
        0.0
    }
}

/// Constants derived from the parameters: the block time constants with their reciprocals and
/// the ratios the equations divide by. The trait methods compute them on every call; the engine
/// computes them once per unit ([`Ggov1Params::consts`]) and calls
/// [`Ggov1Params::pmech_and_derivatives_with`], the same equations.
#[derive(Debug, Clone, PartialEq)]
pub struct Ggov1Consts {
    inv_trate: f64,
    tpelec: TimeConstant,
    ta: TimeConstant,
    tsb: TimeConstant,
    tfload: TimeConstant,
    tdgov: TimeConstant,
    tb: TimeConstant,
    inv_tact: f64,
    /// Ldref/Kturb (0 when Kturb = 0).
    ld: f64,
    kigov_over_kpgov: f64,
    kiload_over_kpload: f64,
}

impl Ggov1Params {
    /// The derived constants (see [`Ggov1Consts`]).
    pub fn consts(&self) -> Ggov1Consts {
        let ratio = |a: f64, b: f64| if b != 0.0 { a / b } else { 0.0 };
        Ggov1Consts {
            inv_trate: ratio(1.0, self.trate),
            tpelec: TimeConstant::new(self.tpelec),
            ta: TimeConstant::new(self.ta),
            tsb: TimeConstant::new(self.tsb),
            tfload: TimeConstant::new(self.tfload),
            tdgov: TimeConstant::new(self.tdgov),
            tb: TimeConstant::new(self.tb),
            inv_tact: ratio(1.0, self.tact),
            ld: ratio(self.ldref, self.kturb),
            kigov_over_kpgov: ratio(self.kigov, self.kpgov),
            kiload_over_kpload: ratio(self.kiload, self.kpload),
        }
    }

    /// MBASE/Trate: PELEC_t = PELEC·k, PMECH = PMECH_t/k (1 without a rating).
    fn base_ratio(&self, c: &Ggov1Consts, mbase_mva: f64) -> f64 {
        if self.trate > 0.0 && mbase_mva > 0.0 {
            mbase_mva * c.inv_trate
        } else {
            1.0
        }
    }

    /// The cap on the load limiter output FSRT: the diagram's 1.0, raised to VMAX when VMAX > 1
    /// (see the decision on the load-limiter cap in the model's doc comment).
    fn load_limit_cap(&self) -> f64 {
        self.vmax.max(1.0)
    }

    fn has_loop(&self) -> bool {
        self.rselect == -2 || self.tact == 0.0
    }

    /// The signals given a guess of FSR for the algebraic loop (unused without one). Inlined into
    /// its callers: the signals are a dozen blocks, which a call returns through memory.
    #[inline(always)]
    fn signals_with(&self, c: &Ggov1Consts, x: &[f64], inputs: &GovernorInputs, fsr_guess: f64) -> Ggov1Signals {
        let dw = inputs.speed_dev;
        let k = self.base_ratio(c, inputs.mbase_mva);
        let pe = lag_tc(x[PE], inputs.pelec * k, 1.0, c.tpelec);
        let lim = 1.1 * self.r.abs();
        let mw = integrator_nonwindup(x[MW], x[PMWSET] - pe.y, self.kimw, -lim, lim);
        let acc = washout_tc(x[ACC], dw, 1.0, c.ta);

        let act = if self.tact == 0.0 { fsr_guess } else { x[ACT] };
        let wf = if self.flag == 1 { act * (1.0 + dw) } else { act };
        let m_d = if self.dm < 0.0 { (1.0 + dw).powf(self.dm) } else { 1.0 };
        let ts = lead_lag_tc(x[TS], wf * m_d, self.tsa, c.tsb);
        let texm = lag_tc(x[TEXM], ts.y, 1.0, c.tfload);
        let load_err = c.ld + self.wfnl - texm.y;
        let fsrt = (self.kpload * load_err + x[XL]).min(self.load_limit_cap());

        let fb = match self.rselect {
            1 => pe.y,
            -1 => act,
            -2 => fsr_guess,
            _ => 0.0,
        };
        let e0 = deadband(inputs.pref + mw.y - dw - self.r * fb, self.db);
        let err = limit(e0, self.minerr, self.maxerr);
        let d = washout_tc(x[XD], err, self.kdgov, c.tdgov);
        let fsrn = self.kpgov * err + x[XI] + d.y;

        let fsra = if self.ka != 0.0 { x[FSRA] } else { f64::INFINITY };
        let fsr = limit(fsrn.min(fsrt).min(fsra), self.vmin, self.vmax);

        let act = if self.tact == 0.0 { fsr } else { act };
        let wf = if self.flag == 1 { act * (1.0 + dw) } else { act };
        let tb = lead_lag_tc(x[TB], self.kturb * (wf - self.wfnl), self.tc, c.tb);
        Ggov1Signals { pe, mw, acc, err, d, fsrn, ts, texm, load_err, fsr, act, tb }
    }

    #[inline(always)]
    fn signals(&self, c: &Ggov1Consts, x: &[f64], inputs: &GovernorInputs) -> Ggov1Signals {
        let start = if self.tact == 0.0 { x[XI] } else { x[ACT] };
        let mut s = self.signals_with(c, x, inputs, start);
        if self.has_loop() {
            for _ in 0..LOOP_ITERATIONS {
                let guess = s.fsr;
                s = self.signals_with(c, x, inputs, guess);
                if (s.fsr - guess).abs() < 1e-13 {
                    break;
                }
            }
        }
        s
    }
}

impl GovernorModel for Ggov1Params {
    fn init(&self, pmech0: f64, inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let k = self.base_ratio(&self.consts(), inputs.mbase_mva);
        let pmech_t0 = pmech0 * k;
        let pe0 = inputs.pelec * k;
        let fsr0 = if self.kturb != 0.0 { pmech_t0 / self.kturb + self.wfnl } else { self.wfnl };
        x[PE] = pe0;
        x[XD] = 0.0;
        x[XI] = fsr0;
        x[ACT] = fsr0;
        x[TB] = self.kturb * (fsr0 - self.wfnl);
        x[TS] = fsr0;
        x[TEXM] = fsr0;
        x[XL] = fsr0;
        x[MW] = 0.0;
        x[ACC] = 0.0;
        x[FSRA] = fsr0 + if self.ka != 0.0 { self.ka * ACC_LIMITER_T * self.aset } else { 0.0 };
        x[PMWSET] = pe0;

        check_limit_fields(violations, "FSR", fsr0, (self.vmin, Some(LimitField::of("vmin"))), (self.vmax, Some(LimitField::of("vmax"))));
        let ld = if self.kturb != 0.0 { self.ldref / self.kturb } else { 0.0 };
        // FSRT0 = min(PI0, cap): the PI output is affine in Ldref, the cap follows VMAX
        // (see the decision on the load-limiter cap); either way the bound has a source.
        let pi0 = self.kpload * (ld + self.wfnl - fsr0) + fsr0;
        let cap = self.load_limit_cap();
        let fsrt_from = if pi0 <= cap {
            (self.kturb != 0.0 && self.kpload != 0.0)
                .then(|| LimitField::scaled("ldref", self.kpload / self.kturb, self.kpload * (self.wfnl - fsr0) + fsr0))
        } else {
            Some(LimitField::of("vmax"))
        };
        check_limit_fields(violations, "FSRT", fsr0, (f64::NEG_INFINITY, None), (pi0.min(cap), fsrt_from));
        if self.ka != 0.0 {
            let from = LimitField::scaled("aset", self.ka * ACC_LIMITER_T, fsr0);
            check_limit_fields(violations, "FSRA", fsr0, (f64::NEG_INFINITY, None), (x[FSRA], Some(from)));
        }

        match self.rselect {
            1 => self.r * pe0,
            -1 | -2 => self.r * fsr0,
            _ => 0.0,
        }
    }

    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        let c = self.consts();
        self.pmech_from(&c, &self.signals(&c, x, inputs), inputs)
    }

    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) {
        let c = self.consts();
        self.derivatives_from(&c, &self.signals(&c, x, inputs), x, dx);
    }

    /// The signals (with their FSR loop) once for both.
    fn pmech_and_derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        self.pmech_and_derivatives_with(&self.consts(), x, inputs, dx)
    }
}

impl Ggov1Params {
    /// [`GovernorModel::pmech_and_derivatives`] with stored constants.
    pub fn pmech_and_derivatives_with(&self, c: &Ggov1Consts, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        let s = self.signals(c, x, inputs);
        self.derivatives_from(c, &s, x, dx);
        self.pmech_from(c, &s, inputs)
    }

    #[inline(always)]
    fn pmech_from(&self, c: &Ggov1Consts, s: &Ggov1Signals, inputs: &GovernorInputs) -> f64 {
        let damping = if self.dm > 0.0 { self.dm * inputs.speed_dev } else { 0.0 };
        (s.tb.y - damping) / self.base_ratio(c, inputs.mbase_mva)
    }

    #[inline(always)]
    fn derivatives_from(&self, c: &Ggov1Consts, s: &Ggov1Signals, x: &[f64], dx: &mut [f64]) {
        dx[PE] = s.pe.dx;
        dx[XD] = s.d.dx;
        dx[XI] = if self.kpgov != 0.0 { self.kigov * s.err + c.kigov_over_kpgov * (s.fsr - s.fsrn) } else { self.kigov * s.err };
        dx[ACT] = if self.tact != 0.0 { limit((s.fsr - s.act) * c.inv_tact, self.rclose, self.ropen) } else { 0.0 };
        dx[TB] = s.tb.dx;
        dx[TS] = s.ts.dx;
        dx[TEXM] = s.texm.dx;
        dx[XL] = if self.kpload != 0.0 { c.kiload_over_kpload * (s.fsr - x[XL]) } else { self.kiload * s.load_err };
        dx[MW] = s.mw.dx;
        dx[ACC] = s.acc.dx;
        dx[FSRA] = if self.ka != 0.0 { self.ka * (self.aset - s.acc.y) + (s.fsr - x[FSRA]) / ACC_LIMITER_T } else { 0.0 };
        dx[PMWSET] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{GovernorParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  1048 'GGOV1' 1  1  1  0.04  1  0.05  -0.05  10  2  0  1  1  0.15  0.1289  1.3041  0.2  0.5  0  0  3  1  1  1  0  0.1  -0.1  0  0.01  10  0.1  390.24  0  4  5  99  -99  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Governor(GovernorParams::Ggov1(p)) = parse_one(RECORD) else {
            panic!("not a GGOV1 record");
        };
        assert_eq!(p.rselect, 1);
        assert_eq!(p.flag, 1);
        assert_eq!(p.r, 0.04);
        assert_eq!(p.kpgov, 10.0);
        assert_eq!(p.vmin, 0.15);
        assert_eq!(p.tfload, 3.0);
        assert_eq!(p.ropen, 0.1);
        assert_eq!(p.trate, 390.24);
        assert_eq!(p.rdown, -99.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Ggov1Params::ICON_COUNT, Ggov1Params::CON_COUNT), (2, 33));
        for n in [Ggov1Params::VALUE_COUNT - 1, Ggov1Params::VALUE_COUNT + 1] {
            let e = Ggov1Params::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use crate::models::governor::test_support::{max_abs_derivative, simulate};
    use crate::models::interface::{GovernorInputs, GovernorModel};

    fn params() -> Ggov1Params {
        let ModelParams::Governor(GovernorParams::Ggov1(p)) = parse_one(RECORD) else { unreachable!() };
        p
    }

    fn at_equilibrium(p: &Ggov1Params, pmech0: f64, mbase: f64) -> (Vec<f64>, GovernorInputs, Vec<LimitViolation>) {
        let mut inputs = GovernorInputs { speed_dev: 0.0, pelec: pmech0, mbase_mva: mbase, pref: f64::NAN, delayed: 0.0 };
        let mut x = vec![f64::NAN; p.n_states()];
        let mut v = Vec::new();
        inputs.pref = p.init(pmech0, &inputs, &mut x, &mut v);
        (x, inputs, v)
    }

    fn fsr0(p: &Ggov1Params, pmech_t0: f64) -> f64 {
        pmech_t0 / p.kturb + p.wfnl
    }

    #[test]
    fn init_is_an_equilibrium_on_trate_and_other_bases() {
        let p = params();
        // Trate = MBASE (as in ACTIVSg2000), a larger MBASE, and Trate = 0 (MBASE).
        for (p, mbase) in [(p.clone(), 390.24), (p.clone(), 450.0), (Ggov1Params { trate: 0.0, ..p }, 450.0)] {
            for pm in [0.5, 0.7, 0.8] {
                let (x, inputs, v) = at_equilibrium(&p, pm, mbase);
                assert!(v.is_empty(), "{v:?}");
                assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10, "mbase {mbase} pm {pm}");
                assert!((p.pmech(&x, &inputs) - pm).abs() < 1e-10);
                let k = if p.trate > 0.0 { mbase / p.trate } else { 1.0 };
                assert!((inputs.pref - p.r * pm * k).abs() < 1e-14);
                assert!((x[3] - fsr0(&p, pm * k)).abs() < 1e-14);
            }
        }
        assert_eq!(GovernorParams::Ggov1(params()).model().model_name(), "GGOV1");
    }

    #[test]
    fn other_feedback_selections_start_steady() {
        for rselect in [-2, -1, 0] {
            let p = Ggov1Params { rselect, ..params() };
            let (x, inputs, v) = at_equilibrium(&p, 0.7, 390.24);
            assert!(v.is_empty());
            assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10, "rselect {rselect}");
            assert!((p.pmech(&x, &inputs) - 0.7).abs() < 1e-10);
        }
        // Tact = 0 (pass-through actuator, loop solved by iteration) too.
        let p = Ggov1Params { tact: 0.0, rselect: -2, ..params() };
        let (x, inputs, _) = at_equilibrium(&p, 0.7, 390.24);
        assert!(max_abs_derivative(&p, &x, &inputs) < 1e-10);
        assert!((p.pmech(&x, &inputs) - 0.7).abs() < 1e-10);
    }

    #[test]
    fn speed_drop_opens_the_valve_through_the_pid_and_the_acceleration_limiter() {
        // With the acceleration limiter off, FSRN is selected: dx_act = Kpgov·|Δω|/Tact.
        let p = Ggov1Params { ka: 0.0, ..params() };
        let (x, mut inputs, _) = at_equilibrium(&p, 0.7, 390.24);
        inputs.speed_dev = -0.001;
        let mut dx = vec![0.0; p.n_states()];
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[3] - p.kpgov * 0.001 / p.tact).abs() < 1e-12, "{dx:?}");
        assert!((dx[2] - p.kigov * 0.001).abs() < 1e-12, "governor integral {}", dx[2]);
        // −0.01 asks for more than Ropen.
        inputs.speed_dev = -0.01;
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[3] - p.ropen).abs() < 1e-12);

        // With the ACTIVSg2000 limiter (Ka = 10, Aset = 0.01) the valve opens first by
        // Ka·T_acc·Aset (FSRA is the lowest input), and FSRA then rises at Ka·(Aset − acc).
        let p = params();
        let (x, mut inputs, _) = at_equilibrium(&p, 0.7, 390.24);
        inputs.speed_dev = -0.01;
        p.derivatives(&x, &inputs, &mut dx);
        let margin = p.ka * ACC_LIMITER_T * p.aset;
        assert!((dx[3] - margin / p.tact).abs() < 1e-12, "{dx:?}");
        let acc = -0.01 / p.ta;
        assert!((dx[10] - p.ka * (p.aset - acc)).abs() < 1e-9, "{dx:?}");
    }

    #[test]
    fn pref_step_acts_like_a_speed_drop() {
        let p = Ggov1Params { ka: 0.0, ..params() };
        let (x, mut inputs, _) = at_equilibrium(&p, 0.7, 390.24);
        inputs.pref += 0.001;
        let mut dx = vec![0.0; p.n_states()];
        p.derivatives(&x, &inputs, &mut dx);
        assert!((dx[3] - p.kpgov * 0.001 / p.tact).abs() < 1e-12);
    }

    #[test]
    fn valve_stays_within_vmax_and_the_load_limit() {
        let p = params();
        // A large speed drop: FSR is held at Vmax and the stroke never passes it, rising at
        // no more than Ropen.
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.8, 390.24);
        inputs.speed_dev = -0.05;
        let (mut max_act, mut prev) = (f64::MIN, x[3]);
        simulate(&p, &mut x, &inputs, 1e-3, 60.0, |x, _| {
            assert!((x[3] - prev) / 1e-3 <= p.ropen + 1e-9);
            prev = x[3];
            max_act = max_act.max(x[3]);
        });
        assert!(max_act <= p.vmax + 1e-12 && max_act > p.vmax - 1e-4, "{max_act}");
        // A smaller sustained drop: the load limiter stops the valve where the temperature
        // signal wf = x_act·(1 + Δω) reaches Ldref/Kturb + Wfnl, below Vmax.
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.8, 390.24);
        inputs.speed_dev = -0.01;
        simulate(&p, &mut x, &inputs, 1e-3, 150.0, |_, _| ());
        let limit = (p.ldref / p.kturb + p.wfnl) / (1.0 + inputs.speed_dev);
        assert!(limit < p.vmax);
        assert!((x[3] - limit).abs() < 1e-4, "{} vs {limit}", x[3]);
    }

    #[test]
    fn fsr_above_vmax_at_init_is_reported_not_moved() {
        // ACTIVSg2000 bus 4083 (shipped ACTIVSg2000.dyr): FSR0 = 1.0005 with Vmax = 1.
        let p = params();
        let pm = (1.0005 - p.wfnl) * p.kturb;
        let (x, _, v) = at_equilibrium(&p, pm, 390.24);
        assert!((x[3] - 1.0005).abs() < 1e-12);
        assert!(v.iter().any(|v| v.quantity == "FSR" && v.high == 1.0), "{v:?}");
        assert!(v.iter().any(|v| v.quantity == "FSRT"), "{v:?}");
    }

    #[test]
    fn isolated_machine_settles_on_the_droop_after_a_load_step() {
        // 2H dΔω/dt = PMECH − PELEC with PELEC = load: the PELEC feedback (Rselect = 1) closes
        // the loop and the speed settles at −R·ΔP (turbine base = MBASE here).
        let p = params();
        let (mut x, mut inputs, _) = at_equilibrium(&p, 0.6, 390.24);
        inputs.pelec = 0.7;
        let (h, dt) = (4.0, 1e-3);
        let mut dx = vec![0.0; p.n_states()];
        for _ in 0..(120.0 / dt) as usize {
            let pm = p.pmech(&x, &inputs);
            p.derivatives(&x, &inputs, &mut dx);
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += dt * di;
            }
            p.enforce_limits(&mut x);
            inputs.speed_dev += dt * (pm - inputs.pelec) / (2.0 * h);
        }
        assert!((inputs.speed_dev + p.r * 0.1).abs() < 1e-5, "{}", inputs.speed_dev);
        assert!((p.pmech(&x, &inputs) - 0.7).abs() < 1e-5);
    }

    /// ACTIVSg2000 buses 4083 and 5423 start with FSR0 = 1.0005 and 1.0062 above VMAX = 1. The
    /// FSR violation names VMAX; the load limiter's cap (max(1, VMAX)) makes the FSRT violation
    /// name VMAX too, so the policy removes both and the units start at rest. Before, the fixed
    /// 1.0 cap stayed and pulled FSR down at t = 0+ (dFSRA/dt = −0.6 /s at bus 5423).
    #[test]
    fn activsg2000_units_above_vmax_start_at_rest_once_widened() {
        let cases = [
            ("  4083 'GGOV1' 1  1  1  0.04  1  0.05  -0.05  10  2  0  1  1  0.15  0.5  1.008  0.1761  0.5  0  0  3  1  0.67  1  0  0.1  -0.1  0  0.01  10  0.1  292.08  0  4  5  99  -99  /", 0.8310052040536839, 292.08),
            ("  5423 'GGOV1' 1  1  1  0.04  1  0.05  -0.05  10  3.3902  0  1  1  0.15  0.5  1.0308  0.2  0.5  0  0  3  2  0.2  1  0  0.1  -0.1  0  0.01  10  0.1  14.88  0  4  5  99  -99  /", 0.8309811827956988, 14.88),
        ];
        for (rec, pmech0, mbase) in cases {
            let ModelParams::Governor(GovernorParams::Ggov1(p)) = parse_one(rec) else { panic!() };
            let (_, _, v) = at_equilibrium(&p, pmech0, mbase);
            let names: Vec<_> = v.iter().map(|v| v.quantity).collect();
            assert_eq!(names, ["FSR", "FSRT"], "{v:?}");
            assert!(v.iter().all(|v| v.high_from.map(|f| f.field) == Some("vmax")), "{v:?}");
            let ModelParams::Governor(GovernorParams::Ggov1(w)) =
                ModelParams::Governor(GovernorParams::Ggov1(p.clone())).with_limits_widened(&v)
            else {
                panic!()
            };
            let (x, inputs, left) = at_equilibrium(&w, pmech0, mbase);
            assert!(left.is_empty(), "{left:?}");
            let mut dx = vec![f64::NAN; w.n_states()];
            w.derivatives(&x, &inputs, &mut dx);
            assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
            assert!((w.pmech(&x, &inputs) - pmech0).abs() < 1e-12);
        }
        // The cap is the diagram's 1.0 whenever VMAX ≤ 1.
        let p = params();
        assert_eq!(p.load_limit_cap(), 1.0);
    }
}
