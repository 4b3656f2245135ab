//! Transfer-function blocks shared by the models (docs/models.md#blocks-and-limiters,
//! docs/models.md#machine-saturation, docs/models.md#rectifier-regulation), written once.
//!
//! Each dynamic block is a pure function of its state `x` and input `u` that returns the block's
//! output and the state's derivative. A time constant of exactly zero bypasses the block (as PSS/E
//! does); the state is then unused and its derivative is zero.

/// `x` limited to the interval between `a` and `b`, whichever is the lower (data may give a
/// model's bounds the wrong way round); a NaN stays NaN. The same value as
/// `x.clamp(a.min(b), b.max(a))` (but for the sign of a zero bound), without the NaN handling of
/// `min` and `max` and the ordering check of `clamp`, which cost more than the limit itself in the
/// blocks that run at every evaluation.
#[inline]
pub fn limit(x: f64, a: f64, b: f64) -> f64 {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// Output and state derivative of a block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockOut {
    pub y: f64,
    pub dx: f64,
}

/// A time constant with its reciprocal, for models that compute their constants once
/// (a division costs as much as a dozen multiplications, and the blocks run in every evaluation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeConstant {
    pub t: f64,
    /// 1/T, or 0 when T = 0 (the block is bypassed).
    pub inv: f64,
}

impl TimeConstant {
    pub fn new(t: f64) -> Self {
        Self { t, inv: if t == 0.0 { 0.0 } else { 1.0 / t } }
    }
}

/// `y = K / (1 + sT) u`; the state is the output.
pub fn lag(x: f64, u: f64, k: f64, t: f64) -> BlockOut {
    lag_tc(x, u, k, TimeConstant::new(t))
}

/// [`lag`] with a precomputed time constant.
#[inline]
pub fn lag_tc(x: f64, u: f64, k: f64, t: TimeConstant) -> BlockOut {
    if t.t == 0.0 {
        return BlockOut { y: k * u, dx: 0.0 };
    }
    BlockOut { y: x, dx: (k * u - x) * t.inv }
}

/// Lag with non-windup limits [lo, hi]: the state is held inside the limits and leaves a limit as
/// soon as the input turns back. With T = 0 it is a clamped gain.
pub fn lag_nonwindup(x: f64, u: f64, k: f64, t: f64, lo: f64, hi: f64) -> BlockOut {
    if t == 0.0 {
        return BlockOut { y: limit(k * u, lo, hi), dx: 0.0 };
    }
    let mut dx = (k * u - x) / t;
    if (x >= hi && dx > 0.0) || (x <= lo && dx < 0.0) {
        dx = 0.0;
    }
    BlockOut { y: limit(x, lo, hi), dx }
}

/// [`lag_nonwindup`] with a precomputed time constant.
#[inline]
pub fn lag_nonwindup_tc(x: f64, u: f64, k: f64, t: TimeConstant, lo: f64, hi: f64) -> BlockOut {
    if t.t == 0.0 {
        return BlockOut { y: limit(k * u, lo, hi), dx: 0.0 };
    }
    let mut dx = (k * u - x) * t.inv;
    if (x >= hi && dx > 0.0) || (x <= lo && dx < 0.0) {
        dx = 0.0;
    }
    BlockOut { y: limit(x, lo, hi), dx }
}

/// Non-windup integrator `y = K/s u` with limits [lo, hi]: frozen at a limit when pushed outward.
pub fn integrator_nonwindup(x: f64, u: f64, k: f64, lo: f64, hi: f64) -> BlockOut {
    let mut dx = k * u;
    if (x >= hi && dx > 0.0) || (x <= lo && dx < 0.0) {
        dx = 0.0;
    }
    BlockOut { y: limit(x, lo, hi), dx }
}

/// Non-windup PI `y = Kp·u + Ki/s u` with limits [lo, hi] (docs/models.md#blocks-and-limiters): the output
/// is clamped, and the integrator is held inside the limits and frozen while pushed outward.
/// With Ki = 0 the state stays where it was set (a constant offset).
pub fn pi_nonwindup(x: f64, u: f64, kp: f64, ki: f64, lo: f64, hi: f64) -> BlockOut {
    let (lo, hi) = (lo.min(hi), hi.max(lo));
    let mut dx = ki * u;
    if (x >= hi && dx > 0.0) || (x <= lo && dx < 0.0) {
        dx = 0.0;
    }
    BlockOut { y: (kp * u + x.clamp(lo, hi)).clamp(lo, hi), dx }
}

