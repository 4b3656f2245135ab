//! Sparse LU on a fixed pattern: ordering once, numeric refactorisation as often as the values
//! change, solves in place. All workspace is allocated when the pattern is set up or by the first
//! (pivoting) factorisation, so later `refactor` and `solve_in_place` calls do not allocate.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::perm::PermRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::lu::simplicial::{self, SimplicialLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::Par;

#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error("matrix is structurally singular (no pivot at column {index})")]
    SingularStructure { index: usize },
    #[error("matrix is numerically singular: the solution has non-finite values")]
    SingularValues,
    #[error("sparse factorisation failed: {0}")]
    Factorisation(String),
}

impl From<faer::sparse::linalg::LuError> for SolveError {
    fn from(e: faer::sparse::linalg::LuError) -> Self {
        match e {
            faer::sparse::linalg::LuError::SymbolicSingular { index } => Self::SingularStructure { index },
            other => Self::Factorisation(format!("{other:?}")),
        }
    }
}

/// A square sparsity pattern in compressed sparse column form, rows sorted within each column.
#[derive(Debug, Clone)]
pub struct SparsePattern {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl SparsePattern {
    /// Builds the pattern from (row, column) pairs; duplicates are merged.
    pub fn from_entries(n: usize, mut entries: Vec<(usize, usize)>) -> Self {
        entries.sort_unstable_by_key(|&(r, c)| (c, r));
        entries.dedup();
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(entries.len());
        for &(r, c) in &entries {
            debug_assert!(r < n && c < n);
            row_idx.push(r);
            col_ptr[c + 1] += 1;
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        Self { n, col_ptr, row_idx }
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Position of entry (row, col) in the value array, if it is in the pattern.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let range = self.col_ptr[col]..self.col_ptr[col + 1];
        let rows = &self.row_idx[range.clone()];
        rows.binary_search(&row).ok().map(|k| range.start + k)
    }
}

/// Scalars the LU works on (real for power-flow Jacobians, complex for admittance matrices).
pub trait LuScalar:
    ComplexField
    + Copy
    + PartialEq
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::SubAssign
    + Send
    + Sync
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    /// A magnitude for pivot tests.
    fn magnitude(self) -> f64;
    fn finite(self) -> bool;

    /// `y[idx[k]] -= vals[k] * a` for every k: the scatter of one factor column, where the
    /// triangular solves spend their time.
    ///
    /// # Safety
    /// Every `idx[k]` must be below `y.len()`, and `idx` and `vals` must have the same length.
    #[inline(always)]
    unsafe fn scatter_sub(y: &mut [Self], idx: &[usize], vals: &[Self], a: Self) {
        for (&i, &v) in idx.iter().zip(vals) {
            // SAFETY: the caller guarantees i < y.len().
            unsafe { *y.get_unchecked_mut(i) -= v * a };
        }
    }
}

impl LuScalar for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn magnitude(self) -> f64 {
        self.abs()
    }
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl LuScalar for faer::c64 {
    const ZERO: Self = faer::c64 { re: 0.0, im: 0.0 };
    const ONE: Self = faer::c64 { re: 1.0, im: 0.0 };
    fn magnitude(self) -> f64 {
        self.re.abs() + self.im.abs()
    }
    fn finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }

