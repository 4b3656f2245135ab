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

    /// `a − Σ vals[k]·y[idx[k]]`: one row of a triangular solve in dot-product form, where the
    /// solves spend their time.
    ///
    /// # Safety
    /// Every `idx[k]` must be below `y.len()`, and `idx` and `vals` must have the same length.
    #[inline(always)]
    unsafe fn sub_dot(a: Self, y: &[Self], idx: &[u32], vals: &[Self]) -> Self {
        let mut s = a;
        for (&i, &v) in idx.iter().zip(vals) {
            // SAFETY: the caller guarantees i < y.len().
            s -= v * unsafe { *y.get_unchecked(i as usize) };
        }
        s
    }

    /// One substitution sweep over `f` ([`RowFactor::substitute_with`] with [`Self::sub_dot`]);
    /// the complex type picks the kernel for the processor it runs on.
    ///
    /// # Safety
    /// Every row and column index of `f` must be below `y.len()`.
    #[inline(always)]
    unsafe fn substitute(f: &RowFactor<Self>, y: &mut [Self]) {
        // SAFETY: passed on from the caller.
        unsafe { f.substitute_with(y, |a, y, idx, vals| Self::sub_dot(a, y, idx, vals)) }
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

    /// With AVX2 and FMA (checked once per solve; the answer is cached by the standard
    /// library), two complex products per instruction; otherwise the generic kernel (the one
    /// the real power-flow solves use, so it is tested on every machine).
    #[inline(always)]
    unsafe fn substitute(f: &RowFactor<Self>, y: &mut [Self]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the features are present; the indices are the caller's guarantee.
            return unsafe { avx2::substitute(f, y) };
        }
        // SAFETY: passed on from the caller.
        unsafe { f.substitute_with(y, |a, y, idx, vals| Self::sub_dot(a, y, idx, vals)) }
    }
}

