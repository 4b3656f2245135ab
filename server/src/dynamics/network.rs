//! The network solution of the partitioned scheme (psse-models.md §8): machines as Norton sources
//! behind their source impedance, loads as admittances plus voltage-dependent current injections,
//! one complex sparse LU per admittance change, fixed-point iterations for the nonlinear loads.

use faer::c64;

use crate::network::ybus::{branch_admittances, bus_shunts, BranchAdmittance};
use crate::network::Network;
use crate::solver::{SolveError, SparseLu, SparsePattern};

/// Voltage below which constant-power load is converted to constant admittance (PSS/E's PQBRAK
/// default), pu. The transition is continuous at the breakpoint.
pub const CONSTANT_POWER_BREAKPOINT_PU: f64 = 0.7;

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
        // sqrt of the squared magnitude: exact enough and much cheaper than hypot.
        let vm = v.norm_sqr().sqrt();
        if vm < 1e-9 {
            return c64::new(0.0, 0.0);
        }
        // Constant current: magnitude and power-factor angle fixed relative to V.
        let mut i = c64::new(self.ip, -self.iq) * (v / vm);
        if self.p != 0.0 || self.q != 0.0 {
            let s = c64::new(self.p, self.q);
            i += if vm >= CONSTANT_POWER_BREAKPOINT_PU {
                (s / v).conj()
            } else {
                s.conj() * v / (CONSTANT_POWER_BREAKPOINT_PU * CONSTANT_POWER_BREAKPOINT_PU)
            };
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

#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error("network solution did not converge in {iterations} iterations (largest voltage change {change:.3e} pu)")]
    NotConverged { iterations: usize, change: f64 },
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
    /// Buses with voltage-dependent load currents, and the admittance of each bus's current part
    /// that was put in the matrix at the last refactorisation.
    current_buses: Vec<usize>,
    load_compensation: Vec<c64>,
    rhs: Vec<c64>,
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
            current_buses: Vec::new(),
            load_compensation: vec![zero; n],
            rhs: vec![zero; n],
            tolerance: 1e-6,
            max_iterations: 30,
            solves: 0,
            factorisations: 0,
            iterations: 0,
        })
    }

    /// Rebuilds the matrix values: in-service branches and shunts of `net`, plus `extra_shunt`
    /// per bus (machine source admittances, faults), the loads' admittance parts, and the
    /// linearised admittance of their current parts at the voltages `v`; then refactorises.
    pub fn refactor(&mut self, net: &Network, extra_shunt: &[c64], loads: &[BusLoadModel], v: &[c64]) -> Result<(), NetworkError> {
        let zero = c64::new(0.0, 0.0);
        self.values.iter_mut().for_each(|v| *v = zero);
        let shunts = bus_shunts(net);
        for i in 0..self.n {
            let y_load = c64::new(loads[i].yp, -loads[i].yq);
            self.load_compensation[i] = if loads[i].has_current_part() { loads[i].linearised_admittance(v[i].norm()) } else { zero };
            self.values[self.diag_pos[i]] += shunts[i] + extra_shunt[i] + y_load + self.load_compensation[i];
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
        self.current_buses = (0..self.n).filter(|&i| loads[i].has_current_part()).collect();
        self.lu.refactor(&self.values)?;
        self.factorisations += 1;
        Ok(())
    }

    /// Solves `Y V = I_norton − I_load(V)` for `v` (in: initial guess, out: solution).
    pub fn solve(&mut self, norton: &[c64], loads: &[BusLoadModel], v: &mut [c64]) -> Result<usize, NetworkError> {
        self.solves += 1;
        let mut change = f64::INFINITY;
        for it in 0..self.max_iterations.max(1) {
            self.rhs.copy_from_slice(norton);
            for &b in &self.current_buses {
                self.rhs[b] -= loads[b].current(v[b]) - self.load_compensation[b] * v[b];
            }
            self.lu.solve_in_place(&mut self.rhs)?;
            self.iterations += 1;
            // The solution is linear in the load currents, so once the voltages at the load buses
            // stop moving every voltage has converged.
            let mut change_sq: f64 = 0.0;
            for &b in &self.current_buses {
                change_sq = change_sq.max((self.rhs[b] - v[b]).norm_sqr());
            }
            change = change_sq.sqrt();
            v.copy_from_slice(&self.rhs);
            if self.current_buses.is_empty() || change < self.tolerance {
                return Ok(it + 1);
            }
        }
        Err(NetworkError::NotConverged { iterations: self.max_iterations, change })
    }
}
