//! The network solution of the partitioned scheme (docs/models.md#network-solution): machines as Norton sources
//! behind their source impedance, loads as admittances plus voltage-dependent current injections,
//! one complex sparse LU per admittance change, fixed-point iterations for the nonlinear loads.

use faer::c64;

use crate::network::ybus::{branch_admittances, bus_shunts, BranchAdmittance};
use crate::network::Network;
use crate::solver::{SolveError, SparseLu, SparsePattern};

/// Voltage below which constant-power load is converted to constant admittance (PSS/E's PQBRAK
/// default), pu. The transition is continuous at the breakpoint.
pub const CONSTANT_POWER_BREAKPOINT_PU: f64 = 0.7;
const INV_BREAKPOINT_SQ: f64 = 1.0 / (CONSTANT_POWER_BREAKPOINT_PU * CONSTANT_POWER_BREAKPOINT_PU);

/// A bus load split into PSS/E's three components after the dynamic load conversion, pu on
/// SBASE, consumption positive: S(V) = (p + jq) + |V|(ip + j iq) + |V|²(yp + j yq).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BusLoadModel {
    pub p: f64,
    pub q: f64,
    pub ip: f64,
    pub iq: f64,
    pub yp: f64,
    pub yq: f64,
}

impl BusLoadModel {
    /// Current drawn by the non-admittance parts at voltage `v` (the admittance part is in Y).
    pub fn current(&self, v: c64) -> c64 {
        // One division per call (this runs for every load bus in every network iteration):
        // V/|V| and conj(S/V) = conj(S)·V/|V|² both from 1/|V|; sqrt of the squared magnitude is
        // exact enough and much cheaper than hypot.
        let vm2 = v.norm_sqr();
        self.current_with(v, vm2, 1.0 / vm2.sqrt())
    }

    /// [`Self::current`] given `|V|²` and `1/|V|` (the network iterations compute those two
    /// loads at a time).
    #[inline]
    fn current_with(&self, v: c64, vm2: f64, inv_vm: f64) -> c64 {
        if vm2 < 1e-18 {
            return c64::new(0.0, 0.0);
        }
        // Constant current: magnitude and power-factor angle fixed relative to V.
        let mut i = c64::new(self.ip, -self.iq) * (v * inv_vm);
        if self.p != 0.0 || self.q != 0.0 {
            let s_conj = c64::new(self.p, -self.q);
            let scale = if inv_vm * CONSTANT_POWER_BREAKPOINT_PU <= 1.0 { inv_vm * inv_vm } else { INV_BREAKPOINT_SQ };
            i += s_conj * v * scale;
        }
        i
    }

    /// The admittance put in the matrix for this load's current parts at voltage magnitude `vm`,
    /// so the fixed-point iterations only correct what it misses: the load's own equivalent
    /// admittance at `vm` (`c/|V|` for constant current, `conj(S)/|V|²` for constant power).
    /// (A constant-current load responds to the angle of V only, so no complex admittance is
    /// exact; `c/(2|V|)`, its complex-linear part, took 9 % more iterations on the 9-bus episode.)
    pub fn linearised_admittance(&self, vm: f64) -> c64 {
        let vm = vm.max(CONSTANT_POWER_BREAKPOINT_PU);
        c64::new(self.ip, -self.iq) / vm + c64::new(self.p, -self.q) / (vm * vm)
    }

    pub fn has_current_part(&self) -> bool {
        self.p != 0.0 || self.q != 0.0 || self.ip != 0.0 || self.iq != 0.0
    }

    /// Complex power drawn at voltage `v`, pu.
    pub fn power(&self, v: c64) -> c64 {
        let y = c64::new(self.yp, -self.yq);
        v * (self.current(v) + y * v).conj()
    }
}

/// `[1/√a, 1/√b]`, in one SSE2 square root and one division on x86-64 (the same IEEE operations
/// as the scalar form, so the same results).
#[inline(always)]
fn inverse_square_roots(x: [f64; 2]) -> [f64; 2] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of x86-64; the loads and stores are of local arrays.
        unsafe {
            let r = _mm_div_pd(_mm_set1_pd(1.0), _mm_sqrt_pd(_mm_loadu_pd(x.as_ptr())));
            let mut out = [0.0; 2];
            _mm_storeu_pd(out.as_mut_ptr(), r);
            out
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        [1.0 / x[0].sqrt(), 1.0 / x[1].sqrt()]
    }
}

