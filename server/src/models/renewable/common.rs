//! The electrical-control equations REECA1 and REECB1 share (WECC REEC_A, REEC_B; docs/models.md#reeca1, docs/models.md#reecb1):
//! both models hand their parameters to [`ReecCore`], REECA1 with its voltage-dependent current
//! limits (VDL1, VDL2) and its voltage bias Vref1. The transfer-function blocks themselves live
//! in [`crate::models::blocks`].

use crate::models::blocks::{deadband, pi_nonwindup};
use crate::models::interface::{check_limit, CurrentCommands, ElectricalControlInputs, LimitViolation, PlantReferences};
use crate::models::params::{limits_ordered, ParamError};

/// State names of both electrical controllers. The last two hold what initialisation derives
/// (the dip-injection reference and the power-factor angle): constant, zero derivatives.
pub const REEC_STATES: &[&str] = &["vt_filt", "pe_filt", "q_pi", "v_pi", "iq_lag", "pord", "vref0", "pfaref"];
const VT: usize = 0;
const PE: usize = 1;
const QPI: usize = 2;
const VPI: usize = 3;
const IQL: usize = 4;
const PORD: usize = 5;
const VREF0: usize = 6;
const PFA: usize = 7;

/// A voltage-dependent current limit: piecewise linear through up to four (V, I) points,
/// constant beyond the end points. The points are used while their voltages increase; the rest
/// (unused points are usually left at 0) are dropped. No point: no limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VdlTable {
    points: [(f64, f64); 4],
    len: usize,
}

impl VdlTable {
    pub fn new(points: [(f64, f64); 4]) -> Self {
        let mut len = 1;
        while len < 4 && points[len].0 > points[len - 1].0 {
            len += 1;
        }
        Self { points, len }
    }

    /// The limit at voltage `v`.
    pub fn at(&self, v: f64) -> f64 {
        let p = &self.points[..self.len];
        if v <= p[0].0 {
            return p[0].1;
        }
        for w in p.windows(2) {
            if v <= w[1].0 {
                return w[0].1 + (w[1].1 - w[0].1) * (v - w[0].0) / (w[1].0 - w[0].0);
            }
        }
        p[self.len - 1].1
    }
}

/// The parameters of one REEC evaluation (REECB1: no tables, no bias).
#[derive(Debug, Clone, Copy)]
pub struct ReecCore {
    pub pfflag: i64,
    pub vflag: i64,
    pub qflag: i64,
    pub pqflag: i64,
    pub vdip: f64,
    pub vup: f64,
    pub trv: f64,
    pub dbd1: f64,
    pub dbd2: f64,
    pub kqv: f64,
    pub iqh1: f64,
    pub iql1: f64,
    pub vref0: f64,
    pub tp: f64,
    pub qmax: f64,
    pub qmin: f64,
    pub vmax: f64,
    pub vmin: f64,
    pub kqp: f64,
    pub kqi: f64,
    pub kvp: f64,
    pub kvi: f64,
    pub tiq: f64,
    pub dpmax: f64,
    pub dpmin: f64,
    pub pmax: f64,
    pub pmin: f64,
    pub imax: f64,
    pub tpord: f64,
    /// REECA1's voltage bias of the VFLAG = 0 path (0 for REECB1).
    pub vref1: f64,
    /// REECA1's VDL1 (reactive) and VDL2 (active) current limits (None for REECB1).
    pub vdl: Option<(VdlTable, VdlTable)>,
}

fn ordered(a: f64, b: f64) -> (f64, f64) {
    (a.min(b), a.max(b))
}

fn filtered(x: f64, u: f64, t: f64) -> (f64, f64) {
    if t == 0.0 {
        (u, 0.0)
    } else {
        (x, (u - x) / t)
    }
}

impl ReecCore {
    /// The checks of the electrical-control record (REECA1's and REECB1's shared part), reported
    /// under `m`: its limit pairs the right way round.
    pub(crate) fn check(&self, m: &'static str) -> Result<(), ParamError> {
        limits_ordered(m, ("Vdip", self.vdip), ("Vup", self.vup))?;
        limits_ordered(m, ("Iql1", self.iql1), ("Iqh1", self.iqh1))?;
        limits_ordered(m, ("Qmin", self.qmin), ("Qmax", self.qmax))?;
        limits_ordered(m, ("Vmin", self.vmin), ("Vmax", self.vmax))?;
        limits_ordered(m, ("dPmin", self.dpmin), ("dPmax", self.dpmax))?;
        limits_ordered(m, ("Pmin", self.pmin), ("Pmax", self.pmax))?;
        limits_ordered(m, ("dbd1", self.dbd1), ("dbd2", self.dbd2))
    }

