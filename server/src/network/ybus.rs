//! The bus admittance matrix and the topology queries built on the same branch list.
//!
//! Buses are numbered by their position in [`Network::buses`]. Isolated buses (IDE = 4), buses
//! merged into another by zero-impedance lines and out-of-service equipment take no part.

use faer::c64;

use super::{BusType, Network};

/// One in-service two-port (a line or a transformer winding) as its 2×2 admittance block:
/// `[I_from; I_to] = [[yff, yft], [ytf, ytt]] [V_from; V_to]`, system-base per unit.
#[derive(Debug, Clone, Copy)]
pub struct BranchAdmittance {
    pub from: usize,
    pub to: usize,
    pub yff: c64,
    pub yft: c64,
    pub ytf: c64,
    pub ytt: c64,
}

/// The admittance matrix in compressed sparse row form, with the diagonal always present.
#[derive(Debug, Clone)]
pub struct Ybus {
    pub n: usize,
    pub row_ptr: Vec<usize>,
    pub col_idx: Vec<usize>,
    pub values: Vec<c64>,
    /// Position of the diagonal entry of each row in `col_idx`/`values`.
    pub diag: Vec<usize>,
}

impl Ybus {
    /// Row `i` as (column, value) pairs.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, c64)> + '_ {
        (self.row_ptr[i]..self.row_ptr[i + 1]).map(move |p| (self.col_idx[p], self.values[p]))
    }

    /// `I = Y V`.
    pub fn mul_into(&self, v: &[c64], out: &mut [c64]) {
        for i in 0..self.n {
            let mut acc = c64::new(0.0, 0.0);
            for p in self.row_ptr[i]..self.row_ptr[i + 1] {
                acc += self.values[p] * v[self.col_idx[p]];
            }
            out[i] = acc;
        }
    }
}

/// True if the bus takes part in the network solution.
pub fn bus_active(net: &Network, idx: usize) -> bool {
    net.buses[idx].kind != BusType::Isolated && (net.merged_buses.is_empty() || !net.is_merged(idx))
}

/// The in-service lines and transformer windings between active buses as admittance blocks.
pub fn branch_admittances(net: &Network) -> Vec<BranchAdmittance> {
    let mut out = Vec::with_capacity(net.lines.len() + net.transformers.len());
    let idx = |bus: u32| net.bus_index(bus).expect("buses were checked by the reader");
    for l in net.lines.iter().filter(|l| l.in_service) {
        let (f, t) = (idx(l.from_bus), idx(l.to_bus));
        if !bus_active(net, f) || !bus_active(net, t) {
            continue;
        }
        let y = c64::new(1.0, 0.0) / c64::new(l.r_pu, l.x_pu);
        let half_b = c64::new(0.0, l.b_pu / 2.0);
        out.push(BranchAdmittance {
            from: f,
            to: t,
            yff: y + half_b + c64::new(l.gi_pu, l.bi_pu),
            yft: -y,
            ytf: -y,
            ytt: y + half_b + c64::new(l.gj_pu, l.bj_pu),
        });
    }
    for tr in net.transformers.iter().filter(|t| t.in_service) {
        let (f, t) = (idx(tr.w1.bus), idx(tr.w2.bus));
        if !bus_active(net, f) || !bus_active(net, t) {
            continue;
        }
        // bus f -- (a:1) -- y -- (1:b) -- bus t, with complex ratios a, b (phase shift on each side).
        let y = c64::new(1.0, 0.0) / c64::new(tr.r_pu, tr.x_pu);
        let a = c64::from_polar(tr.w1.ratio, tr.w1.angle_deg.to_radians());
        let b = c64::from_polar(tr.w2.ratio, tr.w2.angle_deg.to_radians());
        out.push(BranchAdmittance {
            from: f,
            to: t,
            yff: y / (a.norm_sqr()) + c64::new(tr.g_mag_pu, tr.b_mag_pu),
            yft: -y / (a.conj() * b),
            ytf: -y / (b.conj() * a),
            ytt: y / b.norm_sqr(),
        });
    }
    out
}