/// A bus with a voltage-dependent load current, as the network iterations use it.
#[derive(Debug, Clone, Copy)]
struct CurrentLoad {
    bus: usize,
    /// Its positions in the pivot-order right-hand side and solution.
    row_at: usize,
    at: usize,
    load: BusLoadModel,
    /// The admittance of the current part put in the matrix (`linearised_admittance`).
    compensation: c64,
}

impl CurrentLoad {
    /// What the fixed-point iterations subtract from this bus's injection at voltage `v`: the
    /// load's current less the part its matrix admittance already draws.
    #[inline]
    fn correction(&self, v: c64) -> c64 {
        self.load.current(v) - self.compensation * v
    }

    /// [`Self::correction`] of two loads at once: their square roots and divisions share one
    /// instruction each (the divider, not the arithmetic, sets the iterations' pace), the same
    /// IEEE operations as one at a time.
    #[inline]
    fn corrections(a: &Self, va: c64, b: &Self, vb: c64) -> [c64; 2] {
        let (vm2a, vm2b) = (va.norm_sqr(), vb.norm_sqr());
        let [inv_a, inv_b] = inverse_square_roots([vm2a, vm2b]);
        [a.load.current_with(va, vm2a, inv_a) - a.compensation * va, b.load.current_with(vb, vm2b, inv_b) - b.compensation * vb]
    }
}

/// The voltage-dependent loads four at a time, by component (one [`LoadGroup`] per four), for
/// the vector kernel of the load corrections ([`LoadLanes::subtract_corrections`]); the loads
/// past the last full group of four stay with the scalar code.
#[derive(Clone, Default)]
struct LoadLanes {
    groups: Vec<LoadGroup>,
    /// The largest bus and right-hand-side row of the groups (the kernel's bounds, checked once
    /// per call).
    max_bus: usize,
    max_row: usize,
}

/// Four loads: byte offsets (16 × index, as the kernel adds them to the vectors' addresses) of
/// their buses' voltages and of their rows in the pivot-order right-hand side; per lane the
/// constant-current part (ip, −iq), the constant-power part's conjugate (p, −q), whether that
/// part is there (p ≠ 0 or q ≠ 0, as the scalar test; a blend mask, all bits set where it is),
/// and the matrix admittance of the current parts.
#[derive(Clone, Copy, Default)]
struct LoadGroup {
    bus_at: [u32; 4],
    row_at: [u32; 4],
    ip: [f64; 4],
    neg_iq: [f64; 4],
    p: [f64; 4],
    neg_q: [f64; 4],
    has_power: [f64; 4],
    compensation_re: [f64; 4],
    compensation_im: [f64; 4],
}

impl LoadLanes {
    /// The groups of four of `loads`, in order (the last `loads.len() % 4` are left out).
    fn new(loads: &[CurrentLoad]) -> Self {
        let mut lanes = Self::default();
        let bytes = crate::vector::C64_BYTES;
        let offset = |i: usize| u32::try_from(i).ok().and_then(|i| i.checked_mul(bytes)).expect("network too large for the load lanes");
        for g in loads.chunks_exact(4) {
            let each = |f: &dyn Fn(&CurrentLoad) -> f64| [f(&g[0]), f(&g[1]), f(&g[2]), f(&g[3])];
            lanes.groups.push(LoadGroup {
                bus_at: [0, 1, 2, 3].map(|l| offset(g[l].bus)),
                row_at: [0, 1, 2, 3].map(|l| offset(g[l].row_at)),
                ip: each(&|c| c.load.ip),
                neg_iq: each(&|c| -c.load.iq),
                p: each(&|c| c.load.p),
                neg_q: each(&|c| -c.load.q),
                has_power: each(&|c| if c.load.p != 0.0 || c.load.q != 0.0 { f64::from_bits(u64::MAX) } else { 0.0 }),
                compensation_re: each(&|c| c.compensation.re),
                compensation_im: each(&|c| c.compensation.im),
            });
            lanes.max_bus = g.iter().map(|c| c.bus).fold(lanes.max_bus, usize::max);
            lanes.max_row = g.iter().map(|c| c.row_at).fold(lanes.max_row, usize::max);
        }
        lanes
    }