/// The complex substitution kernels for processors with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::RowFactor;
    use faer::c64;
    use std::arch::x86_64::*;

    /// [`RowFactor::substitute_with`] compiled for AVX2 + FMA, with [`sub_dot`].
    ///
    /// # Safety
    /// The processor must have AVX2 and FMA; every index of `f` must be below `y.len()`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn substitute(f: &RowFactor<c64>, y: &mut [c64]) {
        // SAFETY: passed on from the caller (the closure runs with this function's features).
        unsafe { f.substitute_with(y, |a, y, idx, vals| sub_dot(a, y, idx, vals)) }
    }

    /// `a − Σ vals[k]·y[idx[k]]`, two entries per 256-bit register, four in flight:
    /// `by_re += v·[y.re, y.re]`, `by_im += v·[y.im, y.im]`, then
    /// `Σ v·y = [Σ v.re y.re − Σ v.im y.im, Σ v.im y.re + Σ v.re y.im]`.
    ///
    /// # Safety
    /// As [`substitute`]; `idx` and `vals` have the same length.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn sub_dot(a: c64, y: &[c64], idx: &[u32], vals: &[c64]) -> c64 {
        // SAFETY: c64 is two f64 (re, im) in that order (num_complex::Complex is repr(C)); the
        // indices are below y.len() and k stays below idx.len() = vals.len().
        unsafe {
            let yp = y.as_ptr() as *const f64;
            let vp = vals.as_ptr() as *const f64;
            let load_y = |k: usize| _mm_loadu_pd(yp.add(2 * *idx.get_unchecked(k) as usize));
            let n = idx.len();
            let (mut by_re0, mut by_im0) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            let (mut by_re1, mut by_im1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            let mut k = 0;
            while k + 4 <= n {
                let v01 = _mm256_loadu_pd(vp.add(2 * k));
                let y01 = _mm256_set_m128d(load_y(k + 1), load_y(k));
                let v23 = _mm256_loadu_pd(vp.add(2 * k + 4));
                let y23 = _mm256_set_m128d(load_y(k + 3), load_y(k + 2));
                by_re0 = _mm256_fmadd_pd(v01, _mm256_movedup_pd(y01), by_re0);
                by_im0 = _mm256_fmadd_pd(v01, _mm256_permute_pd::<0b1111>(y01), by_im0);
                by_re1 = _mm256_fmadd_pd(v23, _mm256_movedup_pd(y23), by_re1);
                by_im1 = _mm256_fmadd_pd(v23, _mm256_permute_pd::<0b1111>(y23), by_im1);
                k += 4;
            }
            if k + 2 <= n {
                let v01 = _mm256_loadu_pd(vp.add(2 * k));
                let y01 = _mm256_set_m128d(load_y(k + 1), load_y(k));
                by_re0 = _mm256_fmadd_pd(v01, _mm256_movedup_pd(y01), by_re0);
                by_im0 = _mm256_fmadd_pd(v01, _mm256_permute_pd::<0b1111>(y01), by_im0);
                k += 2;
            }
            let by_re = _mm256_add_pd(by_re0, by_re1);
            let by_im = _mm256_add_pd(by_im0, by_im1);
            let mut re = _mm_add_pd(_mm256_castpd256_pd128(by_re), _mm256_extractf128_pd::<1>(by_re));
            let mut im = _mm_add_pd(_mm256_castpd256_pd128(by_im), _mm256_extractf128_pd::<1>(by_im));
            if k < n {
                let v = _mm_loadu_pd(vp.add(2 * k));
                let yk = load_y(k);
                re = _mm_fmadd_pd(v, _mm_unpacklo_pd(yk, yk), re);
                im = _mm_fmadd_pd(v, _mm_unpackhi_pd(yk, yk), im);
            }
            let mut by_re = [0.0f64; 2];
            let mut by_im = [0.0f64; 2];
            _mm_storeu_pd(by_re.as_mut_ptr(), re);
            _mm_storeu_pd(by_im.as_mut_ptr(), im);
            c64::new(a.re - (by_re[0] - by_im[1]), a.im - (by_re[1] + by_im[0]))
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
    /// The same factors by rows, in the order the solves visit them (see [`RowFactor`]).
    l_rows: RowFactor<T>,
    u_rows: RowFactor<T>,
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
            l_rows: self.l_rows.clone(),
            u_rows: self.u_rows.clone(),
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
            l_rows: RowFactor::empty(),
            u_rows: RowFactor::empty(),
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
        self.build_row_structure();
        self.check_factor_indices();
        self.has_structure = true;
    }

    /// The by-row copies of the factor structure (see [`RowFactor`]).
    fn build_row_structure(&mut self) {
        let n = self.pattern.n;
        assert!(u32::try_from(n).is_ok(), "matrix dimension {n} does not fit u32 indices");
        self.l_rows = RowFactor::new(n, &self.l_ptr, &self.l_idx, Triangle::Lower);
        self.u_rows = RowFactor::new(n, &self.u_ptr, &self.u_idx, Triangle::Upper);
    }

    /// Copies the factor values into the by-row layout the solves read; U's rows are scaled by
    /// the reciprocal pivot, so the back substitution is `x = D⁻¹y − (D⁻¹U) x`.
    fn copy_values_to_rows(&mut self) {
        for (q, &r) in self.l_rows.to_row.iter().enumerate() {
            self.l_rows.val[r] = self.l_val[q];
        }
        for j in 0..self.pattern.n {
            for p in self.u_ptr[j]..self.u_ptr[j + 1] {
                let i = self.u_idx[p];
                self.u_rows.val[self.u_rows.to_row[p]] = self.u_val[p] * self.diag_inv[i];
            }
        }
        for (scale, &i) in self.u_rows.scale.iter_mut().zip(&self.u_rows.row) {
            *scale = self.diag_inv[i as usize];
        }
    }

    /// The solve's unchecked loads rely on this: every factor index is below n.
    fn check_factor_indices(&self) {
        let n = self.pattern.n;
        assert!(self.l_idx.iter().chain(&self.u_idx).all(|&i| i < n), "factor row index out of range");
        assert!(self.l_ptr.len() == n + 1 && self.u_ptr.len() == n + 1 && self.work.len() == n);
        for f in [&self.l_rows, &self.u_rows] {
            assert!(f.row.iter().chain(&f.idx).all(|&i| (i as usize) < n), "factor row index out of range");
            assert!(f.ptr.len() == f.row.len() + 1 && f.idx.len() == f.val.len() && f.ptr.last() == Some(&f.idx.len()));
            assert!(f.scale.is_empty() || f.scale.len() == f.row.len());
        }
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
        self.build_row_structure();
        self.copy_values_to_rows();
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
        self.copy_values_to_rows();
        true
    }

    /// Solves `A x = rhs` with the last factorisation, overwriting `rhs` with `x`.
    pub fn solve_in_place(&mut self, rhs: &mut [T]) -> Result<(), SolveError> {
        let n = self.pattern.n;
        assert_eq!(rhs.len(), n);
        let mut y = std::mem::take(&mut self.work);
        for (yk, &r) in y.iter_mut().zip(&self.row_perm_fwd) {
            *yk = rhs[r];
        }
        self.solve_pivot_order(&mut y);
        let mut finite = true;
        for (yj, &c) in y.iter_mut().zip(&self.col_perm_fwd) {
            finite &= yj.finite();
            rhs[c] = *yj;
            *yj = T::ZERO;
        }
        self.work = y;
        if !finite {
            return Err(SolveError::SingularValues);
        }
        Ok(())
    }

    /// The solve on vectors in pivot order: `y` holds `rhs[row_order()[k]]` on entry and
    /// `x[col_order()[k]]` on return. For callers that build the right-hand side and read the
    /// solution themselves (the network solution), saving the two permutation passes; the
    /// caller checks the result for non-finite values.
    pub fn solve_pivot_order(&self, y: &mut [T]) {
        assert!(self.has_structure, "refactor must succeed before solving");
        assert_eq!(y.len(), self.pattern.n);
        // The indices of the by-row factors are below n (`check_factor_indices`, run whenever the
        // factor structure is built) and y has n entries: the dot products, where the solve
        // spends its time, skip the bounds checks.
        // SAFETY (both calls): see above.
        unsafe { T::substitute(&self.l_rows, y) };
        unsafe { T::substitute(&self.u_rows, y) };
    }

    /// The original row each pivot-order entry of the right-hand side comes from.
    pub fn row_order(&self) -> &[usize] {
        &self.row_perm_fwd
    }

    /// The original column (unknown) each pivot-order entry of the solution goes to.
    pub fn col_order(&self) -> &[usize] {
        &self.col_perm_fwd
    }

    /// Bytes these factors hold on the heap (an estimate: vector capacities; faer's pivoting
    /// factors, present only after a pivoting factorisation, by their lengths).
    pub fn heap_bytes(&self) -> usize {
        use crate::heap::vec_bytes;
        let faer = if self.pivoting_factorisations > 0 {
            let factor = |m: faer::sparse::SparseColMatRef<'_, usize, T>| {
                (m.ncols() + 1 + m.compute_nnz()) * std::mem::size_of::<usize>() + m.compute_nnz() * std::mem::size_of::<T>()
            };
            factor(self.faer_lu.l_factor_unsorted()) + factor(self.faer_lu.u_factor_unsorted())
        } else {
            0
        };
        vec_bytes(&self.pattern.col_ptr)
            + vec_bytes(&self.pattern.row_idx)
            + vec_bytes(&self.col_perm_fwd)
            + vec_bytes(&self.col_perm_inv)
            + vec_bytes(&self.row_perm_fwd)
            + vec_bytes(&self.row_perm_inv)
            + faer
            + self.workspace_req.size_bytes()
            + vec_bytes(&self.l_ptr)
            + vec_bytes(&self.l_idx)
            + vec_bytes(&self.l_val)
            + vec_bytes(&self.u_ptr)
            + vec_bytes(&self.u_idx)
            + vec_bytes(&self.u_val)
            + vec_bytes(&self.diag)
            + vec_bytes(&self.diag_inv)
            + self.l_rows.heap_bytes()
            + self.u_rows.heap_bytes()
            + vec_bytes(&self.work)
    }

    /// Nonzeros of the L and U factors (fill diagnostics), diagonal included in U.
    pub fn factor_nnz(&self) -> (usize, usize) {
        (self.l_idx.len(), self.u_idx.len() + self.pattern.n)
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Triangle {
    Lower,
    Upper,
}

/// A strictly triangular factor by rows, for the solves in dot-product form: each unknown is
/// summed in registers and stored once, instead of scattering every product.
///
/// Rows with no entries are left out (of L; U visits every row for its pivot scaling), and the
/// others are visited by dependency level (a row
/// comes after every row it reads), shortest first within a level. Rows of one level are
/// independent, and runs of equal length keep the inner loop's branches predictable: with
/// AMD-ordered network factors most rows hold 1–5 entries, so the per-row overhead, not the
/// arithmetic, set the solve's time (about 4.7 cycles per entry before this order, on
/// ACTIVSg2000).
#[derive(Clone)]
pub struct RowFactor<T> {
    /// The unknown each visited row updates, in visiting order.
    row: Vec<u32>,
    /// Entries of visited row r: `ptr[r]..ptr[r + 1]` in `idx` (columns) and `val`.
    ptr: Vec<usize>,
    idx: Vec<u32>,
    val: Vec<T>,
    /// The by-row position of each by-column entry of the factor it was built from.
    to_row: Vec<usize>,
    /// Maximal runs of visited rows with one level and one length, in order.
    runs: Vec<Run>,
    /// Per visited row, the factor its right-hand side is multiplied by first (U: the reciprocal
    /// pivot, with U's values scaled to match, so `x = D⁻¹y − (D⁻¹U)x` in one sweep); empty for
    /// L, whose diagonal is one.
    scale: Vec<T>,
}

/// Consecutive visited rows `first..first + count` of one dependency level, each with `len`
/// entries, stored one after the other from `ptr[first]`.
#[derive(Clone, Copy)]
struct Run {
    first: usize,
    count: usize,
    len: usize,
}

impl<T: LuScalar> RowFactor<T> {
    fn heap_bytes(&self) -> usize {
        use crate::heap::vec_bytes;
        vec_bytes(&self.row)
            + vec_bytes(&self.ptr)
            + vec_bytes(&self.idx)
            + vec_bytes(&self.val)
            + vec_bytes(&self.to_row)
            + vec_bytes(&self.runs)
            + vec_bytes(&self.scale)
    }

    fn empty() -> Self {
        Self { row: Vec::new(), ptr: vec![0], idx: Vec::new(), val: Vec::new(), to_row: Vec::new(), runs: Vec::new(), scale: Vec::new() }
    }

    /// From a factor by columns (`col_ptr`, `row_idx`, rows strictly below or above the
    /// diagonal as `triangle` says).
    fn new(n: usize, col_ptr: &[usize], row_idx: &[usize], triangle: Triangle) -> Self {
        // Transpose: the columns of each row, ascending.
        let mut row_ptr = vec![0usize; n + 1];
        for &i in row_idx {
            row_ptr[i + 1] += 1;
        }
        for i in 0..n {
            row_ptr[i + 1] += row_ptr[i];
        }
        let mut next = row_ptr.clone();
        let mut cols = vec![0usize; row_idx.len()];
        let mut source = vec![0usize; row_idx.len()];
        for j in 0..n {
            for q in col_ptr[j]..col_ptr[j + 1] {
                let i = row_idx[q];
                cols[next[i]] = j;
                source[next[i]] = q;
                next[i] += 1;
            }
        }
        // Dependency levels, in the order a plain substitution would go.
        let mut level = vec![0usize; n];
        let order: Vec<usize> = match triangle {
            Triangle::Lower => (0..n).collect(),
            Triangle::Upper => (0..n).rev().collect(),
        };
        for &i in &order {
            level[i] = cols[row_ptr[i]..row_ptr[i + 1]].iter().map(|&j| level[j] + 1).max().unwrap_or(0);
        }
        let len = |i: usize| row_ptr[i + 1] - row_ptr[i];
        // U's rows carry the pivot scaling, so it visits every row; L skips the empty ones.
        let mut visit: Vec<usize> = (0..n).filter(|&i| triangle == Triangle::Upper || len(i) > 0).collect();
        visit.sort_by_key(|&i| (level[i], len(i), i));
        let mut f = Self {
            row: Vec::with_capacity(visit.len()),
            ptr: Vec::with_capacity(visit.len() + 1),
            idx: Vec::with_capacity(row_idx.len()),
            val: vec![T::ZERO; row_idx.len()],
            to_row: vec![0; row_idx.len()],
            runs: Vec::new(),
            scale: if triangle == Triangle::Upper { vec![T::ZERO; visit.len()] } else { Vec::new() },
        };
        f.ptr.push(0);
        for (r, &i) in visit.iter().enumerate() {
            match f.runs.last_mut() {
                Some(run) if level[visit[run.first]] == level[i] && run.len == len(i) => run.count += 1,
                _ => f.runs.push(Run { first: r, count: 1, len: len(i) }),
            }
            f.row.push(i as u32);
            for p in row_ptr[i]..row_ptr[i + 1] {
                f.to_row[source[p]] = f.idx.len();
                f.idx.push(cols[p] as u32);
            }
            f.ptr.push(f.idx.len());
        }
        f
    }

    /// `y[i] -= Σ val·y[idx]` for every visited row, in order, with `dot(a, y, idx, vals)`
    /// computing `a − Σ vals·y[idx]` for the longer rows.
    ///
    /// # Safety
    /// Every `row` and `idx` entry must be below `y.len()` (`check_factor_indices`), and `dot`
    /// must be safe to call with such indices.
    #[inline(always)]
    unsafe fn substitute_with(&self, y: &mut [T], dot: impl Fn(T, &[T], &[u32], &[T]) -> T) {
        for run in &self.runs {
            // SAFETY: passed on from the caller.
            unsafe {
                match run.len {
                    0 => self.substitute_fixed::<0>(y, run),
                    1 => self.substitute_fixed::<1>(y, run),
                    2 => self.substitute_fixed::<2>(y, run),
                    3 => self.substitute_fixed::<3>(y, run),
                    4 => self.substitute_fixed::<4>(y, run),
                    _ => self.substitute_rows(y, run, &dot),
                }
            }
        }
    }

    /// A run of rows of `L` entries each, with the inner loop unrolled: the rows of a run do not
    /// depend on each other, so the processor overlaps them.
    ///
    /// # Safety
    /// As [`Self::substitute_with`].
    #[inline(always)]
    unsafe fn substitute_fixed<const L: usize>(&self, y: &mut [T], run: &Run) {
        let start = self.ptr[run.first];
        for r in 0..run.count {
            let e = start + r * L;
            // SAFETY: the indices are below y.len() (caller) and the run's entries exist by
            // construction.
            unsafe {
                let i = *self.row.get_unchecked(run.first + r) as usize;
                let mut s = self.scaled(y, run.first + r, i);
                for k in 0..L {
                    s -= *self.val.get_unchecked(e + k) * *y.get_unchecked(*self.idx.get_unchecked(e + k) as usize);
                }
                *y.get_unchecked_mut(i) = s;
            }
        }
    }

    /// `y[i]`, times the scale of visited row `r` if there is one.
    ///
    /// # Safety
    /// `i < y.len()` and `r` a visited row.
    #[inline(always)]
    unsafe fn scaled(&self, y: &[T], r: usize, i: usize) -> T {
        // SAFETY: the caller's guarantee; `scale` is empty or has one entry per visited row.
        unsafe {
            let yi = *y.get_unchecked(i);
            if self.scale.is_empty() {
                yi
            } else {
                yi * *self.scale.get_unchecked(r)
            }
        }
    }

    /// A run of longer rows, each a `dot`.
    ///
    /// # Safety
    /// As [`Self::substitute_with`].
    #[inline(always)]
    unsafe fn substitute_rows(&self, y: &mut [T], run: &Run, dot: &impl Fn(T, &[T], &[u32], &[T]) -> T) {
        let start = self.ptr[run.first];
        for r in 0..run.count {
            let e = start + r * run.len;
            // SAFETY: as in `substitute_fixed`.
            unsafe {
                let i = *self.row.get_unchecked(run.first + r) as usize;
                let a = self.scaled(y, run.first + r, i);
                let s = dot(a, y, self.idx.get_unchecked(e..e + run.len), self.val.get_unchecked(e..e + run.len));
                *y.get_unchecked_mut(i) = s;
            }
        }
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
