//! Output channels: what `gridsim simulate --channel SPEC` records, with fixed units.
//!
//! | spec | value |
//! | --- | --- |
//! | `vm:BUS`, `vm:*` | voltage magnitude, pu (`*`: every RAW bus) |
//! | `va:BUS` | voltage angle, deg |
//! | `angle:BUS:ID` | rotor angle, deg |
//! | `speed:BUS:ID` | speed deviation, pu |
//! | `omega:BUS:ID` | rotor speed, pu of synchronous speed (1 + speed deviation) |
//! | `pelec:BUS:ID`, `qelec:BUS:ID`, `pmech:BUS:ID` | MW, Mvar, MW (a converter unit, REGCA1: its terminal P and Q; PMECH 0) |
//! | `efd:BUS:ID` | field voltage, pu |
//! | `flow_p:FROM:TO:CKT`, `flow_q:FROM:TO:CKT` | MW / Mvar entering the branch at FROM |

use faer::c64;

use super::{SimError, Simulation, UnitId};
use crate::network::ybus::BranchAdmittance;
use crate::network::{normalize_id, Network};

#[derive(Debug, Clone)]
enum Quantity {
    Vm(usize),
    Va(usize),
    Angle(UnitId),
    Speed(UnitId),
    Omega(UnitId),
    Pelec(UnitId),
    Qelec(UnitId),
    Pmech(UnitId),
    Efd(UnitId),
    /// Branch flow at the FROM end: the element's admittance block, and whether it is a line
    /// (index into lines) or a transformer winding (index into transformers).
    Flow {
        reactive: bool,
        branch: BranchRef,
        from_is_first: bool,
        block: BranchAdmittance,
    },
}

#[derive(Debug, Clone, Copy)]
enum BranchRef {
    Line(usize),
    Transformer(usize),
}

/// A parsed channel: its CSV header and what it reads.
#[derive(Debug, Clone)]
pub struct Channel {
    pub header: String,
    quantity: Quantity,
}

/// Parses channel specs against a simulation (unknown buses, machines or branches are errors).
pub fn parse_channels(specs: &[String], sim: &Simulation) -> Result<Vec<Channel>, SimError> {
    let net = sim.network();
    let mut out = Vec::new();
    for spec in specs {
        let parts: Vec<&str> = spec.split(':').map(str::trim).collect();
        let bad = |msg: String| SimError::InvalidArgument(format!("channel '{spec}': {msg}"));
        let bus_of = |s: &str| -> Result<(u32, usize), SimError> {
            let b: u32 = s.parse().map_err(|_| bad(format!("'{s}' is not a bus number")))?;
            let i = net.bus_index(b).ok_or_else(|| bad(format!("bus {b} is not in the case")))?;
            Ok((b, i))
        };
        let machine = |bus: &str, id: &str| -> Result<UnitId, SimError> {
            let (b, _) = bus_of(bus)?;
            let id = normalize_id(id);
            sim.unit_id(b, &id).map_err(|_| bad(format!("no in-service generator {id} at bus {b}")))
        };
        match parts.as_slice() {
            ["vm", "*"] => {
                for b in net.raw_buses() {
                    out.push(Channel { header: format!("vm:{}", b.number), quantity: Quantity::Vm(net.bus_index(b.number).unwrap()) });
                }
            }
            ["vm", b] => out.push(Channel { header: spec.clone(), quantity: Quantity::Vm(bus_of(b)?.1) }),
            ["va", b] => out.push(Channel { header: spec.clone(), quantity: Quantity::Va(bus_of(b)?.1) }),
            [kind @ ("angle" | "speed" | "omega" | "pelec" | "qelec" | "pmech" | "efd"), b, id] => {
                let unit = machine(b, id)?;
                let q = match *kind {
                    "angle" => Quantity::Angle(unit),
                    "speed" => Quantity::Speed(unit),
                    "omega" => Quantity::Omega(unit),
                    "pelec" => Quantity::Pelec(unit),
                    "qelec" => Quantity::Qelec(unit),
                    "pmech" => Quantity::Pmech(unit),
                    _ => Quantity::Efd(unit),
                };
                out.push(Channel { header: spec.clone(), quantity: q });
            }
            [kind @ ("flow_p" | "flow_q"), f, t, ckt] => {
                let (fb, _) = bus_of(f)?;
                let (tb, _) = bus_of(t)?;
                let ckt = normalize_id(ckt);
                let (branch, from_is_first) = find_branch(net, fb, tb, &ckt).ok_or_else(|| bad(format!("no branch {fb}-{tb} circuit {ckt}")))?;
                let block = branch_block(net, branch).ok_or_else(|| bad(format!("branch {fb}-{tb} circuit {ckt} is out of service")))?;
                out.push(Channel { header: spec.clone(), quantity: Quantity::Flow { reactive: *kind == "flow_q", branch, from_is_first, block } });
            }
            _ => return Err(bad("unknown channel (expected vm:BUS, va:BUS, vm:*, angle|speed|omega|pelec|qelec|pmech|efd:BUS:ID, flow_p|flow_q:FROM:TO:CKT)".into())),
        }
    }
    Ok(out)
}

