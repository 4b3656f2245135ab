//! Power-flow benchmarks: the Texas 2000-bus case from a flat start (the headline figure),
//! warm start, and the RAW parse; the IEEE 9-bus case for scale.
//!
//! `cargo bench -p gridsim --bench powerflow`. ACTIVSg2000 is read from `GRIDSIM_ACTIVSG2000_DIR`
//! (default `../shared/cases/ACTIVSg2000`); without it those benches are skipped with a message.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use gridsim::io::raw::read_raw;
use gridsim::powerflow::{PowerFlow, PowerFlowOptions};

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn activsg2000_raw() -> Option<PathBuf> {
    let dir =
        std::env::var_os("GRIDSIM_ACTIVSG2000_DIR").map(PathBuf::from).unwrap_or_else(|| repo_root().join("../shared/cases/ACTIVSg2000"));
    let raw = dir.join("ACTIVSg2000.RAW");
    if raw.exists() {
        Some(raw)
    } else {
        eprintln!("SKIPPED: {} not found (set GRIDSIM_ACTIVSG2000_DIR)", raw.display());
        None
    }
}

fn bench_powerflow(c: &mut Criterion) {
    let flat = PowerFlowOptions { flat_start: true, ..Default::default() };
    let warm = PowerFlowOptions::default();

    let ieee9 = read_raw(&repo_root().join("cases/ieee9/ieee9.raw")).unwrap();
    c.bench_function("pf/ieee9/flat_start", |b| b.iter(|| PowerFlow::new(black_box(&ieee9)).solve(&flat).unwrap()));

    let Some(raw) = activsg2000_raw() else { return };
    c.bench_function("pf/activsg2000/read_raw", |b| b.iter(|| read_raw(black_box(&raw)).unwrap()));
    let net = read_raw(&raw).unwrap();
    let s = PowerFlow::new(&net).solve(&flat).unwrap();
    eprintln!("activsg2000 flat start: converged {} in {} iterations", s.converged, s.iterations);
    let mut group = c.benchmark_group("pf/activsg2000");
    group.sample_size(30);
    // Set-up (admittance matrix, control groups, Jacobian pattern) plus the full solve.
    group.bench_function("flat_start", |b| b.iter(|| PowerFlow::new(black_box(&net)).solve(&flat).unwrap()));
    group.bench_function("warm_start", |b| b.iter(|| PowerFlow::new(black_box(&net)).solve(&warm).unwrap()));
    group.bench_function("setup_only", |b| b.iter(|| PowerFlow::new(black_box(&net))));
    group.finish();
}

criterion_group!(benches, bench_powerflow);
criterion_main!(benches);
