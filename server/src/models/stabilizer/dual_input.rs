//! The signal chain the IEEE dual-input stabilizers share (PSS2A, PSS2B, PSS2C;
//! IEEE 421.5; docs/models.md#dual-input-stabilizers): two input paths of washouts and a lag, the ramp-tracking filter, the
//! gain and a chain of two to four lead-lags, then the output clamp. Each model file maps its
//! record onto a [`DualInputChain`] and adds what is its own (PSS2C's output switch).
//!
//! ```text
//! u1' = clamp(u1, VS1MIN, VS1MAX)        u2' = clamp(u2, VS2MIN, VS2MAX)   (PSS2B/C; none in PSS2A)
//! path 1: y1 = u1' ─► sTW1/(1+sTW1) ─► sTW2/(1+sTW2) ─► 1/(1+sT6)
//! path 2: y2 = u2' ─► sTW3/(1+sTW3) ─► sTW4/(1+sTW4) ─► KS2/(1+sT7)
//! yR = [(1+sT8)/(1+sT9)^M]^N of (y1 + KS3·y2)           (M = 0 or N = 0: yR = y1 + KS3·y2)
//! VST = Π (1+sTlead)/(1+sTlag) of KS1·(yR − y2)          2 (PSS2A), 3 (PSS2B), 4 (PSS2C) lead-lags
//! VOTHSG = clamp(VST, VSTMIN, VSTMAX)                    static clamp
//! ```
//!
//! * Inputs by code: 1 Δω, 2 bus frequency deviation (as the engine supplies it), 3 PELEC,
//!   4 PMECH − PELEC (pu on MBASE), 5 ETERM. Codes 6 (d|V|/dt), 7 (PSS2C's compensated
//!   frequency) and a remote bus are not implemented: the models refuse them.
//! * A zero TW2, TW4 bypasses that washout (output = input); T6 = 0, T7 = 0 bypass the lags
//!   (KS2 stays); a zero lag time constant bypasses its lead-lag; TW1, TW3 must be > 0.
//! * The ramp-tracking filter is N copies of M lags 1/(1+sT9), the last one with the lead
//!   (1+sT8) on top (`blocks::lead_lag`); T9 = 0 makes it a gain of 1. It has 8 states, of
//!   which M·N are used.
//! * The input clamps are static, before the first washouts (IEEE 421.5-2005 PSS2B; PSS/E Model Library:
//!   PSS2B; docs/models.md#pss2b): the washout states start at the clamped steady inputs.
//! * Init: the first washouts at the steady (clamped) inputs, every other state at 0: output 0.

use crate::models::blocks::{lag, lead_lag, washout, BlockOut};
use crate::models::interface::StabilizerInputs;
use crate::models::params::{limits_ordered, positive, ParamError};

/// State slots, in the order every dual-input model lays them out (its own states follow).
pub(crate) const W1: usize = 0;
pub(crate) const W2: usize = 1;
pub(crate) const L1: usize = 2;
pub(crate) const W3: usize = 3;
pub(crate) const W4: usize = 4;
pub(crate) const L2: usize = 5;
pub(crate) const RTF: usize = 6;
/// The first lead-lag; the others follow it.
pub(crate) const LL1: usize = 14;
/// Most ramp-tracking-filter states.
pub(crate) const RTF_STATES: usize = 8;

/// The parameters of one dual-input chain, copied out of a PSS2A/B/C record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DualInputChain {
    /// Input codes and remote buses of the two paths.
    pub ics: [i64; 2],
    pub rembus: [i64; 2],
    /// Ramp-tracking filter order M and power N.
    pub m: i64,
    pub n: i64,
    pub tw1: f64,
    pub tw2: f64,
    pub t6: f64,
    pub tw3: f64,
    pub tw4: f64,
    pub t7: f64,
    pub ks2: f64,
    pub ks3: f64,
    pub t8: f64,
    pub t9: f64,
    pub ks1: f64,
    /// (lead, lag) time constants of the lead-lags, the first `n_leadlags` used.
    pub leadlags: [(f64, f64); 4],
    pub n_leadlags: usize,
    /// Input clamps (min, max) of the two paths; (−∞, ∞) for none.
    pub vs: [(f64, f64); 2],
    /// Output clamp (min, max).
    pub vst: (f64, f64),
}