/// PI `y = Kp·u + x` whose integrator (`dx = Ki·u`) is held so that the sum stays inside
/// [lo, hi]: the integrator's own limits are `[lo − Kp·u, hi − Kp·u]`, frozen there when pushed
/// outward (non-windup on the sum, as in IEEE 421.5's ST4B regulator and PSS/E's EXPIC1). Unlike
/// [`pi_nonwindup`], the output is not clamped on its own: it leaves [lo, hi] only through the
/// proportional part while the integrator sits at its limit.
pub fn pi_nonwindup_sum(x: f64, u: f64, kp: f64, ki: f64, lo: f64, hi: f64) -> BlockOut {
    let p = kp * u;
    let i = integrator_nonwindup(x, u, ki, lo - p, hi - p);
    BlockOut { y: p + i.y, dx: i.dx }
}

/// Deadband without a jump at its edges (docs/models.md#blocks-and-limiters; d1 ≤ 0 ≤ d2): `x − d2` above
/// d2, `x − d1` below d1, 0 in between.
pub fn deadband(x: f64, d1: f64, d2: f64) -> f64 {
    if x > d2 {
        x - d2
    } else if x < d1 {
        x - d1
    } else {
        0.0
    }
}

/// `y = (1 + sT1) / (1 + sT2) u`. T2 = 0 bypasses the block (y = u). The state is the lag part;
/// at steady state x = u = y.
pub fn lead_lag(x: f64, u: f64, t1: f64, t2: f64) -> BlockOut {
    lead_lag_tc(x, u, t1, TimeConstant::new(t2))
}

/// [`lead_lag`] with a precomputed lag time constant.
#[inline]
pub fn lead_lag_tc(x: f64, u: f64, t1: f64, t2: TimeConstant) -> BlockOut {
    if t2.t == 0.0 {
        return BlockOut { y: u, dx: 0.0 };
    }
    let rate = (u - x) * t2.inv;
    BlockOut { y: x + t1 * rate, dx: rate }
}

/// Second-order lead-lag `y = (1 + a1·s + a2·s²) / (1 + b1·s + b2·s²) u`
/// (docs/models.md#blocks-and-limiters), in controllable canonical form: the states are z and z' of `b2·z'' + b1·z' + z = u`,
/// and `y = z + a1·z' + a2·z''`. With b2 = 0 it is the first-order lead-lag (a2 dropped); with
/// b1 = b2 = 0 a gain of 1 (y = u; a1, a2 dropped). Unused states have zero derivatives. At
/// steady state z = u, z' = 0 and y = u.
pub fn lead_lag_2nd(z: [f64; 2], u: f64, a1: f64, a2: f64, b1: f64, b2: f64) -> (f64, [f64; 2]) {
    if b2 != 0.0 {
        let z2 = (u - z[0] - b1 * z[1]) / b2;
        (z[0] + a1 * z[1] + a2 * z2, [z[1], z2])
    } else if b1 != 0.0 {
        let z1 = (u - z[0]) / b1;
        (z[0] + a1 * z1, [z1, 0.0])
    } else {
        (u, [0.0, 0.0])
    }
}

/// Washout (rate feedback) `y = K s / (1 + sT) u`; at steady state x = u and y = 0. T must be > 0;
/// T = 0 gives y = 0.
pub fn washout(x: f64, u: f64, k: f64, t: f64) -> BlockOut {
    washout_tc(x, u, k, TimeConstant::new(t))
}

/// [`washout`] with a precomputed time constant.
#[inline]
pub fn washout_tc(x: f64, u: f64, k: f64, t: TimeConstant) -> BlockOut {
    if t.t == 0.0 {
        return BlockOut { y: 0.0, dx: 0.0 };
    }
    let rate = (u - x) * t.inv;
    BlockOut { y: k * rate, dx: rate }
}