/// Shunt admittance at each bus from fixed shunts and switched shunts (held at BINIT), pu.
pub fn bus_shunts(net: &Network) -> Vec<c64> {
    let mut y = vec![c64::new(0.0, 0.0); net.buses.len()];
    let s = net.sbase_mva;
    for sh in net.fixed_shunts.iter().filter(|s| s.in_service) {
        let k = net.bus_index(sh.bus).unwrap();
        y[k] += c64::new(sh.gl_mw / s, sh.bl_mvar / s);
    }
    for sh in net.switched_shunts.iter().filter(|s| s.in_service) {
        let k = net.bus_index(sh.bus).unwrap();
        y[k] += c64::new(0.0, sh.binit_mvar / s);
    }
    y
}

/// Assembles the admittance matrix of the branches plus `shunts` (one entry per bus).
pub fn build_ybus(n: usize, branches: &[BranchAdmittance], shunts: &[c64]) -> Ybus {
    let mut entries: Vec<(usize, usize, c64)> = Vec::with_capacity(n + 4 * branches.len());
    for i in 0..n {
        entries.push((i, i, shunts[i]));
    }
    for b in branches {
        entries.push((b.from, b.from, b.yff));
        entries.push((b.from, b.to, b.yft));
        entries.push((b.to, b.from, b.ytf));
        entries.push((b.to, b.to, b.ytt));
    }
    entries.sort_unstable_by_key(|&(r, c, _)| (r, c));
    let mut row_ptr = vec![0usize; n + 1];
    let mut col_idx = Vec::with_capacity(entries.len());
    let mut values: Vec<c64> = Vec::with_capacity(entries.len());
    let mut diag = vec![0usize; n];
    let mut last: Option<(usize, usize)> = None;
    for (r, c, v) in entries {
        if last == Some((r, c)) {
            *values.last_mut().unwrap() += v;
            continue;
        }
        last = Some((r, c));
        if r == c {
            diag[r] = col_idx.len();
        }
        col_idx.push(c);
        values.push(v);
        row_ptr[r + 1] = col_idx.len();
    }
    for i in 0..n {
        row_ptr[i + 1] = row_ptr[i + 1].max(row_ptr[i]);
    }
    Ybus { n, row_ptr, col_idx, values, diag }
}

/// The network admittance matrix: branches plus fixed and switched shunts.
pub fn network_ybus(net: &Network) -> Ybus {
    build_ybus(net.buses.len(), &branch_admittances(net), &bus_shunts(net))
}

/// Islands of active buses connected by in-service branches, each a list of bus positions
/// (smallest position first).
pub fn islands(net: &Network) -> Vec<Vec<usize>> {
    let n = net.buses.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for b in branch_admittances(net) {
        let (ra, rb) = (find(&mut parent, b.from), find(&mut parent, b.to));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in (0..n).filter(|&i| bus_active(net, i)) {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    groups.into_values().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_nominal_transformer_block_is_consistent() {
        // With no phase shift, the block must be symmetric and reduce to y at unit ratios.
        let mut net = Network { sbase_mva: 100.0, ..Network::default() };
        for n in [1, 2] {
            net.buses.push(crate::network::Bus {
                line: n as usize,
                number: n,
                name: String::new(),
                base_kv: 100.0,
                kind: BusType::Load,
                area: 1,
                zone: 1,
                owner: 1,
                vm: 1.0,
                va_deg: 0.0,
                is_star_point: false,
            });
        }
        net.index_buses();
        let w = |bus, ratio, angle| crate::network::Winding {
            bus,
            ratio,
            angle_deg: angle,
            control_mode: 0,
            controlled_bus: 0,
            rate_a_mva: 0.0,
        };
        net.transformers.push(crate::network::Transformer {
            line: 1,
            w1: w(1, 1.05, 0.0),
            w2: w(2, 1.0, 0.0),
            circuit: "1".into(),
            name: String::new(),
            r_pu: 0.0,
            x_pu: 0.1,
            g_mag_pu: 0.0,
            b_mag_pu: 0.0,
            in_service: true,
            three_winding_of: None,
        });
        let b = branch_admittances(&net)[0];
        let y = c64::new(0.0, -10.0);
        assert!((b.yff - y / (1.05 * 1.05)).norm() < 1e-12);
        assert!((b.yft - b.ytf).norm() < 1e-12);
        assert!((b.ytt - y).norm() < 1e-12);
        // A 30° shift makes the block non-symmetric with |yft| = |ytf|.
        net.transformers[0].w1.angle_deg = 30.0;
        let b = branch_admittances(&net)[0];
        assert!((b.yft - b.ytf).norm() > 1.0);
        assert!((b.yft.norm() - b.ytf.norm()).abs() < 1e-12);
    }
}