impl DualInputChain {
    /// The checks of every PSS2x record, reported under `m`: the first washout of each input
    /// divides its path, and the input and output clamps are the right way round (PSS2A has no
    /// input clamps: (−∞, ∞) passes).
    pub(crate) fn check(&self, m: &'static str) -> Result<(), ParamError> {
        positive(m, "TW1", self.tw1, "the first washout of input 1")?;
        positive(m, "TW3", self.tw3, "the first washout of input 2")?;
        limits_ordered(m, ("VS1MIN", self.vs[0].0), ("VS1MAX", self.vs[0].1))?;
        limits_ordered(m, ("VS2MIN", self.vs[1].0), ("VS2MAX", self.vs[1].1))?;
        limits_ordered(m, ("VSTMIN", self.vst.0), ("VSTMAX", self.vst.1))
    }
}

/// `clamp` with bounds given in either order.
fn clamp_either(v: f64, (a, b): (f64, f64)) -> f64 {
    v.clamp(a.min(b), b.max(a))
}

/// A washout sTW/(1+sTW) (unit high-frequency gain), bypassed (y = u) when TW = 0.
fn washout_or_bypass(x: f64, u: f64, tw: f64) -> BlockOut {
    if tw == 0.0 {
        BlockOut { y: u, dx: 0.0 }
    } else {
        washout(x, u, tw, tw)
    }
}

impl DualInputChain {
    /// States of the chain (the model's own follow): 16 with two lead-lags, one more for each
    /// further lead-lag.
    pub(crate) fn n_states(&self) -> usize {
        LL1 + self.n_leadlags
    }

    /// True when both input codes (and remote buses) are ones this implementation reads, and the
    /// ramp-tracking filter fits its 8 states.
    pub(crate) fn input_supported(&self) -> bool {
        let ok = |code: i64, bus: i64| matches!(code, 1..=4) || (code == 5 && bus == 0);
        ok(self.ics[0], self.rembus[0])
            && ok(self.ics[1], self.rembus[1])
            && self.rtf_order() <= RTF_STATES as i64
            && self.m >= 0
            && self.n >= 0
    }

    fn rtf_order(&self) -> i64 {
        if self.m == 0 || self.n == 0 || self.t9 == 0.0 {
            0
        } else {
            self.m * self.n
        }
    }

    /// The clamped input of path `k` (0 or 1).
    fn input(&self, k: usize, inputs: &StabilizerInputs) -> f64 {
        let u = match self.ics[k] {
            1 => inputs.speed_dev,
            2 => inputs.bus_freq_dev,
            3 => inputs.pelec,
            4 => inputs.pmech - inputs.pelec,
            5 => inputs.eterm,
            _ => 0.0,
        };
        clamp_either(u, self.vs[k])
    }

    /// Sets the chain's states at steady state for `inputs` (output 0).
    pub(crate) fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]) {
        x[..self.n_states()].fill(0.0);
        x[W1] = self.input(0, inputs);
        x[W3] = self.input(1, inputs);
    }

    /// The unlimited output VST, and the derivatives of the chain's states.
    pub(crate) fn evaluate(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        let w1 = washout(x[W1], self.input(0, inputs), self.tw1, self.tw1);
        let w2 = washout_or_bypass(x[W2], w1.y, self.tw2);
        let l1 = lag(x[L1], w2.y, 1.0, self.t6);
        let w3 = washout(x[W3], self.input(1, inputs), self.tw3, self.tw3);
        let w4 = washout_or_bypass(x[W4], w3.y, self.tw4);
        let l2 = lag(x[L2], w4.y, self.ks2, self.t7);
        // Ramp-tracking filter: N stages of M lags, the last lag of each stage with the lead.
        let mut y = l1.y + self.ks3 * l2.y;
        dx[RTF..RTF + RTF_STATES].fill(0.0);
        if self.rtf_order() > 0 {
            let (m, n) = (self.m as usize, self.n as usize);
            for stage in 0..n {
                for k in 0..m {
                    let s = RTF + stage * m + k;
                    let t8 = if k + 1 == m { self.t8 } else { 0.0 };
                    let b = lead_lag(x[s], y, t8, self.t9);
                    dx[s] = b.dx;
                    y = b.y;
                }
            }
        }
        let mut v = self.ks1 * (y - l2.y);
        for (k, &(lead, lag_t)) in self.leadlags[..self.n_leadlags].iter().enumerate() {
            let b = lead_lag(x[LL1 + k], v, lead, lag_t);
            dx[LL1 + k] = b.dx;
            v = b.y;
        }
        dx[W1] = w1.dx;
        dx[W2] = w2.dx;
        dx[L1] = l1.dx;
        dx[W3] = w3.dx;
        dx[W4] = w4.dx;
        dx[L2] = l2.dx;
        v
    }

    /// The output clamp.
    pub(crate) fn limited(&self, vst: f64) -> f64 {
        clamp_either(vst, self.vst)
    }
}