fn find_branch(net: &Network, f: u32, t: u32, ckt: &str) -> Option<(BranchRef, bool)> {
    for (k, l) in net.lines.iter().enumerate() {
        if l.circuit == ckt && ((l.from_bus, l.to_bus) == (f, t) || (l.from_bus, l.to_bus) == (t, f)) {
            return Some((BranchRef::Line(k), l.from_bus == f));
        }
    }
    for (k, tr) in net.transformers.iter().enumerate() {
        if tr.circuit == ckt && tr.three_winding_of.is_none() && ((tr.w1.bus, tr.w2.bus) == (f, t) || (tr.w1.bus, tr.w2.bus) == (t, f)) {
            return Some((BranchRef::Transformer(k), tr.w1.bus == f));
        }
    }
    None
}

fn branch_block(net: &Network, r: BranchRef) -> Option<BranchAdmittance> {
    let one = |n: &mut Network| crate::network::ybus::branch_admittances(n).into_iter().next();
    // Build the block of one element through the shared admittance code (no second formula).
    let mut single = Network::default();
    single.sbase_mva = net.sbase_mva;
    match r {
        BranchRef::Line(k) => {
            let l = &net.lines[k];
            if !l.in_service {
                return None;
            }
            single.buses = vec![net.buses[net.bus_index(l.from_bus)?].clone(), net.buses[net.bus_index(l.to_bus)?].clone()];
            single.lines = vec![l.clone()];
        }
        BranchRef::Transformer(k) => {
            let t = &net.transformers[k];
            if !t.in_service {
                return None;
            }
            single.buses = vec![net.buses[net.bus_index(t.w1.bus)?].clone(), net.buses[net.bus_index(t.w2.bus)?].clone()];
            single.transformers = vec![t.clone()];
        }
    }
    single.index_buses();
    one(&mut single)
}

/// Reads every channel's value into `out` (one per channel; `out` keeps its capacity).
pub fn sample(channels: &[Channel], sim: &Simulation, out: &mut Vec<f64>) -> Result<(), SimError> {
    out.clear();
    let v = sim.bus_voltages();
    let net = sim.network();
    for ch in channels {
        let value = match &ch.quantity {
            Quantity::Vm(i) => v[*i].norm(),
            Quantity::Va(i) => v[*i].arg().to_degrees(),
            Quantity::Angle(u) => sim.signals(*u).angle_rad.to_degrees(),
            Quantity::Speed(u) => sim.signals(*u).speed_dev,
            Quantity::Omega(u) => 1.0 + sim.signals(*u).speed_dev,
            Quantity::Pelec(u) => sim.signals(*u).p_mw,
            Quantity::Qelec(u) => sim.signals(*u).q_mvar,
            Quantity::Pmech(u) => sim.signals(*u).pmech_mw,
            Quantity::Efd(u) => sim.signals(*u).efd,
            Quantity::Flow { reactive, branch, from_is_first, block: blk } => {
                let (f, t, on) = match branch {
                    BranchRef::Line(k) => (net.lines[*k].from_bus, net.lines[*k].to_bus, net.lines[*k].in_service),
                    BranchRef::Transformer(k) => {
                        (net.transformers[*k].w1.bus, net.transformers[*k].w2.bus, net.transformers[*k].in_service)
                    }
                };
                if !on {
                    0.0
                } else {
                    let (vf, vt) = (v[net.bus_index(f).unwrap()], v[net.bus_index(t).unwrap()]);
                    let s: c64 =
                        if *from_is_first { vf * (blk.yff * vf + blk.yft * vt).conj() } else { vt * (blk.ytf * vf + blk.ytt * vt).conj() };
                    (if *reactive { s.im } else { s.re }) * net.sbase_mva
                }
            }
        };
        out.push(value);
    }
    Ok(())
}
