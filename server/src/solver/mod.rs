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
    pub fn from_entries(n: usize, entries: Vec<(usize, usize)>) -> Self {
        // The entries by column (a counting sort: the columns are 0..n), then each column's rows
        // sorted and deduplicated (a few each).
        let mut start = vec![0usize; n + 1];
        for &(r, c) in &entries {
            debug_assert!(r < n && c < n);
            start[c + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut rows = vec![0usize; entries.len()];
        for &(r, c) in &entries {
            rows[next[c]] = r;
            next[c] += 1;
        }
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(entries.len());
        for c in 0..n {
            let column = &mut rows[start[c]..start[c + 1]];
            column.sort_unstable();
            let first = row_idx.len();
            for &r in column.iter() {
                if row_idx.len() == first || row_idx.last() != Some(&r) {
                    row_idx.push(r);
                }
            }
            col_ptr[c + 1] = row_idx.len();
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
    /// Whether the by-row factors also keep the four-row layout of [`Lanes`] (complex factors on
    /// x86-64, whose AVX2 kernel reads it).
    const LANES: bool = false;
    /// Real and imaginary parts (the lane layout stores them apart).
    fn parts(self) -> [f64; 2];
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
    fn parts(self) -> [f64; 2] {
        [self, 0.0]
    }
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
    const LANES: bool = cfg!(target_arch = "x86_64");
    fn parts(self) -> [f64; 2] {
        [self.re, self.im]
    }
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
            // SAFETY: the features are present; the indices are the caller's guarantee (the lane
            // layout's indices are the factor's own, `Lanes::new`).
            return unsafe { avx2::substitute_lanes(f, y) };
        }
        // SAFETY: passed on from the caller.
        unsafe { f.substitute_with(y, |a, y, idx, vals| Self::sub_dot(a, y, idx, vals)) }
    }
}

/// The complex substitution kernel for processors with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{LaneStep, RowFactor};
    use crate::vector::complex_lanes;
    use faer::c64;
    use std::arch::x86_64::*;

    /// [`RowFactor::substitute_with`] in the order of the factor's [`super::Lanes`]: a group's
    /// rows (independent, of one dependency level) side by side, one per 64-bit lane, and a row
    /// alone with its entries side by side, four at a time; real and imaginary parts in a
    /// register each. The same products as the generic kernel, summed in another order and
    /// with fused multiply-adds (so not the same roundings).
    ///
    /// # Safety
    /// The processor must have AVX2 and FMA; every index of `f` must be below `y.len()`, and
    /// `f.lanes` was built with `f` (its offsets are `f`'s indices, `Lanes::new`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn substitute_lanes(f: &RowFactor<c64>, y: &mut [c64]) {
        let lanes = &f.lanes;
        let scaled = !lanes.scale.is_empty();
        // SAFETY: every offset of the lanes is 16 times an index of `f`, below y.len() (the
        // caller's guarantee); c64 is two f64 (re, im) in that order (repr(C)); the item ranges
        // are within `steps` and `scale` (`check_factor_indices`).
        unsafe {
            let base = y.as_mut_ptr() as *mut u8;
            // (re, im) − Σ v·y over the steps, lane by lane; the four products of a step go to
            // four sums, so no sum waits on another within a step.
            let subtract = |steps: &[LaneStep], re: __m256d, im: __m256d| {
                let zero = _mm256_setzero_pd();
                let (mut re_a, mut re_b, mut im_a, mut im_b) = (re, zero, im, zero);
                for step in steps {
                    let (yr, yi) = complex_lanes::load(base, &step.at);
                    let (vr, vi) = (_mm256_loadu_pd(step.re.as_ptr()), _mm256_loadu_pd(step.im.as_ptr()));
                    re_a = _mm256_fnmadd_pd(vr, yr, re_a);
                    re_b = _mm256_fmadd_pd(vi, yi, re_b);
                    im_a = _mm256_fnmadd_pd(vr, yi, im_a);
                    im_b = _mm256_fnmadd_pd(vi, yr, im_b);
                }
                (_mm256_add_pd(re_a, re_b), _mm256_add_pd(im_a, im_b))
            };
            // (re, im)·(scale re, scale im), lane by lane.
            let scale = |re: __m256d, im: __m256d, s: &[[f64; 4]; 2]| {
                let (cr, ci) = (_mm256_loadu_pd(s[0].as_ptr()), _mm256_loadu_pd(s[1].as_ptr()));
                (_mm256_fmsub_pd(re, cr, _mm256_mul_pd(im, ci)), _mm256_fmadd_pd(re, ci, _mm256_mul_pd(im, cr)))
            };
            for (g, item) in lanes.items.iter().enumerate() {
                let steps = lanes.steps.get_unchecked(item.start as usize..item.start as usize + item.len as usize);
                let rows = item.rows;
                if item.count == 1 {
                    // One row: [y, 0, 0, 0] (scaled), less its entries' products in four lanes,
                    // which are then added up.
                    let row = base.add(rows[0] as usize) as *mut f64;
                    let (mut re, mut im) = (_mm256_set_pd(0.0, 0.0, 0.0, *row), _mm256_set_pd(0.0, 0.0, 0.0, *row.add(1)));
                    if scaled {
                        (re, im) = scale(re, im, lanes.scale.get_unchecked(g));
                    }
                    let (re, im) = subtract(steps, re, im);
                    // [re0 + re1 + re2 + re3, im0 + im1 + im2 + im3]
                    let pairs = _mm256_hadd_pd(re, im); // [re0+re1, im0+im1, re2+re3, im2+im3]
                    let sum = _mm_add_pd(_mm256_castpd256_pd128(pairs), _mm256_extractf128_pd::<1>(pairs));
                    _mm_storeu_pd(row, sum);
                    continue;
                }
                // Lane l is row l.
                let (mut re, mut im) = complex_lanes::load(base, &item.rows);
                if scaled {
                    (re, im) = scale(re, im, lanes.scale.get_unchecked(g));
                }
                let (re, im) = subtract(steps, re, im);
                complex_lanes::store(base, &item.rows, re, im);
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
        if T::LANES {
            for f in [&mut self.l_rows, &mut self.u_rows] {
                f.lanes.fill(&f.val, &f.scale);
            }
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
            let lanes = &f.lanes;
            let in_range = |offset: u32| offset.is_multiple_of(ENTRY_BYTES) && ((offset / ENTRY_BYTES) as usize) < n;
            assert!(lanes.items.iter().all(|g| g.rows.iter().all(|&r| in_range(r))), "lane row offset out of range");
            assert!(lanes.steps.iter().all(|s| s.at.iter().all(|&c| in_range(c))), "lane column offset out of range");
            assert!(lanes.items.iter().all(|g| g.start as usize + g.len as usize <= lanes.steps.len()), "lane steps out of range");
            assert!(lanes.scale.is_empty() || lanes.scale.len() == lanes.items.len());
            assert!(
                !T::LANES || lanes.items.iter().map(|g| g.count as usize).sum::<usize>() == f.row.len(),
                "every visited row in the lanes"
            );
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
                    let column = self.l_ptr[k]..self.l_ptr[k + 1];
                    let (idx, val) = (&self.l_idx[column.clone()], &self.l_val[column]);
                    // SAFETY (both loops): the factor's row indices are below n = x.len()
                    // (`check_factor_indices`, run whenever the structure is built, which a static
                    // refactorisation needs). This is where the time goes: four entries a turn.
                    let (mut idx4, mut val4) = (idx.chunks_exact(4), val.chunks_exact(4));
                    for (i, l) in (&mut idx4).zip(&mut val4) {
                        for q in 0..4 {
                            let xi = unsafe { x.get_unchecked_mut(i[q]) };
                            *xi -= l[q] * xk;
                        }
                    }
                    for (&i, &l) in idx4.remainder().iter().zip(val4.remainder()) {
                        let xi = unsafe { x.get_unchecked_mut(i) };
                        *xi -= l * xk;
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
    /// The same rows four at a time, for the complex AVX2 kernel (empty unless `T::LANES`).
    lanes: Lanes,
}

/// Consecutive visited rows `first..first + count` of one dependency level, each with `len`
/// entries, stored one after the other from `ptr[first]`.
#[derive(Clone, Copy)]
struct Run {
    first: usize,
    count: usize,
    len: usize,
}

/// A triangular factor's visited rows as the complex AVX2 kernel reads them
/// (`avx2::substitute_lanes`). Within each dependency level, up to four rows (shortest first,
/// as [`RowFactor`] visits them) are one group, evaluated side by side, one row per vector lane;
/// entry k of every row of a group is one [`LaneStep`]. Most rows of a network factor are short
/// (1–5 entries), so one row at a time the per-row work (loading and storing the unknown, the
/// pivot scaling, the loop) cost as much as the products; a group shares it four ways. A row
/// that shares its level with no other (the long rows near the end of the factor) or that would
/// cost more in a padded group than alone (`Lanes::new`) is an item of its own, whose entries
/// are side by side, four per step.
#[derive(Clone, Default)]
struct Lanes {
    items: Vec<LaneItem>,
    steps: Vec<LaneStep>,
    /// Per item, the lanes' pivot scaling (real parts, imaginary parts; a row alone: lane 0);
    /// empty for L.
    scale: Vec<[[f64; 4]; 2]>,
    /// Per lane of every step (`4 k + lane`), the by-row entry its value comes from (`u32::MAX`:
    /// padding, value zero); per lane of every item (`4 item + lane`), the visited row whose
    /// scale it takes.
    value_source: Vec<u32>,
    scale_source: Vec<u32>,
}

/// A group of `count` (2–4) visited rows, or (`count` = 1) a row alone, with its `len` steps
/// from `steps[start]`. `rows`: byte offsets (16 × index) of the unknowns the lanes update; a
/// short group's last lanes repeat its first row, which computes and stores the same value again.
#[derive(Clone, Copy)]
struct LaneItem {
    rows: [u32; 4],
    count: u32,
    start: u32,
    len: u32,
}

/// Four entries: entry k of each row of a group, or four consecutive entries of a row alone.
/// `at`: the byte offsets (16 × column) of the unknowns they multiply. Padding has value zero at
/// an offset the item reads anyway (its row's last column, or its own unknown when it has none).
#[derive(Clone, Copy, Default)]
struct LaneStep {
    at: [u32; 4],
    re: [f64; 4],
    im: [f64; 4],
}

/// The lanes keep byte offsets into the complex vector ([`crate::vector::C64_BYTES`]).
const ENTRY_BYTES: u32 = crate::vector::C64_BYTES;

impl Lanes {
    /// Relative instruction costs of a row alone and of a padded group, from the kernel's loop
    /// (about 18 instructions a step, and 30 a row or group around it).
    fn single_cost(len: usize) -> usize {
        30 + 18 * len.div_ceil(4)
    }
    fn group_cost(len: usize) -> usize {
        30 + 18 * len
    }

    /// From the visited rows of `f` (rows, `ptr`, `idx` in visiting order) and each visited row's
    /// dependency level.
    fn new<T>(f: &RowFactor<T>, levels: &[usize], scaled: bool) -> Self {
        let n = f.row.iter().chain(&f.idx).map(|&i| i as usize + 1).max().unwrap_or(0);
        assert!(n.checked_mul(ENTRY_BYTES as usize).is_some_and(|b| u32::try_from(b).is_ok()), "matrix too large for the lane offsets");
        let mut lanes = Self::default();
        let len = |r: usize| f.ptr[r + 1] - f.ptr[r];
        // A row's column k, or the padding column past its end.
        let column = |r: usize, k: usize| {
            let (p, e) = (f.ptr[r], f.ptr[r + 1]);
            if p + k < e {
                (f.idx[p + k], (p + k) as u32)
            } else if e > p {
                (f.idx[e - 1], u32::MAX)
            } else {
                (f.row[r], u32::MAX)
            }
        };
        let nv = f.row.len();
        let mut first = 0;
        while first < nv {
            let mut end = first + 1;
            while end < nv && levels[end] == levels[first] {
                end += 1;
            }
            for chunk in (first..end).collect::<Vec<_>>().chunks(4) {
                let max_len = chunk.iter().map(|&r| len(r)).max().unwrap_or(0);
                let alone: usize = chunk.iter().map(|&r| Self::single_cost(len(r))).sum();
                if chunk.len() == 1 || Self::group_cost(max_len) >= alone {
                    for &r in chunk {
                        let start = lanes.steps.len();
                        for k in (0..len(r)).step_by(4) {
                            let mut step = LaneStep::default();
                            for l in 0..4 {
                                let (j, source) = column(r, k + l);
                                step.at[l] = j * ENTRY_BYTES;
                                lanes.value_source.push(source);
                            }
                            lanes.steps.push(step);
                        }
                        let rows = [f.row[r] * ENTRY_BYTES; 4];
                        lanes.items.push(LaneItem { rows, count: 1, start: start as u32, len: (lanes.steps.len() - start) as u32 });
                        if scaled {
                            lanes.scale.push([[0.0; 4]; 2]);
                            lanes.scale_source.extend([r as u32, u32::MAX, u32::MAX, u32::MAX]);
                        }
                    }
                    continue;
                }
                let lane_row = |l: usize| if l < chunk.len() { chunk[l] } else { chunk[0] };
                let start = lanes.steps.len();
                for k in 0..max_len {
                    let mut step = LaneStep::default();
                    for l in 0..4 {
                        let (j, source) = column(lane_row(l), k);
                        step.at[l] = j * ENTRY_BYTES;
                        lanes.value_source.push(source);
                    }
                    lanes.steps.push(step);
                }
                let rows = [0, 1, 2, 3].map(|l| f.row[lane_row(l)] * ENTRY_BYTES);
                lanes.items.push(LaneItem { rows, count: chunk.len() as u32, start: start as u32, len: max_len as u32 });
                if scaled {
                    lanes.scale.push([[0.0; 4]; 2]);
                    lanes.scale_source.extend([0, 1, 2, 3].map(|l| lane_row(l) as u32));
                }
            }
            first = end;
        }
        lanes
    }

    /// Copies the values (and the scales) of `f` into the lane layout.
    fn fill<T: LuScalar>(&mut self, val: &[T], scale: &[T]) {
        let part = |source: u32, of: &[T]| if source == u32::MAX { [0.0, 0.0] } else { of[source as usize].parts() };
        for (k, step) in self.steps.iter_mut().enumerate() {
            for l in 0..4 {
                [step.re[l], step.im[l]] = part(self.value_source[4 * k + l], val);
            }
        }
        for (g, s) in self.scale.iter_mut().enumerate() {
            for l in 0..4 {
                [s[0][l], s[1][l]] = part(self.scale_source[4 * g + l], scale);
            }
        }
    }

    fn heap_bytes(&self) -> usize {
        use crate::heap::vec_bytes;
        vec_bytes(&self.items)
            + vec_bytes(&self.steps)
            + vec_bytes(&self.scale)
            + vec_bytes(&self.value_source)
            + vec_bytes(&self.scale_source)
    }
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
            + self.lanes.heap_bytes()
    }

    fn empty() -> Self {
        Self {
            row: Vec::new(),
            ptr: vec![0],
            idx: Vec::new(),
            val: Vec::new(),
            to_row: Vec::new(),
            runs: Vec::new(),
            scale: Vec::new(),
            lanes: Lanes::default(),
        }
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
            lanes: Lanes::default(),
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
        if T::LANES {
            let levels: Vec<usize> = visit.iter().map(|&i| level[i]).collect();
            f.lanes = Lanes::new(&f, &levels, triangle == Triangle::Upper);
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

    /// A network-like complex matrix: a 30 × 30 grid of buses with a few long ties, so that AMD
    /// leaves short rows in wide levels and long rows in a chain at the end (both lane item
    /// kinds, groups of every size and padding).
    fn grid_network() -> (SparsePattern, Vec<faer::c64>) {
        let side = 30;
        let n = side * side;
        let mut entries: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
        let mut branches = Vec::new();
        for r in 0..side {
            for c in 0..side {
                let i = r * side + c;
                if c + 1 < side {
                    branches.push((i, i + 1));
                }
                if r + 1 < side {
                    branches.push((i, i + side));
                }
            }
        }
        for k in 0..40 {
            branches.push(((k * 37) % n, (k * 211 + 500) % n));
        }
        branches.retain(|&(a, b)| a != b);
        for &(a, b) in &branches {
            entries.push((a, b));
            entries.push((b, a));
        }
        let pattern = SparsePattern::from_entries(n, entries);
        let mut vals = vec![faer::c64::new(0.0, 0.0); pattern.nnz()];
        for (k, &(a, b)) in branches.iter().enumerate() {
            // A series admittance g − jb with some spread, and slightly unsymmetric (taps).
            let y = faer::c64::new(1.0 + 0.1 * (k % 7) as f64, -10.0 - (k % 5) as f64);
            let tap = 1.0 + 0.01 * (k % 3) as f64;
            vals[pattern.position(a, b).unwrap()] -= y / tap;
            vals[pattern.position(b, a).unwrap()] -= y;
            vals[pattern.position(a, a).unwrap()] += y / (tap * tap);
            vals[pattern.position(b, b).unwrap()] += y;
        }
        for i in 0..n {
            vals[pattern.position(i, i).unwrap()] += faer::c64::new(0.05, 0.02 * (i % 3) as f64);
        }
        (pattern, vals)
    }

    #[test]
    fn the_lane_kernel_solves_a_network_matrix_as_the_generic_one_does() {
        let (pattern, vals) = grid_network();
        let n = pattern.n;
        let mut lu = SparseLu::<faer::c64>::try_new(pattern.clone()).unwrap();
        lu.refactor(&vals).unwrap();
        assert_eq!(lu.pivoting_factorisations, 0);
        // Both item kinds and padded groups are there, and every visited row is in one item.
        for f in [&lu.l_rows, &lu.u_rows] {
            let lanes = &f.lanes;
            if !faer::c64::LANES {
                assert!(lanes.items.is_empty());
                continue;
            }
            assert!(lanes.items.iter().any(|g| g.count == 1) && lanes.items.iter().any(|g| g.count == 4));
            assert!(lanes.items.iter().any(|g| g.count == 2 || g.count == 3));
            assert!(lanes.value_source.contains(&u32::MAX));
            assert_eq!(lanes.items.iter().map(|g| g.count as usize).sum::<usize>(), f.row.len());
        }
        // b = A x for a known x.
        let x: Vec<faer::c64> = (0..n).map(|i| faer::c64::new((0.3 * i as f64).sin(), (0.7 * i as f64).cos())).collect();
        let mut b = vec![faer::c64::new(0.0, 0.0); n];
        for c in 0..n {
            for p in pattern.col_ptr[c]..pattern.col_ptr[c + 1] {
                b[pattern.row_idx[p]] += vals[p] * x[c];
            }
        }
        let mut solved = b.clone();
        lu.solve_in_place(&mut solved).unwrap();
        let err = solved.iter().zip(&x).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(err < 1e-10, "solution error {err:e}");
        // The generic kernel on the same factors, in pivot order: the same solution up to rounding.
        let mut generic: Vec<faer::c64> = lu.row_order().iter().map(|&r| b[r]).collect();
        let dot = |a, y: &[faer::c64], idx: &[u32], vals: &[faer::c64]| unsafe { <faer::c64 as LuScalar>::sub_dot(a, y, idx, vals) };
        // SAFETY: the factors' indices are below n (checked when they were built).
        unsafe {
            lu.l_rows.substitute_with(&mut generic, dot);
            lu.u_rows.substitute_with(&mut generic, dot);
        }
        for (k, &c) in lu.col_order().iter().enumerate() {
            assert!((generic[k] - solved[c]).norm() < 1e-12, "unknown {c}: {} vs {}", generic[k], solved[c]);
        }
    }
}