    /// Loads handled here (a multiple of four).
    fn len(&self) -> usize {
        4 * self.groups.len()
    }

    fn heap_bytes(&self) -> usize {
        crate::heap::vec_bytes(&self.groups)
    }

    /// `rhs[row] −= correction(v[bus])` for every load of the groups, where the processor has
    /// AVX (four loads per instruction); `false` (nothing done) otherwise. The same IEEE
    /// operations in the same order as [`CurrentLoad::correction`], lane by lane (no fused
    /// multiply-add), so the same results to the bit.
    fn subtract_corrections(&self, v: &[c64], rhs: &mut [c64]) -> bool {
        if self.groups.is_empty() {
            return true;
        }
        // The kernel's loads and stores are unchecked: its offsets are within the vectors.
        assert!(self.max_bus < v.len() && self.max_row < rhs.len(), "load lanes built for a larger network");
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the processor has AVX; the offsets are below the lengths (above).
            unsafe { self.subtract_corrections_avx(v, rhs) };
            return true;
        }
        let _ = (v, rhs);
        false
    }

    /// [`Self::subtract_corrections`] with AVX.
    ///
    /// # Safety
    /// The processor must have AVX; every bus offset is within `v` and every row offset within
    /// `rhs`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn subtract_corrections_avx(&self, v: &[c64], rhs: &mut [c64]) {
        use crate::vector::complex_lanes;
        use std::arch::x86_64::*;
        // SAFETY (the intrinsics): AVX is present and the offsets are within the vectors (the
        // caller's guarantee); the other loads are of a group's arrays of four f64.
        unsafe {
            let one = _mm256_set1_pd(1.0);
            let breakpoint = _mm256_set1_pd(CONSTANT_POWER_BREAKPOINT_PU);
            let inv_breakpoint_sq = _mm256_set1_pd(INV_BREAKPOINT_SQ);
            let tiny = _mm256_set1_pd(1e-18);
            let load = |a: &[f64; 4]| _mm256_loadu_pd(a.as_ptr());
            let (vp, rp) = (v.as_ptr() as *const u8, rhs.as_mut_ptr() as *mut u8);
            for g in &self.groups {
                let (vr, vi) = complex_lanes::load(vp, &g.bus_at);
                // |V|² and 1/|V| (`BusLoadModel::current`).
                let vm2 = _mm256_add_pd(_mm256_mul_pd(vr, vr), _mm256_mul_pd(vi, vi));
                let inv = _mm256_div_pd(one, _mm256_sqrt_pd(vm2));
                // Constant current: (ip − j iq)·(V/|V|).
                let (ur, ui) = (_mm256_mul_pd(vr, inv), _mm256_mul_pd(vi, inv));
                let (ip, niq) = (load(&g.ip), load(&g.neg_iq));
                let mut ir = _mm256_sub_pd(_mm256_mul_pd(ip, ur), _mm256_mul_pd(niq, ui));
                let mut ii = _mm256_add_pd(_mm256_mul_pd(ip, ui), _mm256_mul_pd(niq, ur));
                // Constant power: conj(S)·V·scale, scale 1/|V|² above the breakpoint.
                let above = _mm256_cmp_pd::<_CMP_LE_OQ>(_mm256_mul_pd(inv, breakpoint), one);
                let scale = _mm256_blendv_pd(inv_breakpoint_sq, _mm256_mul_pd(inv, inv), above);
                let (p, nq) = (load(&g.p), load(&g.neg_q));
                let sr = _mm256_mul_pd(_mm256_sub_pd(_mm256_mul_pd(p, vr), _mm256_mul_pd(nq, vi)), scale);
                let si = _mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(p, vi), _mm256_mul_pd(nq, vr)), scale);
                let power = load(&g.has_power);
                ir = _mm256_blendv_pd(ir, _mm256_add_pd(ir, sr), power);
                ii = _mm256_blendv_pd(ii, _mm256_add_pd(ii, si), power);
                // No current at (almost) zero voltage.
                let dead = _mm256_cmp_pd::<_CMP_LT_OQ>(vm2, tiny);
                ir = _mm256_blendv_pd(ir, _mm256_setzero_pd(), dead);
                ii = _mm256_blendv_pd(ii, _mm256_setzero_pd(), dead);
                // Less what the matrix admittance already draws.
                let (cr, ci) = (load(&g.compensation_re), load(&g.compensation_im));
                let dr = _mm256_sub_pd(ir, _mm256_sub_pd(_mm256_mul_pd(cr, vr), _mm256_mul_pd(ci, vi)));
                let di = _mm256_sub_pd(ii, _mm256_add_pd(_mm256_mul_pd(cr, vi), _mm256_mul_pd(ci, vr)));
                // rhs[row] −= (dr, di) (the four rows differ: one load per bus).
                let (rr, ri) = complex_lanes::load(rp, &g.row_at);
                complex_lanes::store(rp, &g.row_at, _mm256_sub_pd(rr, dr), _mm256_sub_pd(ri, di));
            }
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error("network solution did not converge in {iterations} iterations (largest voltage change {change:.3e} pu)")]
    NotConverged { iterations: usize, change: f64 },
}