    pub fn in_dip(&self, vt: f64) -> bool {
        vt < self.vdip || vt > self.vup
    }

    /// The reactive-current injection Iqv of the voltage-dip logic (before the dip switch).
    pub fn iqv(&self, vref0: f64, vt_filt: f64) -> f64 {
        let (lo, hi) = ordered(self.iql1, self.iqh1);
        (self.kqv * deadband(vref0 - vt_filt, self.dbd1, self.dbd2)).clamp(lo, hi)
    }

    /// The limits (Iqmax, Ipmax) before the priority axis is known: Imax, or the VDL tables at
    /// `vt_filt` where they are lower.
    fn axis_limits(&self, vt_filt: f64) -> (f64, f64) {
        match &self.vdl {
            Some((q, p)) => (q.at(vt_filt).min(self.imax), p.at(vt_filt).min(self.imax)),
            None => (self.imax, self.imax),
        }
    }

    /// The commands at state `x` and inputs `u`, with the derivatives into `dx`.
    pub fn evaluate(&self, x: &[f64], u: &ElectricalControlInputs, dx: &mut [f64]) -> CurrentCommands {
        dx[..REEC_STATES.len()].iter_mut().for_each(|d| *d = 0.0);
        let dip = self.in_dip(u.vt);
        let hold = |d: f64| if dip { 0.0 } else { d };
        let (vf, dvf) = filtered(x[VT], u.vt, self.trv);
        dx[VT] = dvf;
        let (pe, dpe) = filtered(x[PE], u.pelec, self.tp);
        dx[PE] = dpe;
        let vp = vf.max(0.01);
        // Active path: Pord, a non-windup lag of Pref with rate limits, frozen in a dip.
        let (pmin, pmax) = ordered(self.pmin, self.pmax);
        let pord = if self.tpord == 0.0 {
            u.pref.clamp(pmin, pmax)
        } else {
            let (rmin, rmax) = ordered(self.dpmin, self.dpmax);
            let mut d = ((u.pref - x[PORD]) / self.tpord).clamp(rmin, rmax);
            if (x[PORD] >= pmax && d > 0.0) || (x[PORD] <= pmin && d < 0.0) {
                d = 0.0;
            }
            dx[PORD] = hold(d);
            x[PORD].clamp(pmin, pmax)
        };
        let ip_wanted = pord / vp;
        // Current limits: the priority axis first.
        let (q_axis, p_axis) = self.axis_limits(vf);
        let imax2 = self.imax * self.imax;
        let (mut iqmax, mut ipmax) = (q_axis, p_axis);
        let mut ipcmd = 0.0;
        if self.pqflag == 1 {
            ipcmd = ip_wanted.clamp(0.0, ipmax.max(0.0));
            iqmax = q_axis.min((imax2 - ipcmd * ipcmd).max(0.0).sqrt());
        }
        // Reactive path.
        let qsel = if self.pfflag == 1 { pe * x[PFA].tan() } else { u.qext };
        let iqinj = if dip { self.iqv(x[VREF0], vf) } else { 0.0 };
        let iqmax = iqmax.max(0.0);
        let iq_q = if self.qflag == 0 {
            let target = qsel / vp;
            if self.tiq == 0.0 {
                target
            } else {
                dx[IQL] = hold((target - x[IQL]) / self.tiq);
                x[IQL]
            }
        } else {
            let (vmin, vmax) = ordered(self.vmin, self.vmax);
            let vcmd = if self.vflag == 1 {
                let (qmin, qmax) = ordered(self.qmin, self.qmax);
                let b = pi_nonwindup(x[QPI], qsel.clamp(qmin, qmax) - u.qelec, self.kqp, self.kqi, vmin, vmax);
                dx[QPI] = hold(b.dx);
                b.y
            } else {
                (self.vref1 + qsel).clamp(vmin, vmax)
            };
            let b = pi_nonwindup(x[VPI], vcmd - vf, self.kvp, self.kvi, -iqmax, iqmax);
            dx[VPI] = hold(b.dx);
            b.y
        };
        let iqcmd = (iq_q + iqinj).clamp(-iqmax, iqmax);
        if self.pqflag != 1 {
            ipmax = p_axis.min((imax2 - iqcmd * iqcmd).max(0.0).sqrt());
            ipcmd = ip_wanted.clamp(0.0, ipmax.max(0.0));
        }
        CurrentCommands { ipcmd, iqcmd }
    }