/// A pure dead time `e^{−s·TD}` on a fixed integration step h (DEGOV's engine delay;
/// docs/models.md#blocks-and-limiters, docs/models.md#degov): the history of its input at the accepted steps, in a ring buffer whose size
/// (⌈TD/h⌉ + 2 samples) is fixed when the simulation is built; pushing and reading never allocate.
///
/// The output at time `t_k + s` (t_k the newest accepted step, 0 ≤ s ≤ h) is the input at
/// `t_k + s − TD`, interpolated linearly between the stored samples. When that instant lies after
/// t_k (TD < s, a dead time shorter than the step) it is interpolated between the newest sample
/// and the present input `u_now`, so TD = 0 gives the input itself.
#[derive(Debug, Clone, PartialEq)]
pub struct DeadTime {
    td: f64,
    h: f64,
    /// The samples at the accepted steps; `buf[head]` is the newest (time t_k), the one before it
    /// at `head − 1` (cyclically), and so on.
    buf: Vec<f64>,
    head: usize,
}

impl DeadTime {
    /// A dead time of `td` s (≥ 0) on step `h` s (> 0), its whole history at `initial` (the input's
    /// steady value at initialisation).
    pub fn new(td: f64, h: f64, initial: f64) -> Self {
        let td = td.max(0.0);
        let n = (td / h).ceil() as usize + 2;
        Self { td, h, buf: vec![initial; n], head: 0 }
    }

    /// The dead time, s.
    pub fn delay(&self) -> f64 {
        self.td
    }

    /// Samples held (the buffer's fixed length).
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Stores the input at a newly accepted step (one step h after the previous newest sample).
    pub fn push(&mut self, u: f64) {
        self.head = (self.head + 1) % self.buf.len();
        self.buf[self.head] = u;
    }

    /// The sample `k` steps before the newest (k = 0: the newest), k < capacity.
    fn back(&self, k: usize) -> f64 {
        let n = self.buf.len();
        self.buf[(self.head + n - k % n) % n]
    }

    /// The delayed input at time `t_k + s` (s ≥ 0 after the newest sample), where the input is
    /// `u_now`.
    pub fn read(&self, s: f64, u_now: f64) -> f64 {
        let before = self.td - s; // how long before t_k the wanted instant is
        if before <= 0.0 {
            if s <= 0.0 {
                return u_now;
            }
            let newest = self.back(0);
            return newest + (u_now - newest) * ((s - self.td) / s);
        }
        let steps = before / self.h;
        let i = (steps.floor() as usize).min(self.buf.len() - 2);
        let f = (steps - i as f64).clamp(0.0, 1.0);
        let (a, b) = (self.back(i), self.back(i + 1));
        a + (b - a) * f
    }

    /// Bytes of the history buffer.
    pub fn heap_bytes(&self) -> usize {
        self.buf.capacity() * std::mem::size_of::<f64>()
    }
}

/// PSS/E's quadratic saturation through two points (x1, S1), (x2, S2):
/// `SE(x) = B (x − A)² / x` for x > A, else 0. Used for machines (S(1.0), S(1.2)) and exciters
/// (E1, SE(E1), E2, SE(E2)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadraticSaturation {
    pub a: f64,
    pub b: f64,
}

impl QuadraticSaturation {
    /// None when the data switch saturation off: a zero factor, equal points, or a = 1.
    pub fn from_points(x1: f64, s1: f64, x2: f64, s2: f64) -> Option<Self> {
        if s1 <= 0.0 || s2 <= 0.0 || x1 == x2 || x1 <= 0.0 || x2 <= 0.0 {
            return None;
        }
        let a = (s1 * x1 / (s2 * x2)).sqrt();
        if (a - 1.0).abs() < 1e-12 {
            return None;
        }
        let big_a = x2 - (x1 - x2) / (a - 1.0);
        let big_b = s2 * x2 * (a - 1.0).powi(2) / (x1 - x2).powi(2);
        Some(Self { a: big_a, b: big_b })
    }

    /// `x · SE(x) = B (x − A)²` for x > A, else 0 (the extra field current / exciter feedback).
    pub fn excess(&self, x: f64) -> f64 {
        if x > self.a {
            self.b * (x - self.a).powi(2)
        } else {
            0.0
        }
    }

    /// The saturation factor SE(x).
    pub fn factor(&self, x: f64) -> f64 {
        if x > 0.0 {
            self.excess(x) / x
        } else {
            0.0
        }
    }
}