/// The buses with source currents and their place in the pivot-order right-hand side
/// ([`NetworkSolver::set_source_buses`]).
#[derive(Clone)]
struct SourceRows {
    buses: Vec<usize>,
    /// `rows[k]`: the pivot-order row of `buses[k]` (set at each refactorisation).
    rows: Vec<usize>,
    /// The source currents in pivot order: written at `rows` by each solution, zero elsewhere.
    currents: Vec<c64>,
}

/// The admittance matrix of the dynamic network and its factors.
#[derive(Clone)]
pub struct NetworkSolver {
    n: usize,
    pattern: SparsePattern,
    /// Matrix values in pattern order, and the positions of each bus's diagonal.
    values: Vec<c64>,
    diag_pos: Vec<usize>,
    lu: SparseLu<c64>,
    /// The buses with voltage-dependent load currents, with the load model and the admittance of
    /// its current part put in the matrix at the last refactorisation, side by side (the
    /// iterations sweep them in order).
    current_loads: Vec<CurrentLoad>,
    /// The same loads in groups of four by component, for the vector kernel of the iterations.
    load_lanes: LoadLanes,
    /// Right-hand side and solution, in the factors' pivot order.
    rhs: Vec<c64>,
    /// Where the source currents can be nonzero ([`Self::set_source_buses`]): the buses, their
    /// rows in pivot order, and the source currents in pivot order (zero at every other row).
    /// `rhs` then holds these currents between iterations and solutions (the pass that reads the
    /// solution out puts them back, row by row), so that an iteration starts without a gather
    /// through the whole row permutation, or a copy. None: any bus may have a source current.
    sources: Option<SourceRows>,
    /// For a small network, its impedance matrix (`DenseImpedance`), built at each
    /// refactorisation; the solutions then use it instead of the triangular solves.
    dense: Option<DenseImpedance>,
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Network solutions and factorisations since creation (diagnostics).
    pub solves: usize,
    pub factorisations: usize,
    /// Fixed-point iterations (triangular solves) over all solutions.
    pub iterations: usize,
}

impl NetworkSolver {
    /// Pattern from the branches of `net` (in service or not, so trips keep the pattern).
    pub fn new(net: &Network) -> Result<Self, NetworkError> {
        let n = net.buses.len();
        let mut entries: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
        let idx = |b: u32| net.bus_index(b).unwrap();
        for l in &net.lines {
            entries.push((idx(l.from_bus), idx(l.to_bus)));
            entries.push((idx(l.to_bus), idx(l.from_bus)));
        }
        for t in &net.transformers {
            entries.push((idx(t.w1.bus), idx(t.w2.bus)));
            entries.push((idx(t.w2.bus), idx(t.w1.bus)));
        }
        let pattern = SparsePattern::from_entries(n, entries);
        let diag_pos = (0..n).map(|i| pattern.position(i, i).unwrap()).collect();
        let lu = SparseLu::try_new(pattern.clone())?;
        let zero = c64::new(0.0, 0.0);
        Ok(Self {
            n,
            values: vec![zero; pattern.nnz()],
            pattern,
            diag_pos,
            lu,
            current_loads: Vec::new(),
            load_lanes: LoadLanes::default(),
            rhs: vec![zero; n],
            sources: None,
            dense: None,
            tolerance: 1e-6,
            max_iterations: 30,
            solves: 0,
            factorisations: 0,
            iterations: 0,
        })
    }