    /// Sets the states at equilibrium for the converter's commands `cmd0` and returns the
    /// references that hold them (see the models' documentation).
    pub fn init(
        &self,
        u: &ElectricalControlInputs,
        cmd0: &CurrentCommands,
        x: &mut [f64],
        violations: &mut Vec<LimitViolation>,
    ) -> PlantReferences {
        let vt = u.vt;
        x[..REEC_STATES.len()].iter_mut().for_each(|s| *s = 0.0);
        x[VT] = vt;
        x[PE] = u.pelec;
        x[VREF0] = if self.vref0 == 0.0 { vt } else { self.vref0 };
        let vp = vt.max(0.01);
        let pord = cmd0.ipcmd * vp;
        x[PORD] = pord;
        check_limit(violations, "PORD", pord, self.pmin, self.pmax);
        let dip = self.in_dip(vt);
        if dip {
            check_limit(violations, "VOLTAGE DIP", vt, self.vdip, self.vup);
        }
        let iqinj = if dip { self.iqv(x[VREF0], vt) } else { 0.0 };
        let iq_q = cmd0.iqcmd - iqinj;
        let qsel = if self.qflag == 0 {
            x[IQL] = iq_q;
            iq_q * vp
        } else {
            x[VPI] = iq_q;
            check_limit(violations, "VCMD", vt, self.vmin, self.vmax);
            if self.vflag == 1 {
                x[QPI] = vt;
                check_limit(violations, "QSEL", u.qelec, self.qmin, self.qmax);
                u.qelec
            } else {
                vt - self.vref1
            }
        };
        x[PFA] = if self.pfflag == 1 { qsel.atan2(u.pelec) } else { 0.0 };
        // The current limiter at the initial point.
        let (q_axis, p_axis) = self.axis_limits(vt);
        let imax2 = self.imax * self.imax;
        let (iqmax, ipmax) = if self.pqflag == 1 {
            (q_axis.min((imax2 - cmd0.ipcmd * cmd0.ipcmd).max(0.0).sqrt()), p_axis)
        } else {
            (q_axis, p_axis.min((imax2 - cmd0.iqcmd * cmd0.iqcmd).max(0.0).sqrt()))
        };
        check_limit(violations, "IQCMD", cmd0.iqcmd, -iqmax, iqmax);
        check_limit(violations, "IPCMD", cmd0.ipcmd, 0.0, ipmax);
        PlantReferences { pref: pord, qext: qsel }
    }

    /// Clamps the states behind non-windup limits that depend on parameters only.
    pub fn enforce_limits(&self, x: &mut [f64]) {
        if self.tpord != 0.0 {
            let (lo, hi) = ordered(self.pmin, self.pmax);
            x[PORD] = x[PORD].clamp(lo, hi);
        }
        if self.qflag == 1 && self.vflag == 1 {
            let (lo, hi) = ordered(self.vmin, self.vmax);
            x[QPI] = x[QPI].clamp(lo, hi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vdl_tables_interpolate_and_drop_unused_points() {
        let t = VdlTable::new([(0.2, 0.5), (0.5, 1.0), (0.9, 1.1), (0.0, 0.0)]);
        assert_eq!((t.at(0.1), t.at(0.5), t.at(2.0)), (0.5, 1.0, 1.1));
        assert!((t.at(0.7) - 1.05).abs() < 1e-12);
        // GridPACK's sample record: (-1, 1), (2, 1), then zeros: a constant 1.
        let t = VdlTable::new([(-1.0, 1.0), (2.0, 1.0), (0.0, 0.0), (0.0, 0.0)]);
        assert_eq!((t.at(0.5), t.at(3.0)), (1.0, 1.0));
    }
}