/// PSS/E's exponential machine saturation (GENROE, GENSAE; docs/models.md#exponential-saturation): the power law
/// through (1.0, S(1.0)) and (1.2, S(1.2)), `SE(x) = B·x^A` with `B = S(1.0)` and
/// `A = ln(S(1.2)/S(1.0)) / ln 1.2`. Like [`QuadraticSaturation::factor`] it is a factor that the
/// machine multiplies by a flux; it has no knee, so it is non-zero at every flux.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentialSaturation {
    pub a: f64,
    pub b: f64,
}

impl ExponentialSaturation {
    /// None when the data switch saturation off: S(1.0) ≤ 0 or S(1.2) ≤ 0 (as for the quadratic
    /// curve; ln of a non-positive ratio has no meaning).
    pub fn from_points(s10: f64, s12: f64) -> Option<Self> {
        if s10 <= 0.0 || s12 <= 0.0 {
            return None;
        }
        Some(Self { a: (s12 / s10).ln() / 1.2f64.ln(), b: s10 })
    }

    /// The saturation factor SE(x) (0 for x ≤ 0).
    pub fn factor(&self, x: f64) -> f64 {
        if x > 0.0 {
            self.b * x.powf(self.a)
        } else {
            0.0
        }
    }
}

/// The saturation curve of a machine's magnetising path: quadratic (GENROU, GENSAL) or
/// exponential (GENROE, GENSAE). The machine equations are the same for both.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MachineSaturation {
    Quadratic(QuadraticSaturation),
    Exponential(ExponentialSaturation),
}

impl MachineSaturation {
    /// The saturation factor SE(x).
    #[inline]
    pub fn factor(&self, x: f64) -> f64 {
        match self {
            Self::Quadratic(s) => s.factor(x),
            Self::Exponential(s) => s.factor(x),
        }
    }

    /// The quadratic curve of GENROU/GENSAL data (None: saturation off).
    pub fn quadratic(s10: f64, s12: f64) -> Option<Self> {
        QuadraticSaturation::from_points(1.0, s10, 1.2, s12).map(Self::Quadratic)
    }

    /// The exponential curve of GENROE/GENSAE data (None: saturation off).
    pub fn exponential(s10: f64, s12: f64) -> Option<Self> {
        ExponentialSaturation::from_points(s10, s12).map(Self::Exponential)
    }
}

/// `x · SE(x)` for optional saturation (0 when there is none).
pub fn saturation_excess(sat: &Option<QuadraticSaturation>, x: f64) -> f64 {
    sat.as_ref().map_or(0.0, |s| s.excess(x))
}

/// Rectifier regulation characteristic FEX(IN), IN = KC·IFD/VE (docs/models.md#rectifier-regulation).
pub fn fex(i_n: f64) -> f64 {
    if i_n <= 0.0 {
        1.0
    } else if i_n <= 0.433 {
        1.0 - 0.577 * i_n
    } else if i_n < 0.75 {
        (0.75 - i_n * i_n).sqrt()
    } else if i_n <= 1.0 {
        1.732 * (1.0 - i_n)
    } else {
        0.0
    }
}

/// The normalised load current IN = KC·IFD/VE (0 when KC = 0 or VE ≤ 0 gives no regulation).
pub fn rectifier_load(kc: f64, ifd: f64, ve: f64) -> f64 {
    if kc == 0.0 {
        0.0
    } else if ve <= 0.0 {
        1.0
    } else {
        kc * ifd / ve
    }
}

/// The rectifier's output `VE · FEX(KC·IFD/VE)` (docs/models.md#rectifier-regulation): what a rectifier-fed field gets from an
/// AC exciter voltage or a potential/compound source VE at field current IFD.
pub fn rectified_voltage(ve: f64, kc: f64, ifd: f64) -> f64 {
    ve * fex(rectifier_load(kc, ifd, ve))
}