    /// Bytes this solver holds on the heap (an estimate: vector capacities, factors included).
    pub fn heap_bytes(&self) -> usize {
        use crate::heap::vec_bytes;
        vec_bytes(&self.pattern.col_ptr)
            + vec_bytes(&self.pattern.row_idx)
            + vec_bytes(&self.values)
            + vec_bytes(&self.diag_pos)
            + self.lu.heap_bytes()
            + vec_bytes(&self.current_loads)
            + self.load_lanes.heap_bytes()
            + vec_bytes(&self.rhs)
            + self.sources.as_ref().map_or(0, |s| vec_bytes(&s.buses) + vec_bytes(&s.rows) + vec_bytes(&s.currents))
            + self.dense.as_ref().map_or(0, DenseImpedance::heap_bytes)
    }

    /// Rebuilds the matrix values: in-service branches and shunts of `net`, plus `extra_shunt`
    /// per bus (machine source admittances, faults), the loads' admittance parts, and the
    /// linearised admittance of their current parts at the voltages `v`; then refactorises.
    /// The solutions until the next refactorisation use these loads.
    pub fn refactor(&mut self, net: &Network, extra_shunt: &[c64], loads: &[BusLoadModel], v: &[c64]) -> Result<(), NetworkError> {
        let zero = c64::new(0.0, 0.0);
        self.values.iter_mut().for_each(|v| *v = zero);
        let shunts = bus_shunts(net);
        self.current_loads.clear();
        for (i, load) in loads.iter().enumerate().take(self.n) {
            let y_load = c64::new(load.yp, -load.yq);
            let mut compensation = zero;
            if load.has_current_part() {
                compensation = load.linearised_admittance(v[i].norm());
                self.current_loads.push(CurrentLoad { bus: i, row_at: 0, at: 0, load: *load, compensation });
            }
            self.values[self.diag_pos[i]] += shunts[i] + extra_shunt[i] + y_load + compensation;
        }
        let branches: Vec<BranchAdmittance> = branch_admittances(net);
        for b in &branches {
            let p = |r, c| self.pattern.position(r, c).expect("branch in the pattern");
            let (ff, ft, tf, tt) = (p(b.from, b.from), p(b.from, b.to), p(b.to, b.from), p(b.to, b.to));
            self.values[ff] += b.yff;
            self.values[ft] += b.yft;
            self.values[tf] += b.ytf;
            self.values[tt] += b.ytt;
        }
        // Isolated buses keep a unit diagonal so the matrix stays regular.
        for i in 0..self.n {
            if self.values[self.diag_pos[i]] == zero {
                self.values[self.diag_pos[i]] = c64::new(1.0, 0.0);
            }
        }
        self.lu.refactor(&self.values)?;
        // Where each load bus's current and voltage sit in the pivot-order right-hand side and
        // solution (the orders can change with a pivoting refactorisation).
        let row_position = self.row_positions();
        let mut col_position = vec![0usize; self.n];
        for (k, &bus) in self.lu.col_order().iter().enumerate() {
            col_position[bus] = k;
        }
        for c in &mut self.current_loads {
            c.row_at = row_position[c.bus];
            c.at = col_position[c.bus];
        }
        if let Some(s) = &mut self.sources {
            s.rows = s.buses.iter().map(|&b| row_position[b]).collect();
            s.currents.fill(zero);
            self.rhs.fill(zero);
        }
        self.load_lanes = LoadLanes::new(&self.current_loads);
        self.dense = if self.n <= DENSE_MAX_BUSES { Some(DenseImpedance::new(&mut self.lu, &self.current_loads)?) } else { None };
        self.factorisations += 1;
        Ok(())
    }

    /// Each bus's row in the factors' pivot order (the inverse of `row_order`; at set-up and
    /// refactorisation only: it allocates).
    fn row_positions(&self) -> Vec<usize> {
        let mut row_position = vec![0usize; self.n];
        for (k, &bus) in self.lu.row_order().iter().enumerate() {
            row_position[bus] = k;
        }
        row_position
    }

