//! The power-flow case as typed data: buses, loads, shunts, generators, branches and transformers.
//!
//! This is what the RAW reader produces and what the power flow and the dynamic simulation read.
//! Values keep PSS/E's units (MW, Mvar, kV, pu on the system base unless a field says otherwise);
//! conversion to per-unit admittances happens once, in [`ybus`].

pub mod ybus;

use std::collections::HashMap;

/// PSS/E bus type code (`IDE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum BusType {
    /// IDE = 1: load bus (P and Q specified).
    Load,
    /// IDE = 2: generator bus (P and |V| specified while its generators stay within limits).
    Generator,
    /// IDE = 3: swing bus (|V| and angle specified).
    Swing,
    /// IDE = 4: isolated (out of service).
    Isolated,
}

impl BusType {
    pub fn from_ide(ide: i64) -> Option<Self> {
        match ide {
            1 => Some(Self::Load),
            2 => Some(Self::Generator),
            3 => Some(Self::Swing),
            4 => Some(Self::Isolated),
            _ => None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Bus {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub number: u32,
    pub name: String,
    pub base_kv: f64,
    pub kind: BusType,
    pub area: u32,
    pub zone: u32,
    pub owner: u32,
    /// Voltage magnitude stored in the RAW (the solved value in a saved case), pu.
    pub vm: f64,
    /// Voltage angle stored in the RAW, degrees.
    pub va_deg: f64,
    /// True for the star point of a three-winding transformer (not a RAW bus).
    pub is_star_point: bool,
}

/// A load with PSS/E's three components. At voltage V (pu) it draws
/// `S = (PL + jQL) + V (IP + jIQ) + V² (YP + jYQ)` MVA; YQ > 0 is inductive (draws Mvar).
#[derive(Debug, Clone)]
pub struct Load {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub bus: u32,
    pub id: String,
    pub in_service: bool,
    pub area: u32,
    pub zone: u32,
    pub pl_mw: f64,
    pub ql_mvar: f64,
    pub ip_mw: f64,
    pub iq_mvar: f64,
    pub yp_mw: f64,
    pub yq_mvar: f64,
    pub owner: u32,
    pub scale: bool,
}

#[derive(Debug, Clone)]
pub struct FixedShunt {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub bus: u32,
    pub id: String,
    pub in_service: bool,
    /// Conductance in MW at 1 pu voltage.
    pub gl_mw: f64,
    /// Susceptance in Mvar at 1 pu voltage (positive = capacitive, injects Mvar).
    pub bl_mvar: f64,
}

#[derive(Debug, Clone)]
pub struct Generator {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub bus: u32,
    pub id: String,
    pub pg_mw: f64,
    pub qg_mvar: f64,
    pub qmax_mvar: f64,
    pub qmin_mvar: f64,
    /// Voltage set point of the regulated bus, pu.
    pub vs_pu: f64,
    /// Regulated bus (IREG); 0 means the generator's own bus.
    pub ireg: u32,
    /// Machine MVA base.
    pub mbase_mva: f64,
    /// Source impedance ZSORCE on the machine base, pu (the dynamic machine's X''d or X'd).
    pub zr_pu: f64,
    pub zx_pu: f64,
    /// Step-up transformer impedance on the machine base (RT + jXT) and its tap GTAP.
    pub rt_pu: f64,
    pub xt_pu: f64,
    pub gtap: f64,
    pub in_service: bool,
    /// Percent of the regulated bus's total Mvar this machine supplies (RMPCT).
    pub rmpct: f64,
    pub pmax_mw: f64,
    pub pmin_mw: f64,
    /// Wind machine control mode (WMOD): 0 = conventional machine.
    pub wmod: i64,
    pub wpf: f64,
}

impl Generator {
    /// The regulated bus, with IREG = 0 resolved to the generator's own bus.
    pub fn regulated_bus(&self) -> u32 {
        if self.ireg == 0 {
            self.bus
        } else {
            self.ireg
        }
    }
}

/// A non-transformer branch (a line), as the pi model PSS/E uses.
#[derive(Debug, Clone)]
pub struct Line {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub from_bus: u32,
    pub to_bus: u32,
    pub circuit: String,
    /// Branch name (RAW revisions 34 and 35; empty before).
    pub name: String,
    pub r_pu: f64,
    pub x_pu: f64,
    /// Total line charging susceptance, pu.
    pub b_pu: f64,
    pub rate_a_mva: f64,
    /// Line shunts at each end (G + jB), pu.
    pub gi_pu: f64,
    pub bi_pu: f64,
    pub gj_pu: f64,
    pub bj_pu: f64,
    pub in_service: bool,
}

/// One winding of a transformer, already reduced to system-base per-unit quantities.
#[derive(Debug, Clone)]
pub struct Winding {
    pub bus: u32,
    /// Off-nominal ratio of this winding, pu of the bus base voltage (CW already applied).
    pub ratio: f64,
    /// Phase shift of this winding, degrees (positive: this winding's voltage leads).
    pub angle_deg: f64,
    /// Tap control code COD and controlled bus CONT, kept for later use (taps are held in the power flow).
    pub control_mode: i64,
    pub controlled_bus: i64,
    pub rate_a_mva: f64,
}

/// A two-winding transformer in system-base per unit: bus `w1.bus` -- ratio w1 -- Z -- ratio w2 -- bus `w2.bus`,
/// with the magnetising admittance at winding 1's bus.
#[derive(Debug, Clone)]
pub struct Transformer {
    /// First line of the transformer record in the source file.
    pub line: usize,
    pub w1: Winding,
    pub w2: Winding,
    pub circuit: String,
    pub name: String,
    /// Series impedance on the system base, pu.
    pub r_pu: f64,
    pub x_pu: f64,
    /// Magnetising admittance on the system base at winding 1's bus, pu.
    pub g_mag_pu: f64,
    pub b_mag_pu: f64,
    pub in_service: bool,
    /// For windings of a three-winding transformer: the RAW line of the transformer record.
    pub three_winding_of: Option<usize>,
}

/// A switched shunt. The power flow holds it at its initial susceptance BINIT.
#[derive(Debug, Clone)]
pub struct SwitchedShunt {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub bus: u32,
    /// Shunt identifier (RAW revision 35; "1" before).
    pub id: String,
    pub mode: i64,
    pub in_service: bool,
    pub v_high_pu: f64,
    pub v_low_pu: f64,
    pub remote_bus: u32,
    pub rmpct: f64,
    /// Initial (and, in the power flow, held) susceptance in Mvar at 1 pu.
    pub binit_mvar: f64,
    /// Blocks (steps, Mvar per step).
    pub blocks: Vec<(i64, f64)>,
}

#[derive(Debug, Clone, Default)]
pub struct Area {
    pub number: u32,
    pub name: String,
    pub swing_bus: u32,
    pub p_desired_mw: f64,
    pub p_tolerance_mw: f64,
}

/// One converter of a two-terminal (LCC) DC line (rectifier or inverter record), PSS/E units.
#[derive(Debug, Clone, Default)]
pub struct DcConverter {
    /// AC bus (IPR / IPI).
    pub bus: u32,
    /// Bridges in series (NBR).
    pub bridges: f64,
    /// Firing (rectifier) or extinction (inverter) angle limits, degrees (ANMX, ANMN).
    pub angle_max_deg: f64,
    pub angle_min_deg: f64,
    /// Commutating resistance and reactance per bridge, ohms (RC, XC).
    pub rc_ohm: f64,
    pub xc_ohm: f64,
    /// Primary base AC voltage, kV (EBAS).
    pub ebas_kv: f64,
    /// Transformer ratio and tap (TR, TAP), with the tap range and step (TMX, TMN, STP).
    pub tr: f64,
    pub tap: f64,
    pub tap_max: f64,
    pub tap_min: f64,
    pub tap_step: f64,
}

/// A two-terminal (LCC) DC line (PSS/E's two-terminal DC line record, three lines).
#[derive(Debug, Clone, Default)]
pub struct TwoTerminalDc {
    /// Line of the record in the source file (for messages).
    pub line: usize,
    pub name: String,
    /// Control mode: 0 blocked, 1 power, 2 current (MDC).
    pub mdc: u8,
    /// DC line resistance, ohms (RDC).
    pub rdc_ohm: f64,
    /// Demand: MW (MDC = 1; negative = at the inverter) or amps (MDC = 2) (SETVL).
    pub setvl: f64,
    /// Scheduled compounded DC voltage, kV (VSCHD), and the mode-switch voltage (VCMOD).
    pub vschd_kv: f64,
    pub vcmod_kv: f64,
    /// Compounding resistance, ohms (RCOMP): the voltage held is Vdi + RCOMP·Id.
    pub rcomp_ohm: f64,
    pub delti: f64,
    /// Metered end, 'R' or 'I' (METER).
    pub meter: char,
    pub dcvmin_kv: f64,
    pub rectifier: DcConverter,
    pub inverter: DcConverter,
}

/// One converter of a VSC DC line.
#[derive(Debug, Clone, Default)]
pub struct VscConverter {
    pub bus: u32,
    /// 0 out of service, 1 DC voltage control, 2 MW control (TYPE).
    pub kind: u8,
    /// 1 AC voltage control, 2 fixed AC power factor (MODE).
    pub mode: u8,
    /// DC voltage set point, kV (TYPE 1), or MW demand (TYPE 2; > 0 fed into the AC bus) (DCSET).
    pub dcset: f64,
    /// AC voltage set point, pu (MODE 1), or power factor (MODE 2) (ACSET).
    pub acset: f64,
    /// Losses: ALOSS kW, BLOSS kW/A, MINLOSS kW.
    pub aloss_kw: f64,
    pub bloss_kw_per_a: f64,
    pub minloss_kw: f64,
    pub smax_mva: f64,
    pub imax_a: f64,
    pub pwf: f64,
    pub maxq_mvar: f64,
    pub minq_mvar: f64,
    pub remote_bus: u32,
    pub rmpct: f64,
}

/// A VSC DC line (PSS/E's VSC DC line record, three lines).
#[derive(Debug, Clone, Default)]
pub struct VscDc {
    pub line: usize,
    pub name: String,
    /// 0 out of service, 1 in service (MDC).
    pub mdc: u8,
    /// DC line resistance, ohms (RDC).
    pub rdc_ohm: f64,
    pub converters: [VscConverter; 2],
}

/// A parsed power-flow case.
#[derive(Debug, Clone, Default)]
pub struct Network {
    /// File the case was read from (for messages).
    pub source: String,
    pub title: [String; 2],
    pub sbase_mva: f64,
    pub frequency_hz: f64,
    pub version: u32,
    pub buses: Vec<Bus>,
    pub loads: Vec<Load>,
    pub fixed_shunts: Vec<FixedShunt>,
    pub generators: Vec<Generator>,
    pub lines: Vec<Line>,
    pub transformers: Vec<Transformer>,
    /// Number of three-winding transformer records (each expands to three windings and a star bus).
    pub three_winding_count: usize,
    pub switched_shunts: Vec<SwitchedShunt>,
    pub areas: Vec<Area>,
    pub zones: Vec<(u32, String)>,
    pub owners: Vec<(u32, String)>,
    /// Two-terminal (LCC) DC lines, all records (MDC = 0 ones are blocked).
    pub two_terminal_dc: Vec<TwoTerminalDc>,
    /// VSC DC lines, all records (MDC = 0 ones are out of service).
    pub vsc_dc: Vec<VscDc>,
    /// Record counts of sections that are read but not modelled (name, total, in service).
    pub unsupported_counts: Vec<(&'static str, usize, usize)>,
    /// Zero-impedance line threshold THRSHZ (pu): lines with |Z| at or below it are jumpers.
    pub zero_impedance_threshold_pu: f64,
    /// What the reader changed or left out, in words (also logged as warnings).
    pub warnings: Vec<String>,
    /// Zero-impedance lines (|Z| <= `zero_impedance_threshold_pu`), kept apart from `lines`.
    pub jumpers: Vec<Line>,
    /// Buses joined to another by in-service jumpers: (bus, representative). `bus_index` of such a
    /// bus is its representative's position; its own entry in `buses` takes no part.
    pub merged_buses: Vec<(u32, u32)>,
    bus_index: HashMap<u32, usize>,
}

impl Network {
    /// Rebuilds the bus-number lookup; call after changing `buses`.
    pub fn index_buses(&mut self) {
        self.bus_index = self.buses.iter().enumerate().map(|(k, b)| (b.number, k)).collect();
        for &(bus, rep) in &self.merged_buses {
            if let Some(&k) = self.bus_index.get(&rep) {
                self.bus_index.insert(bus, k);
            }
        }
    }

    /// True for a bus merged into another one by zero-impedance lines (see `merged_buses`).
    pub fn is_merged(&self, idx: usize) -> bool {
        self.bus_index.get(&self.buses[idx].number) != Some(&idx)
    }

    /// Position of a bus in `buses`.
    pub fn bus_index(&self, number: u32) -> Option<usize> {
        self.bus_index.get(&number).copied()
    }

    /// Position of generator (bus, id) in `generators`; ids compare without quotes or blanks.
    pub fn generator_index(&self, bus: u32, id: &str) -> Option<usize> {
        let id = normalize_id(id);
        self.generators.iter().position(|g| g.bus == bus && g.id == id)
    }

    /// Bytes this case holds on the heap (an estimate: capacities of its vectors and strings).
    pub fn heap_bytes(&self) -> usize {
        use crate::heap::{map_bytes, vec_bytes, vec_bytes_with};
        self.source.capacity()
            + self.title.iter().map(String::capacity).sum::<usize>()
            + vec_bytes_with(&self.buses, |b| b.name.capacity())
            + vec_bytes_with(&self.loads, |l| l.id.capacity())
            + vec_bytes_with(&self.fixed_shunts, |f| f.id.capacity())
            + vec_bytes_with(&self.generators, |g| g.id.capacity())
            + vec_bytes_with(&self.lines, |l| l.circuit.capacity() + l.name.capacity())
            + vec_bytes_with(&self.transformers, |t| t.circuit.capacity() + t.name.capacity())
            + vec_bytes_with(&self.switched_shunts, |s| vec_bytes(&s.blocks) + s.id.capacity())
            + vec_bytes_with(&self.areas, |a| a.name.capacity())
            + vec_bytes_with(&self.zones, |z| z.1.capacity())
            + vec_bytes_with(&self.owners, |o| o.1.capacity())
            + vec_bytes(&self.unsupported_counts)
            + vec_bytes_with(&self.two_terminal_dc, |d| d.name.capacity())
            + vec_bytes_with(&self.vsc_dc, |d| d.name.capacity())
            + vec_bytes_with(&self.jumpers, |l| l.circuit.capacity() + l.name.capacity())
            + vec_bytes(&self.merged_buses)
            + vec_bytes_with(&self.warnings, String::capacity)
            + map_bytes(&self.bus_index)
    }

    /// Buses that belong to the RAW file (not three-winding star points).
    pub fn raw_buses(&self) -> impl Iterator<Item = &Bus> {
        self.buses.iter().filter(|b| !b.is_star_point)
    }
}

/// Circuit and machine identifiers compare without quotes and surrounding blanks, upper case.
pub fn normalize_id(id: &str) -> String {
    id.trim().trim_matches(|c| c == '\'' || c == '"').trim().to_ascii_uppercase()
}