/// Inverse of `EFD = VE · FEX(KC·IFD/VE)`: the VE that gives `efd0` at field current `ifd0` (docs/models.md#rectifier-regulation).
pub fn inverse_fex(efd0: f64, kc: f64, ifd0: f64) -> f64 {
    let kci = kc * ifd0;
    if ifd0 <= 0.0 || kc == 0.0 {
        return efd0;
    }
    let ve = efd0 + 0.577 * kci;
    if kci / ve <= 0.433 {
        return ve;
    }
    let v = ((efd0 * efd0 + kci * kci) / 0.75).sqrt();
    if kci / v > 0.433 && kci / v < 0.75 {
        return v;
    }
    (efd0 + 1.732 * kci) / 1.732
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_passes_through_its_points() {
        let s = QuadraticSaturation::from_points(1.0, 0.1, 1.2, 0.5).unwrap();
        assert!((s.excess(1.0) - 0.1).abs() < 1e-12);
        assert!((s.excess(1.2) - 1.2 * 0.5).abs() < 1e-12);
        assert!(QuadraticSaturation::from_points(1.0, 0.0, 1.2, 1.0).is_none(), "S(1.0) = 0 switches saturation off");
    }

    #[test]
    fn exponential_saturation_passes_through_its_points() {
        // A published GENROE benchmark pair (docs/models.md#exponential-saturation): S(1.0) = 0.0392, S(1.2) = 0.2672 gives A = 10.527.
        let s = ExponentialSaturation::from_points(0.0392, 0.2672).unwrap();
        assert!((s.factor(1.0) - 0.0392).abs() < 1e-15);
        assert!((s.factor(1.2) - 0.2672).abs() < 1e-12);
        assert!((s.a - 10.527).abs() < 1e-3, "{}", s.a);
        assert!((s.factor(0.8) - 0.00374).abs() < 1e-5, "{}", s.factor(0.8));
        assert!(ExponentialSaturation::from_points(0.0, 0.5).is_none());
        assert!(ExponentialSaturation::from_points(0.1, 0.0).is_none());
        // The enum is the same function.
        let e = MachineSaturation::exponential(0.0392, 0.2672).unwrap();
        assert_eq!(e.factor(1.1), s.factor(1.1));
        let q = MachineSaturation::quadratic(0.1, 0.5).unwrap();
        assert_eq!(q.factor(1.1), QuadraticSaturation::from_points(1.0, 0.1, 1.2, 0.5).unwrap().factor(1.1));
    }

    #[test]
    fn second_order_lead_lag_degenerates_to_the_first_order_one_and_a_gain() {
        // At rest at steady state.
        assert_eq!(lead_lag_2nd([0.7, 0.0], 0.7, 12.0, 0.0, 5.2, 1.0), (0.7, [0.0, 0.0]));
        // b2 = 0: the first-order lead-lag.
        let (y, dz) = lead_lag_2nd([0.2, 0.0], 1.0, 0.3, 0.0, 0.1, 0.0);
        let first = lead_lag(0.2, 1.0, 0.3, 0.1);
        assert!((y - first.y).abs() < 1e-15 && (dz[0] - first.dx).abs() < 1e-15);
        // b1 = b2 = 0: a gain of 1.
        assert_eq!(lead_lag_2nd([0.0, 0.0], 0.4, 0.0, 0.0, 0.0, 0.0), (0.4, [0.0, 0.0]));
        // A step through (1 + 12 s)/(1 + 5.2 s + s²) jumps by a1/b2 · z'' = 0 at once, and its
        // initial slope of y is a1/b2 · u (the lead over the second-order lag).
        let (y, dz) = lead_lag_2nd([0.0, 0.0], 1.0, 12.0, 0.0, 5.2, 1.0);
        assert_eq!((y, dz), (0.0, [0.0, 1.0]));
    }

    #[test]
    fn dead_time_delays_a_ramp_by_td() {
        // A ramp u(t) = t sampled every h = 0.01 s; TD = 0.037 s (not a multiple of h).
        let (h, td) = (0.01, 0.037);
        let mut d = DeadTime::new(td, h, 0.0);
        assert_eq!(d.capacity(), 6);
        let mut t = 0.0;
        for _ in 0..20 {
            t += h;
            d.push(t);
        }
        // At the newest step (s = 0) and half a step later the output is the ramp TD earlier;
        // the ramp is linear, so the interpolation is exact.
        assert!((d.read(0.0, t) - (t - td)).abs() < 1e-12, "{}", d.read(0.0, t));
        assert!((d.read(0.005, t + 0.005) - (t + 0.005 - td)).abs() < 1e-12);
        assert!((d.read(h, t + h) - (t + h - td)).abs() < 1e-12);
        // Before the ramp had reached it, the history holds the initial value.
        let mut d = DeadTime::new(td, h, 0.5);
        d.push(1.0);
        assert_eq!(d.read(0.0, 1.0), 0.5);
        // TD = 0 passes the present input; TD shorter than the step interpolates towards it.
        let d0 = DeadTime::new(0.0, h, 0.0);
        assert_eq!(d0.read(0.0, 0.3), 0.3);
        assert_eq!(d0.read(h, 0.3), 0.3);
        let mut short = DeadTime::new(0.004, h, 0.0);
        short.push(1.0);
        assert!((short.read(h, 2.0) - 1.6).abs() < 1e-12); // 1 + (2 − 1)·(0.01 − 0.004)/0.01
                                                           // A whole-step dead time: exactly the sample TD/h steps back.
        let mut whole = DeadTime::new(3.0 * h, h, 0.0);
        for k in 1..=10 {
            whole.push(k as f64);
        }
        assert!((whole.read(0.0, 10.0) - 7.0).abs() < 1e-12);
        assert!((whole.read(h, 11.0) - 8.0).abs() < 1e-12);
    }

    #[test]
    fn inverse_fex_inverts_fex() {
        for &(efd, kc, ifd) in &[(2.0, 0.2, 1.5), (1.5, 1.0, 2.5), (3.0, 0.0, 1.0), (1.2, 0.9, 2.0)] {
            let ve = inverse_fex(efd, kc, ifd);
            let back = ve * fex(rectifier_load(kc, ifd, ve));
            assert!((back - efd).abs() < 2e-3, "efd {efd} kc {kc} ifd {ifd}: {back}");
        }
    }

    #[test]
    fn pi_and_deadband() {
        // Inside its limits the PI is Kp·u + x and integrates Ki·u.
        assert_eq!(pi_nonwindup(0.5, 0.1, 2.0, 3.0, -1.0, 1.0), BlockOut { y: 0.7, dx: 0.30000000000000004 });
        // At a limit, pushed outward: output clamped, integrator frozen; pulled back: it moves.
        assert_eq!(pi_nonwindup(1.0, 0.1, 2.0, 3.0, -1.0, 1.0), BlockOut { y: 1.0, dx: 0.0 });
        assert!(pi_nonwindup(1.0, -0.1, 2.0, 3.0, -1.0, 1.0).dx < 0.0);
        // Non-windup on the sum: the integrator's limits move with Kp·u.
        assert_eq!(pi_nonwindup_sum(0.5, 0.1, 2.0, 3.0, -1.0, 1.0), BlockOut { y: 0.7, dx: 0.30000000000000004 });
        assert_eq!(pi_nonwindup_sum(0.8, 0.1, 2.0, 3.0, -1.0, 1.0), BlockOut { y: 1.0, dx: 0.0 });
        assert!(pi_nonwindup_sum(0.8, -0.1, 2.0, 3.0, -1.0, 1.0).dx < 0.0);
        assert_eq!(deadband(0.005, -0.01, 0.01), 0.0);
        assert!((deadband(0.03, -0.01, 0.01) - 0.02).abs() < 1e-15);
        assert!((deadband(-0.03, -0.01, 0.02) + 0.02).abs() < 1e-15);
    }

    #[test]
    fn blocks_are_at_rest_at_steady_state() {
        assert_eq!(lag(2.0, 1.0, 2.0, 0.5).dx, 0.0);
        assert_eq!(lead_lag(1.5, 1.5, 0.3, 0.1), BlockOut { y: 1.5, dx: 0.0 });
        assert_eq!(washout(0.7, 0.7, 3.0, 2.0), BlockOut { y: 0.0, dx: 0.0 });
        // A non-windup lag at its upper limit does not integrate further up...
        assert_eq!(lag_nonwindup(5.0, 10.0, 1.0, 0.1, -5.0, 5.0).dx, 0.0);
        // ...and leaves it as soon as the input turns back.
        assert!(lag_nonwindup(5.0, 4.0, 1.0, 0.1, -5.0, 5.0).dx < 0.0);
    }
}