    /// Declares that the source currents given to [`Self::solve`] are zero but at `buses` (the
    /// generator buses): each iteration then starts from a copy of those currents kept in pivot
    /// order. The caller keeps every other entry zero.
    pub fn set_source_buses(&mut self, buses: &[usize]) {
        let row_position = self.row_positions();
        self.sources = Some(SourceRows {
            buses: buses.to_vec(),
            rows: buses.iter().map(|&b| row_position[b]).collect(),
            currents: vec![c64::new(0.0, 0.0); self.n],
        });
        self.rhs.fill(c64::new(0.0, 0.0));
    }

    /// Solves `Y V = I_norton − I_load(V)` for `v` (in: initial guess, out: solution), with the
    /// loads of the last refactorisation.
    #[allow(clippy::eq_op)] // `x − x` is the finite test, on purpose
    pub fn solve(&mut self, norton: &[c64], v: &mut [c64]) -> Result<usize, NetworkError> {
        self.solves += 1;
        if let Some(dense) = &mut self.dense {
            let r = dense.solve(&self.current_loads, norton, v, self.tolerance, self.max_iterations.max(1));
            if let Ok(k) | Err(NetworkError::NotConverged { iterations: k, .. }) = &r {
                self.iterations += k;
            }
            return r;
        }
        let mut change = f64::INFINITY;
        if let Some(s) = &mut self.sources {
            debug_assert!(
                (0..self.n).all(|b| norton[b] == c64::new(0.0, 0.0) || s.buses.binary_search(&b).is_ok()),
                "a source current off the declared source buses"
            );
            for (&bus, &row) in s.buses.iter().zip(&s.rows) {
                s.currents[row] = norton[bus];
                self.rhs[row] = norton[bus];
            }
        }
        for it in 0..self.max_iterations.max(1) {
            // The right-hand side is built, and the solution read, in the factors' pivot order
            // (`rhs` is that order): no permutation passes of their own.
            // (With declared source buses `rhs` holds the source currents already.)
            if self.sources.is_none() {
                for (r, &bus) in self.rhs.iter_mut().zip(self.lu.row_order()) {
                    *r = norton[bus];
                }
            }
            // Four loads at a time where the processor has AVX (`LoadLanes`), the others two at a
            // time (`CurrentLoad::corrections`).
            let vectorised = if self.load_lanes.subtract_corrections(v, &mut self.rhs) { self.load_lanes.len() } else { 0 };
            let mut pairs = self.current_loads[vectorised..].chunks_exact(2);
            for pair in &mut pairs {
                let (a, b) = (&pair[0], &pair[1]);
                let [da, db] = CurrentLoad::corrections(a, v[a.bus], b, v[b.bus]);
                self.rhs[a.row_at] -= da;
                self.rhs[b.row_at] -= db;
            }
            for c in pairs.remainder() {
                self.rhs[c.row_at] -= c.correction(v[c.bus]);
            }
            self.lu.solve_pivot_order(&mut self.rhs);
            self.iterations += 1;
            // The solution is linear in the load currents, so once the voltages at the load buses
            // stop moving every voltage has converged. Four running maxima: one would chain
            // every comparison on the last.
            let mut change_sq = [0.0f64; 4];
            for (k, c) in self.current_loads.iter().enumerate() {
                let d = (self.rhs[c.at] - v[c.bus]).norm_sqr();
                let m = &mut change_sq[k % 4];
                if d > *m {
                    *m = d; // (a non-finite solution is caught by the test below)
                }
            }
            // x − x is 0 for finite x and NaN otherwise: the sums are finite iff every entry is
            // (four of them, so the additions do not wait on each other).
            let mut finite_test = [c64::new(0.0, 0.0); 4];
            match &self.sources {
                // The solution out, and the source currents back in for the next iteration.
                Some(s) => {
                    let rows = self.rhs.iter_mut().zip(&s.currents).zip(self.lu.col_order());
                    for (k, ((r, &current), &bus)) in rows.enumerate() {
                        let x = *r;
                        finite_test[k % 4] += x - x;
                        v[bus] = x;
                        *r = current;
                    }
                }
                None => {
                    for (k, (&x, &bus)) in self.rhs.iter().zip(self.lu.col_order()).enumerate() {
                        finite_test[k % 4] += x - x;
                        v[bus] = x;
                    }
                }
            }
            let total = (finite_test[0] + finite_test[1]) + (finite_test[2] + finite_test[3]);
            if !(total.re.is_finite() && total.im.is_finite()) {
                return Err(SolveError::SingularValues.into());
            }
            change = change_sq[0].max(change_sq[1]).max(change_sq[2].max(change_sq[3])).sqrt();
            if self.current_loads.is_empty() || change < self.tolerance {
                return Ok(it + 1);
            }
        }
        Err(NetworkError::NotConverged { iterations: self.max_iterations, change })
    }
}