    /// The complex product in one SSE2 register per number (SSE2 is part of x86-64): the same
    /// multiplications and additions as `Complex`'s `*` and `-=`, so the results are identical
    /// bit for bit, in about half the instructions.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn scatter_sub(y: &mut [Self], idx: &[usize], vals: &[Self], a: Self) {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is always available on x86-64; c64 is two f64 (re, im) in that order
        // (num_complex::Complex is repr(C)); the caller guarantees every index is below y.len().
        unsafe {
            let a_re = _mm_set1_pd(a.re);
            let a_im = _mm_set1_pd(a.im);
            // (v.re + j v.im)(a.re + j a.im) = [v.re a.re − v.im a.im, v.re a.im + v.im a.re]
            let sign = _mm_set_pd(0.0, -0.0);
            let yp = y.as_mut_ptr() as *mut f64;
            for (&i, v) in idx.iter().zip(vals) {
                let vv = _mm_loadu_pd(v as *const Self as *const f64); // [v.re, v.im]
                let vs = _mm_shuffle_pd::<0b01>(vv, vv); // [v.im, v.re]
                let p1 = _mm_mul_pd(vv, a_re); // [v.re a.re, v.im a.re]
                let p2 = _mm_xor_pd(_mm_mul_pd(vs, a_im), sign); // [−v.im a.im, v.re a.im]
                let prod = _mm_add_pd(p1, p2);
                let dst = yp.add(2 * i);
                _mm_storeu_pd(dst, _mm_sub_pd(_mm_loadu_pd(dst), prod));
            }
        }
    }
}

/// LU factors of matrices that share one pattern.
///
/// Network matrices (admittance matrices, power-flow and DAE Jacobians) are structurally
/// symmetric or nearly so, and their diagonal dominates. So, as KLU does for circuit matrices:
///
/// * the fill-reducing order is an approximate minimum degree order of `A + Aᵀ` (faer's AMD),
///   computed once per pattern;
/// * the factor structure is first set up for diagonal pivots in that order (elimination tree of
///   the symmetrised pattern), since such matrices rarely need more;
/// * [`refactor`](Self::refactor) is a plain numeric sweep on the recorded structure, with no graph
///   search and no allocation. If a pivot is too small relative to its column, it falls back to
///   faer's left-looking (Gilbert–Peierls) LU with partial pivoting, whose pivot sequence and
///   factor patterns are then recorded and reused by later refactorisations.
pub struct SparseLu<T: LuScalar> {
    pattern: SparsePattern,
    col_perm_fwd: Vec<usize>,
    col_perm_inv: Vec<usize>,
    /// Original row of each pivot position, and its inverse.
    row_perm_fwd: Vec<usize>,
    row_perm_inv: Vec<usize>,
    faer_lu: SimplicialLu<usize, T>,
    workspace: MemBuffer,
    workspace_req: StackReq,
    /// Static factor structure, in pivot order: strictly-lower L (unit diagonal) and strictly-upper U
    /// by column, U's rows ascending so a column can be eliminated in order.
    l_ptr: Vec<usize>,
    l_idx: Vec<usize>,
    l_val: Vec<T>,
    u_ptr: Vec<usize>,
    u_idx: Vec<usize>,
    u_val: Vec<T>,
    diag: Vec<T>,
    /// Reciprocals of the pivots (solves multiply instead of dividing).
    diag_inv: Vec<T>,
    /// Dense work vector, all zero between calls.
    work: Vec<T>,
    has_structure: bool,
    /// Number of pivoting (full) factorisations done, for diagnostics.
    pub pivoting_factorisations: usize,
}

impl<T: LuScalar> Clone for SparseLu<T> {
    /// A copy with its own workspace (e.g. to fork a simulation that is already factorised).
    fn clone(&self) -> Self {
        Self {
            pattern: self.pattern.clone(),
            col_perm_fwd: self.col_perm_fwd.clone(),
            col_perm_inv: self.col_perm_inv.clone(),
            row_perm_fwd: self.row_perm_fwd.clone(),
            row_perm_inv: self.row_perm_inv.clone(),
            faer_lu: self.faer_lu.clone(),
            workspace: MemBuffer::new(self.workspace_req),
            workspace_req: self.workspace_req,
            l_ptr: self.l_ptr.clone(),
            l_idx: self.l_idx.clone(),
            l_val: self.l_val.clone(),
            u_ptr: self.u_ptr.clone(),
            u_idx: self.u_idx.clone(),
            u_val: self.u_val.clone(),
            diag: self.diag.clone(),
            diag_inv: self.diag_inv.clone(),
            work: self.work.clone(),
            has_structure: self.has_structure,
            pivoting_factorisations: self.pivoting_factorisations,
        }
    }
}