/// Networks of at most this many buses are solved with their dense impedance matrix: for so few
/// buses the triangular solves' index work, not their arithmetic, sets the pace (the 9-bus case:
/// 27 entries of Y, a few dozen of the factors), and the load iterations then only need the
/// impedances between the load buses.
pub const DENSE_MAX_BUSES: usize = 16;

/// `Z = Y⁻¹` of a small network (each column one solve with the factors, at refactorisation),
/// with the block between its voltage-dependent load buses copied out: the fixed-point iterations
/// of [`NetworkSolver::solve`] then run on the load-bus voltages alone,
/// `V_L ← (Z I_norton)_L − Z_LL ΔI(V_L)`, and the other buses follow once at the end,
/// `V = Z I_norton − Z_{·L} ΔI` — the same iterates as the sparse path, in fewer operations.
#[derive(Clone)]
struct DenseImpedance {
    n: usize,
    /// Column-major: `z[j n + i] = Z[i][j]`.
    z: Vec<c64>,
    /// `z_ll[k m + l] = Z[L_k][L_l]` for the m current loads in `current_loads` order (row by
    /// row: each load bus's iteration reads one contiguous row).
    z_ll: Vec<c64>,
    /// `Z I_norton`, the load-bus voltages of the iteration, and their load-current corrections.
    v0: Vec<c64>,
    v_load: Vec<c64>,
    di: Vec<c64>,
}

impl DenseImpedance {
    fn new(lu: &mut SparseLu<c64>, loads: &[CurrentLoad]) -> Result<Self, SolveError> {
        let n = lu.row_order().len();
        let zero = c64::new(0.0, 0.0);
        let mut z = vec![zero; n * n];
        for (j, col) in z.chunks_exact_mut(n).enumerate() {
            col[j] = c64::new(1.0, 0.0);
            lu.solve_in_place(col)?;
        }
        let m = loads.len();
        let mut z_ll = vec![zero; m * m];
        for (k, ck) in loads.iter().enumerate() {
            for (l, cl) in loads.iter().enumerate() {
                z_ll[k * m + l] = z[cl.bus * n + ck.bus];
            }
        }
        Ok(Self { n, z, z_ll, v0: vec![zero; n], v_load: vec![zero; m], di: vec![zero; m] })
    }

    fn heap_bytes(&self) -> usize {
        use crate::heap::vec_bytes;
        vec_bytes(&self.z) + vec_bytes(&self.z_ll) + vec_bytes(&self.v0) + vec_bytes(&self.v_load) + vec_bytes(&self.di)
    }