/// A reused pivot smaller than this fraction of its column's largest entry triggers re-pivoting.
const PIVOT_TOLERANCE: f64 = 1e-8;

impl<T: LuScalar> SparseLu<T> {
    /// Computes the fill-reducing order of `pattern` and sizes the workspace.
    pub fn try_new(pattern: SparsePattern) -> Result<Self, SolveError> {
        let n = pattern.n;
        let nnz = pattern.nnz();
        let oom = |_| SolveError::Factorisation("out of memory".into());
        let mut col_perm_fwd = vec![0usize; n];
        let mut col_perm_inv = vec![0usize; n];
        {
            let sym = SymbolicSparseColMatRef::new_checked(n, n, &pattern.col_ptr, None, &pattern.row_idx);
            let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(n, nnz)).map_err(oom)?;
            amd::order(&mut col_perm_fwd, &mut col_perm_inv, sym, amd::Control::default(), MemStack::new(&mut mem))
                .map_err(|e| SolveError::Factorisation(format!("ordering: {e:?}")))?;
        }
        let req = StackReq::any_of(&[
            simplicial::factorize_simplicial_numeric_lu_scratch::<usize, T>(n, n),
            simplicial::solve_in_place_scratch::<usize, T>(n, 1, Par::Seq),
        ]);
        let workspace = MemBuffer::try_new(req).map_err(oom)?;
        let mut lu = Self {
            workspace_req: req,
            col_perm_fwd,
            col_perm_inv,
            row_perm_fwd: vec![0; n],
            row_perm_inv: vec![0; n],
            faer_lu: SimplicialLu::new(),
            workspace,
            l_ptr: vec![0; n + 1],
            l_idx: Vec::new(),
            l_val: Vec::new(),
            u_ptr: vec![0; n + 1],
            u_idx: Vec::new(),
            u_val: Vec::new(),
            diag: vec![T::ZERO; n],
            diag_inv: vec![T::ZERO; n],
            work: vec![T::ZERO; n],
            has_structure: false,
            pivoting_factorisations: 0,
            pattern,
        };
        lu.symbolic_diagonal_pivots();
        Ok(lu)
    }

    /// The factor structure for diagonal pivots in the fill-reducing order: the pattern of L is
    /// the Cholesky pattern of the symmetrised, permuted matrix (found with its elimination
    /// tree), and U's is its transpose. Used until a pivot turns out too small.
    fn symbolic_diagonal_pivots(&mut self) {
        const NONE: usize = usize::MAX;
        let n = self.pattern.n;
        let (fwd, inv) = (&self.col_perm_fwd, &self.col_perm_inv);
        // Rows of each original column, and columns of each original row (the transpose).
        let mut row_ptr = vec![0usize; n + 1];
        for &r in &self.pattern.row_idx {
            row_ptr[r + 1] += 1;
        }
        for r in 0..n {
            row_ptr[r + 1] += row_ptr[r];
        }
        let mut fill = row_ptr.clone();
        let mut row_cols = vec![0usize; self.pattern.nnz()];
        for c in 0..n {
            for p in self.pattern.col_ptr[c]..self.pattern.col_ptr[c + 1] {
                let r = self.pattern.row_idx[p];
                row_cols[fill[r]] = c;
                fill[r] += 1;
            }
        }
        // Neighbours of permuted column k (both triangles), in permuted numbering.
        let neighbours = |k: usize, out: &mut Vec<usize>| {
            out.clear();
            let old = fwd[k];
            for p in self.pattern.col_ptr[old]..self.pattern.col_ptr[old + 1] {
                out.push(inv[self.pattern.row_idx[p]]);
            }
            for p in row_ptr[old]..row_ptr[old + 1] {
                out.push(inv[row_cols[p]]);
            }
        };
        let mut parent = vec![NONE; n];
        let mut ancestor = vec![NONE; n];
        let mut nb = Vec::new();
        for k in 0..n {
            neighbours(k, &mut nb);
            for &i in nb.iter().filter(|&&i| i < k) {
                let mut r = i;
                while ancestor[r] != NONE && ancestor[r] != k {
                    let next = ancestor[r];
                    ancestor[r] = k;
                    r = next;
                }
                if ancestor[r] == NONE {
                    ancestor[r] = k;
                    parent[r] = k;
                }
            }
        }
        // Row k of L (= column k of U) is the union of the tree paths from its neighbours to k.
        let mut marker = vec![NONE; n];
        let mut l_cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        self.u_idx.clear();
        let mut reach = Vec::new();
        for k in 0..n {
            neighbours(k, &mut nb);
            marker[k] = k;
            reach.clear();
            for &i in nb.iter().filter(|&&i| i < k) {
                let mut j = i;
                while marker[j] != k {
                    reach.push(j);
                    marker[j] = k;
                    j = parent[j];
                }
            }
            reach.sort_unstable();
            for &j in &reach {
                l_cols[j].push(k);
            }
            self.u_idx.extend_from_slice(&reach);
            self.u_ptr[k + 1] = self.u_idx.len();
        }
        self.l_idx.clear();
        for j in 0..n {
            self.l_idx.extend_from_slice(&l_cols[j]);
            self.l_ptr[j + 1] = self.l_idx.len();
        }
        self.l_val = vec![T::ZERO; self.l_idx.len()];
        self.u_val = vec![T::ZERO; self.u_idx.len()];
        self.row_perm_fwd.copy_from_slice(&self.col_perm_fwd);
        self.row_perm_inv.copy_from_slice(&self.col_perm_inv);
        self.check_factor_indices();
        self.has_structure = true;
    }

    /// The solve's unchecked scatter relies on this: every factor row index is below n.
    fn check_factor_indices(&self) {
        let n = self.pattern.n;
        assert!(self.l_idx.iter().chain(&self.u_idx).all(|&i| i < n), "factor row index out of range");
        assert!(self.l_ptr.len() == n + 1 && self.u_ptr.len() == n + 1 && self.work.len() == n);
    }

    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }

    /// Numeric factorisation of the matrix with the given values (ordered as the pattern).
    pub fn refactor(&mut self, values: &[T]) -> Result<(), SolveError> {
        assert_eq!(values.len(), self.pattern.nnz(), "values must follow the pattern");
        if self.has_structure && self.refactor_static(values) {
            return Ok(());
        }
        self.factor_pivoting(values)
    }

    /// Pivoting factorisation by faer; records the pivot sequence and the factor structure.
    fn factor_pivoting(&mut self, values: &[T]) -> Result<(), SolveError> {
        self.has_structure = false;
        let n = self.pattern.n;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.pattern.col_ptr, None, &self.pattern.row_idx);
        let mat = SparseColMatRef::new(sym, values);
        let col_perm = PermRef::new_checked(&self.col_perm_fwd, &self.col_perm_inv, n);
        simplicial::factorize_simplicial_numeric_lu(
            &mut self.row_perm_fwd,
            &mut self.row_perm_inv,
            &mut self.faer_lu,
            mat,
            col_perm,
            MemStack::new(&mut self.workspace),
        )?;
        self.pivoting_factorisations += 1;
        // Copy the factors into the static layout: L and U rows are pivot positions already.
        let l = self.faer_lu.l_factor_unsorted();
        let u = self.faer_lu.u_factor_unsorted();
        self.l_idx.clear();
        self.l_val.clear();
        self.u_idx.clear();
        self.u_val.clear();
        let mut column: Vec<(usize, T)> = Vec::new();
        for j in 0..n {
            for (i, &v) in l.row_idx_of_col(j).zip(l.val_of_col(j)) {
                if i != j {
                    self.l_idx.push(i);
                    self.l_val.push(v);
                }
            }
            self.l_ptr[j + 1] = self.l_idx.len();
            column.clear();
            for (i, &v) in u.row_idx_of_col(j).zip(u.val_of_col(j)) {
                if i == j {
                    self.diag[j] = v;
                    self.diag_inv[j] = T::ONE / v;
                } else {
                    column.push((i, v));
                }
            }
            column.sort_unstable_by_key(|&(i, _)| i);
            for &(i, v) in &column {
                self.u_idx.push(i);
                self.u_val.push(v);
            }
            self.u_ptr[j + 1] = self.u_idx.len();
        }
        self.check_factor_indices();
        self.has_structure = true;
        Ok(())
    }

    /// Left-looking numeric sweep on the recorded structure. Returns false (and leaves the factors
    /// invalid) when a pivot is too small, so the caller re-pivots.
    fn refactor_static(&mut self, values: &[T]) -> bool {
        let n = self.pattern.n;
        let x = &mut self.work;
        for j in 0..n {
            // Scatter column j of A (in pivot order) into the work vector.
            let pj = self.col_perm_fwd[j];
            let mut col_max: f64 = 0.0;
            for p in self.pattern.col_ptr[pj]..self.pattern.col_ptr[pj + 1] {
                let v = values[p];
                x[self.row_perm_inv[self.pattern.row_idx[p]]] = v;
                col_max = col_max.max(v.magnitude());
            }
            // Eliminate with the earlier columns named by U's pattern, in increasing order.
            for p in self.u_ptr[j]..self.u_ptr[j + 1] {
                let k = self.u_idx[p];
                let xk = x[k];
                self.u_val[p] = xk;
                x[k] = T::ZERO;
                if xk != T::ZERO {
                    for q in self.l_ptr[k]..self.l_ptr[k + 1] {
                        let xi = x[self.l_idx[q]];
                        x[self.l_idx[q]] = xi - self.l_val[q] * xk;
                    }
                }
            }
            let pivot = x[j];
            x[j] = T::ZERO;
            if !(pivot.magnitude() > PIVOT_TOLERANCE * col_max) || !pivot.finite() {
                // Clear what is left of this column before giving up.
                for q in self.l_ptr[j]..self.l_ptr[j + 1] {
                    x[self.l_idx[q]] = T::ZERO;
                }
                return false;
            }
            self.diag[j] = pivot;
            let pivot_inv = T::ONE / pivot;
            self.diag_inv[j] = pivot_inv;
            for q in self.l_ptr[j]..self.l_ptr[j + 1] {
                let i = self.l_idx[q];
                self.l_val[q] = x[i] * pivot_inv;
                x[i] = T::ZERO;
            }
        }
        true
    }

    /// Solves `A x = rhs` with the last factorisation, overwriting `rhs` with `x`.
    pub fn solve_in_place(&mut self, rhs: &mut [T]) -> Result<(), SolveError> {
        assert!(self.has_structure, "refactor must succeed before solve_in_place");
        let n = self.pattern.n;
        assert_eq!(rhs.len(), n);
        let y = &mut self.work;
        for (yk, &r) in y.iter_mut().zip(&self.row_perm_fwd) {
            *yk = rhs[r];
        }
        // The row indices of L and U are below n (`check_factor_indices`, run whenever the factor
        // structure is built) and y has n entries: the scatter loops, where the solve spends its
        // time, skip the bounds checks.
        // Forward substitution with the unit lower factor, column by column.
        for j in 0..n {
            let yj = y[j];
            if yj != T::ZERO {
                let range = self.l_ptr[j]..self.l_ptr[j + 1];
                // SAFETY: every index < n = y.len() (see above); the slices have equal lengths.
                unsafe { T::scatter_sub(y, &self.l_idx[range.clone()], &self.l_val[range], yj) };
            }
        }
        // Back substitution with the upper factor.
        for j in (0..n).rev() {
            let yj = y[j] * self.diag_inv[j];
            y[j] = yj;
            if yj != T::ZERO {
                let range = self.u_ptr[j]..self.u_ptr[j + 1];
                // SAFETY: as above.
                unsafe { T::scatter_sub(y, &self.u_idx[range.clone()], &self.u_val[range], yj) };
            }
        }
        for (yj, &c) in y.iter_mut().zip(&self.col_perm_fwd) {
            rhs[c] = *yj;
            *yj = T::ZERO;
        }
        if rhs.iter().any(|x| !x.finite()) {
            return Err(SolveError::SingularValues);
        }
        Ok(())
    }

    /// Nonzeros of the L and U factors (fill diagnostics), diagonal included in U.
    pub fn factor_nnz(&self) -> (usize, usize) {
        (self.l_idx.len(), self.u_idx.len() + self.pattern.n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_unsymmetric_system_and_refactors() {
        // A = [[4, 1, 0], [2, 5, 1], [0, 3, 6]]
        let pattern = SparsePattern::from_entries(3, vec![(0, 0), (1, 0), (0, 1), (1, 1), (2, 1), (1, 2), (2, 2)]);
        let pos = |r, c| pattern.position(r, c).unwrap();
        let mut vals = vec![0.0; pattern.nnz()];
        for (r, c, v) in [(0, 0, 4.0), (1, 0, 2.0), (0, 1, 1.0), (1, 1, 5.0), (2, 1, 3.0), (1, 2, 1.0), (2, 2, 6.0)] {
            vals[pos(r, c)] = v;
        }
        let mut lu = SparseLu::<f64>::try_new(pattern.clone()).unwrap();
        lu.refactor(&vals).unwrap();
        let mut b = vec![5.0, 8.0, 9.0]; // A * [1, 1, 1]
        lu.solve_in_place(&mut b).unwrap();
        for x in b {
            assert!((x - 1.0).abs() < 1e-12);
        }
        // Same pattern, new values: 2A.
        let vals2: Vec<f64> = vals.iter().map(|v| 2.0 * v).collect();
        lu.refactor(&vals2).unwrap();
        let mut b = vec![5.0, 8.0, 9.0];
        lu.solve_in_place(&mut b).unwrap();
        for x in b {
            assert!((x - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_diagonal_falls_back_to_pivoting_and_complex_works() {
        // [[0, 2], [3, 1]]: the diagonal pivot order fails at the first column.
        let pattern = SparsePattern::from_entries(2, vec![(0, 0), (1, 0), (0, 1), (1, 1)]);
        let mut vals = vec![0.0; 4];
        vals[pattern.position(1, 0).unwrap()] = 3.0;
        vals[pattern.position(0, 1).unwrap()] = 2.0;
        vals[pattern.position(1, 1).unwrap()] = 1.0;
        let mut lu = SparseLu::<f64>::try_new(pattern.clone()).unwrap();
        lu.refactor(&vals).unwrap();
        assert_eq!(lu.pivoting_factorisations, 1);
        let mut b = vec![2.0, 4.0]; // x = [1, 1]
        lu.solve_in_place(&mut b).unwrap();
        assert!((b[0] - 1.0).abs() < 1e-12 && (b[1] - 1.0).abs() < 1e-12, "{b:?}");

        let c = |re, im| faer::c64::new(re, im);
        let mut cvals = vec![c(0.0, 0.0); 4];
        cvals[pattern.position(0, 0).unwrap()] = c(1.0, 1.0);
        cvals[pattern.position(1, 1).unwrap()] = c(2.0, -1.0);
        cvals[pattern.position(0, 1).unwrap()] = c(0.5, 0.0);
        let mut clu = SparseLu::<faer::c64>::try_new(pattern).unwrap();
        clu.refactor(&cvals).unwrap();
        // x = [1, i]: b = [(1+i) + 0.5 i, (2 - i) i]
        let mut b = vec![c(1.0, 1.5), c(1.0, 2.0)];
        clu.solve_in_place(&mut b).unwrap();
        assert!((b[0] - c(1.0, 0.0)).norm() < 1e-12 && (b[1] - c(0.0, 1.0)).norm() < 1e-12, "{b:?}");
    }
}