    /// As [`NetworkSolver::solve`]; returns the iterations made (also in the error).
    #[allow(clippy::eq_op)] // `x − x` is the finite test, on purpose
    fn solve(
        &mut self,
        loads: &[CurrentLoad],
        norton: &[c64],
        v: &mut [c64],
        tolerance: f64,
        max_iterations: usize,
    ) -> Result<usize, NetworkError> {
        let n = self.n;
        let zero = c64::new(0.0, 0.0);
        self.v0.iter_mut().for_each(|x| *x = zero);
        for (col, &i) in self.z.chunks_exact(n).zip(norton) {
            if i != zero {
                for (x, &zij) in self.v0.iter_mut().zip(col) {
                    *x += zij * i;
                }
            }
        }
        for (x, c) in self.v_load.iter_mut().zip(loads) {
            *x = v[c.bus];
        }
        let m = loads.len();
        let mut iterations = 0;
        let mut change = f64::INFINITY;
        while iterations < max_iterations {
            iterations += 1;
            // Two loads at a time, as in the sparse path (`CurrentLoad::corrections`).
            let pairs = self.di.chunks_exact_mut(2).zip(self.v_load.chunks_exact(2)).zip(loads.chunks_exact(2));
            for ((d, x), c) in pairs {
                d.copy_from_slice(&CurrentLoad::corrections(&c[0], x[0], &c[1], x[1]));
            }
            if m % 2 == 1 {
                self.di[m - 1] = loads[m - 1].correction(self.v_load[m - 1]);
            }
            let mut change_sq = 0.0f64;
            for (k, (c, row)) in loads.iter().zip(self.z_ll.chunks_exact(m.max(1))).enumerate() {
                let mut x = self.v0[c.bus];
                for (&zkl, &d) in row.iter().zip(&self.di) {
                    x -= zkl * d;
                }
                let step = (x - self.v_load[k]).norm_sqr();
                if step > change_sq {
                    change_sq = step;
                }
                self.v_load[k] = x;
            }
            change = change_sq.sqrt();
            if m == 0 || change < tolerance {
                break;
            }
        }
        // Every bus from the load corrections of the last iteration (the sparse path's solution).
        v.copy_from_slice(&self.v0);
        for (&d, c) in self.di.iter().zip(loads) {
            for (x, &zij) in v.iter_mut().zip(&self.z[c.bus * n..(c.bus + 1) * n]) {
                *x -= zij * d;
            }
        }
        let mut finite_test = zero;
        for &x in v.iter() {
            finite_test += x - x;
        }
        if !(finite_test.re.is_finite() && finite_test.im.is_finite()) {
            return Err(SolveError::SingularValues.into());
        }
        if m == 0 || change < tolerance {
            Ok(iterations)
        } else {
            Err(NetworkError::NotConverged { iterations, change })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Loads of every kind (constant current, constant power, both; p or q alone) at voltages
    /// above and below the constant-power breakpoint and at (almost) zero.
    fn loads_and_voltages() -> (Vec<CurrentLoad>, Vec<c64>) {
        let kinds = [(0.8, 0.0, 0.0, 0.0), (0.0, 0.0, 0.6, 0.2), (0.5, -0.3, 0.4, 0.1), (0.0, 0.0, 0.0, -0.2), (1.1, 0.2, 0.0, 0.0)];
        let mut loads = Vec::new();
        let mut v = Vec::new();
        for k in 0..23 {
            let (ip, iq, p, q) = kinds[k % kinds.len()];
            let load = BusLoadModel { ip, iq, p, q, yp: 0.1, yq: 0.05 };
            let vm = [1.03, 0.95, 0.62, 1e-10, 0.0, 1.2][k % 6];
            v.push(c64::from_polar(vm, 0.1 * k as f64 - 1.0));
            let compensation = load.linearised_admittance(0.97 + 0.01 * (k % 3) as f64);
            loads.push(CurrentLoad { bus: k, row_at: (7 * k + 3) % 23, at: k, load, compensation });
        }
        (loads, v)
    }

    #[test]
    fn the_vector_load_corrections_are_the_scalar_ones_to_the_bit() {
        let (loads, v) = loads_and_voltages();
        let lanes = LoadLanes::new(&loads);
        assert_eq!(lanes.len(), 20);
        let start: Vec<c64> = (0..23).map(|k| c64::new(0.3 * k as f64, -0.1 * k as f64)).collect();
        let mut expected = start.clone();
        for c in &loads[..lanes.len()] {
            expected[c.row_at] -= c.correction(v[c.bus]);
        }
        let mut rhs = start.clone();
        if !lanes.subtract_corrections(&v, &mut rhs) {
            eprintln!("skipping: no AVX on this processor (the scalar path runs instead)");
            return;
        }
        let bits = |x: &[c64]| x.iter().map(|z| (z.re.to_bits(), z.im.to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(&rhs), bits(&expected));
        // The loads past the last group are left to the scalar code.
        assert!(loads[lanes.len()..].iter().all(|c| rhs[c.row_at] == start[c.row_at]));
    }
}
