//! PSS/E RAW power-flow data reader (revisions 30 to 35).
//!
//! The record layouts of each revision are listed in the README ("Case files"): revision 30 keeps
//! the bus shunt (GL, BL) on the bus record and has no fixed shunt section; 30 and 31 put the
//! switched shunts in other places and without ADJM/STAT; 34 and 35 add the system-wide data, the
//! system switching devices, branch and winding names and twelve ratings, and (35) the node
//! fields NREG/NOD and the per-block status of switched shunts.
//!
//! The file is read section by section in PSS/E's fixed order. Every record is tokenised with the
//! same rules: fields are separated by commas and/or blanks, strings are quoted with `'` (or `"`)
//! and may contain commas and slashes, an unquoted `/` starts a comment, and an empty field between
//! two commas takes the field's default. A section ends with a record whose first field is `0`;
//! `Q` ends the data.
//!
//! Every problem is a [`RawError`] that names the file, the line, the record type and the field.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use crate::network::{
    normalize_id, Area, Bus, BusType, DcConverter, FixedShunt, Generator, Line, Load, Network, SwitchedShunt, Transformer, TwoTerminalDc,
    VscConverter, VscDc, Winding,
};

/// Where in the file something went wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Location {
    pub file: String,
    pub line: usize,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.file, self.line)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum RawError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{at}: {record} record: field {field}: '{text}' is not a valid {expected}")]
    BadField { at: Location, record: &'static str, field: &'static str, text: String, expected: &'static str },
    #[error("{at}: {record} record: field {field} is missing (the record has {found} fields)")]
    MissingField { at: Location, record: &'static str, field: &'static str, found: usize },
    #[error("{at}: file ends inside the {section} section (no '0 /' end-of-section record and no 'Q')")]
    Truncated { at: Location, section: &'static str },
    #[error("{at}: RAW revision {version} is not supported (supported: 30 to 35)")]
    UnsupportedVersion { at: Location, version: i64 },
    #[error("{at}: bus record: field I: bus {bus} is defined twice (first at line {first_line})")]
    DuplicateBus { at: Location, bus: u32, first_line: usize },
    #[error("{at}: {record} record: field {field}: bus {bus} is not in the bus data")]
    UnknownBus { at: Location, record: &'static str, field: &'static str, bus: i64 },
    #[error("{at}: {record} record: {message}")]
    Invalid { at: Location, record: &'static str, message: String },
    #[error("{at}: {count} {section} record(s) in service: {section} is not supported yet")]
    Unsupported { at: Location, section: &'static str, count: usize },
    #[error("{file}:{line}: bus record: field IDE: island of {size} bus(es) containing bus {bus} has no swing bus (IDE = 3), nor has any other island: nothing to solve")]
    NoSwingBus { file: String, bus: u32, line: usize, size: usize },
}

/// Reads a RAW file.
pub fn read_raw(path: &Path) -> Result<Network, RawError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| RawError::Io { file: file.clone(), source })?;
    // Case files are often Latin-1 (names with accents); map each byte to its code point.
    let text = match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => e.into_bytes().iter().map(|&b| b as char).collect(),
    };
    parse_raw(&text, &file)
}

/// Parses RAW text; `file` names it in messages.
pub fn parse_raw(text: &str, file: &str) -> Result<Network, RawError> {
    let mut reader = RecordReader::new(text, file);
    let mut net = Network::default();
    net.source = file.to_string();

    // --- Case identification: IC, SBASE, REV, XFRRAT, NXFRAT, BASFRQ; then two title lines.
    let header = reader.next_raw_line().ok_or_else(|| reader.truncated("case identification"))?;
    let rec = Record::new(header.0, "case identification", tokenize(header.1), file);
    let ic = rec.int_or(0, "IC", 0)?;
    if ic != 0 {
        return Err(rec.invalid(format!("IC = {ic}: only a base case (IC = 0) can be read")));
    }
    net.sbase_mva = rec.f64_or(1, "SBASE", 100.0)?;
    // REV may be left out (older writers): then the revision named in the header comment
    // ("/ PSS/E-30.3", "/ PSS(R)E-31 RAW"), else 33.
    let version = match rec.text(2) {
        Some(_) => rec.int_or(2, "REV", 33)?,
        None => revision_from_comment(header.1).unwrap_or(33),
    };
    if !(30..=35).contains(&version) {
        return Err(RawError::UnsupportedVersion { at: rec.at(), version });
    }
    net.version = version as u32;
    net.frequency_hz = rec.f64_or(5, "BASFRQ", 60.0)?;
    if net.sbase_mva <= 0.0 {
        return Err(rec.invalid(format!("field SBASE: {} MVA must be positive", net.sbase_mva)));
    }
    net.zero_impedance_threshold_pu = DEFAULT_THRSHZ;
    for k in 0..2 {
        let title = reader.next_raw_line().ok_or_else(|| reader.truncated("case identification"))?;
        net.title[k] = title.1.trim().to_string();
    }
    let v = net.version;
    if v >= 34 {
        read_system_wide(&mut reader, &mut net)?;
    }

    read_buses(&mut reader, &mut net)?;
    net.index_buses();
    read_loads(&mut reader, &mut net)?;
    if v >= 31 {
        // Revision 30 has no fixed shunt section: the bus records carry GL and BL.
        read_fixed_shunts(&mut reader, &mut net)?;
    }
    read_generators(&mut reader, &mut net)?;
    read_lines(&mut reader, &mut net)?;
    if v >= 34 {
        read_switching_devices(&mut reader, &mut net)?;
    }
    let corrections = read_transformers(&mut reader, &mut net)?;
    read_areas(&mut reader, &mut net)?;
    read_two_terminal_dc(&mut reader, &mut net)?;
    read_vsc_dc(&mut reader, &mut net)?;
    if v == 30 {
        // Revision 30: switched shunts follow the VSC DC lines.
        read_switched_shunts(&mut reader, &mut net)?;
    }
    let tables = read_impedance_tables(&mut reader, net.version)?;
    apply_impedance_corrections(&mut net, &corrections, &tables)?;
    skip_unsupported(&mut reader, &mut net, "multi-terminal DC line", 0, |_| Ok(true))?;
    skip_unsupported(&mut reader, &mut net, "multi-section line", 1, |_| Ok(true))?;
    read_named_list(&mut reader, "zone", "ZONAME", &mut net.zones)?;
    skip_section(&mut reader, "inter-area transfer")?;
    read_named_list(&mut reader, "owner", "OWNAME", &mut net.owners)?;
    skip_unsupported(&mut reader, &mut net, "FACTS device", 1, |r| r.int_or(3, "MODE", 1).map(|m| m != 0))?;
    if v >= 31 {
        read_switched_shunts(&mut reader, &mut net)?;
    }
    if v >= 32 {
        skip_unsupported(&mut reader, &mut net, "GNE device", 0, |_| Ok(true))?;
    }
    if v >= 33 {
        skip_unsupported(&mut reader, &mut net, "induction machine", 1, |r| r.int_or(2, "STAT", 1).map(|s| s != 0))?;
    }
    if v >= 34 {
        skip_substations(&mut reader, &mut net);
    }

    merge_jumpers(&mut net);
    check_islands(&mut net)?;
    for w in &net.warnings {
        tracing::warn!("{w}");
    }
    Ok(net)
}

// ---------------------------------------------------------------------------------------------
// Tokenising

/// One field of a record: `None` is an empty field (two commas in a row), which takes the default.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Field<'a> {
    /// The field's text, borrowed from the line (quotes removed); None for an empty field.
    text: Option<&'a str>,
    quoted: bool,
}

/// Splits one line into fields, stopping at an unquoted `/`. The separators are ASCII, so the
/// line is scanned by bytes (a UTF-8 name in quotes is never split inside a character).
pub(crate) fn tokenize(line: &str) -> Vec<Field<'_>> {
    let bytes = line.as_bytes();
    let mut fields = Vec::with_capacity(24);
    // True at the start of a field (line start or after a comma): a comma there means an empty
    // field, so a leading comma (",230.0,..." with a blank first field) gives an empty field too.
    let mut after_comma = true;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b' ' | b'\t' | b'\r' => i += 1,
            b',' => {
                if after_comma {
                    fields.push(Field { text: None, quoted: false });
                }
                after_comma = true;
                i += 1;
            }
            b'/' => break,
            quote @ (b'\'' | b'"') => {
                let start = i + 1;
                let end = bytes[start..].iter().position(|&d| d == quote).map_or(bytes.len(), |k| start + k);
                fields.push(Field { text: Some(&line[start..end]), quoted: true });
                after_comma = false;
                i = end + 1;
            }
            _ => {
                let start = i;
                let end =
                    bytes[start..].iter().position(|d| matches!(d, b' ' | b'\t' | b'\r' | b',' | b'/')).map_or(bytes.len(), |k| start + k);
                fields.push(Field { text: Some(&line[start..end]), quoted: false });
                after_comma = false;
                i = end;
            }
        }
    }
    fields
}

/// Reads physical lines, skipping `@!` comment lines (used by later revisions).
struct RecordReader<'a> {
    lines: Vec<&'a str>,
    next: usize,
    file: &'a str,
    finished: bool,
}

impl<'a> RecordReader<'a> {
    fn new(text: &'a str, file: &'a str) -> Self {
        Self { lines: text.lines().collect(), next: 0, file, finished: false }
    }

    /// Next physical line with its 1-based number, or None at the end of the file.
    fn next_raw_line(&mut self) -> Option<(usize, &'a str)> {
        while self.next < self.lines.len() {
            let n = self.next;
            self.next += 1;
            let line = self.lines[n];
            if line.trim_start().starts_with("@!") {
                continue;
            }
            return Some((n + 1, line));
        }
        None
    }

    /// The next non-blank physical line, without consuming it.
    fn peek_nonblank(&mut self) -> Option<&'a str> {
        let save = self.next;
        let mut found = None;
        while let Some((_, line)) = self.next_raw_line() {
            if !line.trim().is_empty() {
                found = Some(line);
                break;
            }
        }
        self.next = save;
        found
    }

    fn truncated(&self, section: &'static str) -> RawError {
        RawError::Truncated { at: Location { file: self.file.to_string(), line: self.lines.len() }, section }
    }

    /// Next record of a section, or None at its end (`0 /` record or `Q`).
    /// After `Q`, every later section is empty.
    fn next_record(&mut self, section: &'static str) -> Result<Option<Record<'a>>, RawError> {
        if self.finished {
            return Ok(None);
        }
        loop {
            let (line_no, line) = self.next_raw_line().ok_or_else(|| self.truncated(section))?;
            let fields = tokenize(line);
            let Some(first) = fields.first() else {
                if line.trim().is_empty() {
                    continue; // blank lines between records are tolerated
                }
                // A line holding only a comment.
                continue;
            };
            if !first.quoted {
                match first.text.map(str::trim) {
                    Some("0") if fields.len() == 1 || section_end_marker(line) => return Ok(None),
                    Some("Q") | Some("q") => {
                        self.finished = true;
                        return Ok(None);
                    }
                    _ => {}
                }
            }
            return Ok(Some(Record::new(line_no, section, fields, self.file)));
        }
    }

    /// A continuation line of a multi-line record.
    fn continuation(&mut self, section: &'static str) -> Result<Record<'a>, RawError> {
        let (line_no, line) = self.next_raw_line().ok_or_else(|| self.truncated(section))?;
        Ok(Record::new(line_no, section, tokenize(line), self.file))
    }
}

/// `0 /` or `0 / END OF ...` with nothing else before the slash.
fn section_end_marker(line: &str) -> bool {
    let before = line.split('/').next().unwrap_or("");
    before.trim() == "0"
}

/// One record (one physical line) with typed, error-reporting field access.
pub(crate) struct Record<'a> {
    line: usize,
    kind: &'static str,
    fields: Vec<Field<'a>>,
    file: &'a str,
}

impl<'a> Record<'a> {
    fn new(line: usize, kind: &'static str, fields: Vec<Field<'a>>, file: &'a str) -> Self {
        Self { line, kind, fields, file }
    }

    fn at(&self) -> Location {
        Location { file: self.file.to_string(), line: self.line }
    }

    fn invalid(&self, message: String) -> RawError {
        RawError::Invalid { at: self.at(), record: self.kind, message }
    }

    fn text(&self, idx: usize) -> Option<&str> {
        self.fields.get(idx).and_then(|f| f.text).map(str::trim).filter(|t| !t.is_empty())
    }

    fn missing(&self, field: &'static str) -> RawError {
        RawError::MissingField { at: self.at(), record: self.kind, field, found: self.fields.len() }
    }

    fn bad(&self, field: &'static str, text: &str, expected: &'static str) -> RawError {
        RawError::BadField { at: self.at(), record: self.kind, field, text: text.to_string(), expected }
    }

    /// A real field that must be present.
    fn f64_req(&self, idx: usize, field: &'static str) -> Result<f64, RawError> {
        match self.text(idx) {
            Some(t) => parse_real(t).ok_or_else(|| self.bad(field, t, "number")),
            None => Err(self.missing(field)),
        }
    }

    /// A real field that takes `default` when absent or empty.
    fn f64_or(&self, idx: usize, field: &'static str, default: f64) -> Result<f64, RawError> {
        match self.text(idx) {
            Some(t) if !t.is_empty() => parse_real(t).ok_or_else(|| self.bad(field, t, "number")),
            _ => Ok(default),
        }
    }

    fn int_req(&self, idx: usize, field: &'static str) -> Result<i64, RawError> {
        match self.text(idx) {
            Some(t) if !t.is_empty() => parse_int(t).ok_or_else(|| self.bad(field, t, "integer")),
            _ => Err(self.missing(field)),
        }
    }

    fn int_or(&self, idx: usize, field: &'static str, default: i64) -> Result<i64, RawError> {
        match self.text(idx) {
            Some(t) if !t.is_empty() => parse_int(t).ok_or_else(|| self.bad(field, t, "integer")),
            _ => Ok(default),
        }
    }

    /// A non-negative integer field that takes `default` when absent or empty (area, zone and
    /// owner numbers): a negative or too large value is an error naming the field, never a
    /// wrapped number.
    fn u32_or(&self, idx: usize, field: &'static str, default: u32) -> Result<u32, RawError> {
        let v = self.int_or(idx, field, i64::from(default))?;
        u32::try_from(v).map_err(|_| self.bad(field, &v.to_string(), "non-negative integer (0..4294967295)"))
    }

    /// As [`Record::u32_or`] for a field that must be present.
    fn u32_req(&self, idx: usize, field: &'static str) -> Result<u32, RawError> {
        let v = self.int_req(idx, field)?;
        u32::try_from(v).map_err(|_| self.bad(field, &v.to_string(), "non-negative integer (0..4294967295)"))
    }

    fn string_or(&self, idx: usize, default: &str) -> String {
        self.fields.get(idx).and_then(|f| f.text).unwrap_or(default).to_string()
    }

    /// A bus-number field that must name a bus of the bus data; negative numbers (metered-end
    /// markers in branch data) are taken by magnitude.
    fn bus(&self, idx: usize, field: &'static str, net: &Network) -> Result<u32, RawError> {
        let raw = self.int_req(idx, field)?;
        let number = raw.unsigned_abs();
        if number == 0 || number > u32::MAX as u64 || net.bus_index(number as u32).is_none() {
            return Err(RawError::UnknownBus { at: self.at(), record: self.kind, field, bus: raw });
        }
        Ok(number as u32)
    }

    /// An optional bus-number field (0 = none) that, when set, must name a known bus.
    fn bus_or_none(&self, idx: usize, field: &'static str, net: &Network) -> Result<u32, RawError> {
        let raw = self.int_or(idx, field, 0)?;
        if raw == 0 {
            return Ok(0);
        }
        let number = raw.unsigned_abs();
        if number > u32::MAX as u64 || net.bus_index(number as u32).is_none() {
            return Err(RawError::UnknownBus { at: self.at(), record: self.kind, field, bus: raw });
        }
        Ok(number as u32)
    }

    fn status(&self, idx: usize, field: &'static str, default: i64) -> Result<bool, RawError> {
        Ok(self.int_or(idx, field, default)? != 0)
    }
}

/// Parses a real number, accepting Fortran `D` exponents.
fn parse_real(text: &str) -> Option<f64> {
    let t = text.trim();
    let v = t.parse::<f64>().ok().or_else(|| t.replace(['D', 'd'], "E").parse::<f64>().ok())?;
    v.is_finite().then_some(v)
}

/// Parses an integer; `3.0` is accepted (some writers print integers as reals), `3.5` is not.
fn parse_int(text: &str) -> Option<i64> {
    let t = text.trim();
    t.parse::<i64>().ok().or_else(|| {
        let v = parse_real(t)?;
        (v.fract() == 0.0 && v.abs() < 9.0e15).then_some(v as i64)
    })
}

/// PSS/E's default zero-impedance line threshold THRSHZ, pu.
pub const DEFAULT_THRSHZ: f64 = 0.0001;

/// The revision named in a header comment such as `/ PSS/E-30.3` or `/ PSS(R)E-31 RAW`.
fn revision_from_comment(line: &str) -> Option<i64> {
    let comment = line.split_once('/')?.1.to_ascii_uppercase();
    let at = comment.find("PSS")?;
    let rest = &comment[at..];
    let dash = rest.find("E-")?;
    let digits: String = rest[dash + 2..].chars().take_while(|c| c.is_ascii_digit()).collect();
    let rev: i64 = digits.parse().ok()?;
    (20..=40).contains(&rev).then_some(rev)
}

// ---------------------------------------------------------------------------------------------
// Sections

/// The system-wide data of revisions 34 and 35 (GENERAL, GAUSS, NEWTON, ADJUST, TYSL, SOLVER and
/// RATING records): THRSHZ of the GENERAL record is kept, the rest are solution settings of
/// PSS/E's own solvers and are read over. A file that goes straight to the bus data is accepted.
fn read_system_wide(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    let present = reader.peek_nonblank().is_some_and(|line| {
        let first = tokenize(line).into_iter().next().and_then(|f| f.text).unwrap_or_default();
        line.to_ascii_uppercase().contains("SYSTEM-WIDE") || parse_int(first).is_none()
    });
    if !present {
        return Ok(());
    }
    while let Some(r) = reader.next_record("system-wide")? {
        if !r.text(0).is_some_and(|t| t.eq_ignore_ascii_case("GENERAL")) {
            continue;
        }
        // Settings are KEY=VALUE pairs; "THRSHZ = 0.0001" may be split over three fields.
        let texts: Vec<&str> = (1..r.fields.len()).filter_map(|k| r.text(k)).collect();
        for (k, t) in texts.iter().enumerate() {
            let upper = t.to_ascii_uppercase();
            if !upper.starts_with("THRSHZ") {
                continue;
            }
            let after = t[6..].trim_start().trim_start_matches('=').trim();
            let value = if !after.is_empty() {
                after
            } else {
                texts[k + 1..].iter().copied().find(|x| *x != "=").map(|x| x.trim_start_matches('=').trim()).unwrap_or("")
            };
            let thr = parse_real(value).ok_or_else(|| r.bad("THRSHZ", value, "number"))?;
            if thr < 0.0 {
                return Err(r.bad("THRSHZ", value, "non-negative threshold"));
            }
            net.zero_impedance_threshold_pu = thr;
        }
    }
    Ok(())
}

fn read_buses(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    let mut first_line: HashMap<u32, usize> = HashMap::new();
    // Revision 30: I, NAME, BASKV, IDE, GL, BL, AREA, ZONE, VM, VA, OWNER.
    // Later: I, NAME, BASKV, IDE, AREA, ZONE, OWNER, VM, VA (, NVHI, NVLO, EVHI, EVLO).
    let v30 = net.version == 30;
    let (area, zone, owner, vm_at, va_at) = if v30 { (6, 7, 10, 8, 9) } else { (4, 5, 6, 7, 8) };
    while let Some(r) = reader.next_record("bus")? {
        let raw_number = r.int_req(0, "I")?;
        if raw_number <= 0 || raw_number > 999_999 {
            return Err(r.bad("I", &raw_number.to_string(), "bus number (1..999999)"));
        }
        let number = raw_number as u32;
        if let Some(&first) = first_line.get(&number) {
            return Err(RawError::DuplicateBus { at: r.at(), bus: number, first_line: first });
        }
        first_line.insert(number, r.line);
        let ide = r.int_or(3, "IDE", 1)?;
        let kind = BusType::from_ide(ide).ok_or_else(|| r.bad("IDE", &ide.to_string(), "bus type (1, 2, 3 or 4)"))?;
        let vm = r.f64_or(vm_at, "VM", 1.0)?;
        if vm <= 0.0 {
            return Err(r.bad("VM", &vm.to_string(), "positive voltage magnitude"));
        }
        if v30 {
            let (gl, bl) = (r.f64_or(4, "GL", 0.0)?, r.f64_or(5, "BL", 0.0)?);
            if gl != 0.0 || bl != 0.0 {
                net.fixed_shunts.push(FixedShunt { line: r.line, bus: number, id: "1".into(), in_service: true, gl_mw: gl, bl_mvar: bl });
            }
        }
        net.buses.push(Bus {
            line: r.line,
            number,
            name: r.string_or(1, "").trim().to_string(),
            base_kv: r.f64_or(2, "BASKV", 0.0)?,
            kind,
            area: r.u32_or(area, "AREA", 1)?,
            zone: r.u32_or(zone, "ZONE", 1)?,
            owner: r.u32_or(owner, "OWNER", 1)?,
            vm,
            va_deg: r.f64_or(va_at, "VA", 0.0)?,
            is_star_point: false,
        });
    }
    Ok(())
}

fn read_loads(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    while let Some(r) = reader.next_record("load")? {
        let bus = r.bus(0, "I", net)?;
        let mut pl = r.f64_or(5, "PL", 0.0)?;
        let mut ql = r.f64_or(6, "QL", 0.0)?;
        if net.version >= 34 {
            // I, ..., SCALE, INTRPT, DGENP, DGENQ, DGENF (, LOADTYPE in 35): distributed generation
            // in service (DGENF = 1) nets against the constant-power part.
            let dgenp = r.f64_or(14, "DGENP", 0.0)?;
            let dgenq = r.f64_or(15, "DGENQ", 0.0)?;
            let dgenf = r.int_or(16, "DGENF", 0)?;
            if !(0..=1).contains(&dgenf) {
                return Err(r.bad("DGENF", &dgenf.to_string(), "flag (0 or 1)"));
            }
            if dgenf == 1 {
                pl -= dgenp;
                ql -= dgenq;
            }
        }
        net.loads.push(Load {
            line: r.line,
            bus,
            id: normalize_id(&r.string_or(1, "1")),
            in_service: r.status(2, "STATUS", 1)?,
            area: r.u32_or(3, "AREA", 1)?,
            zone: r.u32_or(4, "ZONE", 1)?,
            pl_mw: pl,
            ql_mvar: ql,
            ip_mw: r.f64_or(7, "IP", 0.0)?,
            iq_mvar: r.f64_or(8, "IQ", 0.0)?,
            yp_mw: r.f64_or(9, "YP", 0.0)?,
            // PSS/E: "YQ is a negative quantity for an inductive load and positive for a capacitive
            // load"; `Load::yq_mvar` is positive for a load that draws Mvar, hence the sign change.
            yq_mvar: -r.f64_or(10, "YQ", 0.0)?,
            owner: r.u32_or(11, "OWNER", 1)?,
            scale: r.status(12, "SCALE", 1)?,
        });
    }
    Ok(())
}

fn read_fixed_shunts(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    while let Some(r) = reader.next_record("fixed shunt")? {
        let bus = r.bus(0, "I", net)?;
        net.fixed_shunts.push(FixedShunt {
            line: r.line,
            bus,
            id: normalize_id(&r.string_or(1, "1")),
            in_service: r.status(2, "STATUS", 1)?,
            gl_mw: r.f64_or(3, "GL", 0.0)?,
            bl_mvar: r.f64_or(4, "BL", 0.0)?,
        });
    }
    Ok(())
}

fn read_generators(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    let mut seen: HashSet<(u32, String)> = HashSet::new();
    // Revision 35 puts NREG after IREG and BASLOD after PB: every later field moves by one, WMOD
    // and WPF by two. (Revision 34 appends NREG after WPF; 30 has no WMOD and WPF.)
    let v35 = net.version >= 35;
    let s = usize::from(v35);
    let (wmod_at, wpf_at) = if v35 { (28, 29) } else { (26, 27) };
    while let Some(r) = reader.next_record("generator")? {
        let bus = r.bus(0, "I", net)?;
        let id = normalize_id(&r.string_or(1, "1"));
        if !seen.insert((bus, id.clone())) {
            return Err(r.invalid(format!("field ID: generator '{id}' at bus {bus} is defined twice")));
        }
        if v35 {
            r.int_or(8, "NREG", 0)?;
            let baslod = r.int_or(19, "BASLOD", 0)?;
            if !(0..=3).contains(&baslod) {
                return Err(r.bad("BASLOD", &baslod.to_string(), "base-load flag (0 to 3)"));
            }
        }
        let mbase = r.f64_or(8 + s, "MBASE", net.sbase_mva)?;
        if mbase <= 0.0 {
            return Err(r.bad("MBASE", &mbase.to_string(), "positive MVA base"));
        }
        let vs = r.f64_or(6, "VS", 1.0)?;
        if vs <= 0.0 {
            return Err(r.bad("VS", &vs.to_string(), "positive voltage set point"));
        }
        net.generators.push(Generator {
            line: r.line,
            bus,
            id,
            pg_mw: r.f64_or(2, "PG", 0.0)?,
            qg_mvar: r.f64_or(3, "QG", 0.0)?,
            qmax_mvar: r.f64_or(4, "QT", 9999.0)?,
            qmin_mvar: r.f64_or(5, "QB", -9999.0)?,
            vs_pu: vs,
            ireg: r.bus_or_none(7, "IREG", net)?,
            mbase_mva: mbase,
            zr_pu: r.f64_or(9 + s, "ZR", 0.0)?,
            zx_pu: r.f64_or(10 + s, "ZX", 1.0)?,
            rt_pu: r.f64_or(11 + s, "RT", 0.0)?,
            xt_pu: r.f64_or(12 + s, "XT", 0.0)?,
            gtap: r.f64_or(13 + s, "GTAP", 1.0)?,
            in_service: r.status(14 + s, "STAT", 1)?,
            rmpct: r.f64_or(15 + s, "RMPCT", 100.0)?,
            pmax_mw: r.f64_or(16 + s, "PT", 9999.0)?,
            pmin_mw: r.f64_or(17 + s, "PB", -9999.0)?,
            wmod: r.int_or(wmod_at, "WMOD", 0)?,
            wpf: r.f64_or(wpf_at, "WPF", 1.0)?,
        });
    }
    Ok(())
}

fn read_lines(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    // Revisions 34 and 35: I, J, CKT, R, X, B, 'NAME', RATE1..RATE12, GI, BI, GJ, BJ, ST, ...
    // Earlier: I, J, CKT, R, X, B, RATEA, RATEB, RATEC, GI, BI, GJ, BJ, ST, ...
    let v34 = net.version >= 34;
    let (rate_at, shunt_at, st_at) = if v34 { (7, 19, 23) } else { (6, 9, 13) };
    while let Some(r) = reader.next_record("branch")? {
        let from_bus = r.bus(0, "I", net)?;
        let to_bus = r.bus(1, "J", net)?;
        if from_bus == to_bus {
            return Err(r.invalid(format!("fields I, J: branch from bus {from_bus} to itself")));
        }
        let x = r.f64_req(4, "X")?;
        let rr = r.f64_req(3, "R")?;
        net.lines.push(Line {
            line: r.line,
            from_bus,
            to_bus,
            circuit: normalize_id(&r.string_or(2, "1")),
            name: if v34 { r.string_or(6, "").trim().to_string() } else { String::new() },
            r_pu: rr,
            x_pu: x,
            b_pu: r.f64_or(5, "B", 0.0)?,
            rate_a_mva: r.f64_or(rate_at, if v34 { "RATE1" } else { "RATEA" }, 0.0)?,
            gi_pu: r.f64_or(shunt_at, "GI", 0.0)?,
            bi_pu: r.f64_or(shunt_at + 1, "BI", 0.0)?,
            gj_pu: r.f64_or(shunt_at + 2, "GJ", 0.0)?,
            bj_pu: r.f64_or(shunt_at + 3, "BJ", 0.0)?,
            in_service: r.status(st_at, "ST", 1)?,
        });
    }
    Ok(())
}

/// System switching devices (revisions 34 and 35: I, J, CKT, X, RATE1..RATE12, STAT, NSTAT, MET,
/// STYPE, 'NAME'): breakers and switches, taken as branches of reactance X (no resistance; X is
/// 0.0001 pu by default, PSS/E's zero-impedance threshold).
fn read_switching_devices(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    while let Some(r) = reader.next_record("system switching device")? {
        let from_bus = r.bus(0, "I", net)?;
        let to_bus = r.bus(1, "J", net)?;
        if from_bus == to_bus {
            return Err(r.invalid(format!("fields I, J: switching device from bus {from_bus} to itself")));
        }
        let x = r.f64_or(3, "X", DEFAULT_THRSHZ)?;
        // Some writers give three ratings (RATE1..RATE3, then STAT ... 'NAME'): the quoted NAME
        // as the 12th and last field tells.
        let three_ratings = r.fields.len() == 12 && r.fields[11].quoted;
        let (stat_at, name_at) = if three_ratings { (7, 11) } else { (16, 20) };
        net.lines.push(Line {
            line: r.line,
            from_bus,
            to_bus,
            circuit: normalize_id(&r.string_or(2, "1")),
            name: r.string_or(name_at, "").trim().to_string(),
            r_pu: 0.0,
            x_pu: x,
            b_pu: 0.0,
            rate_a_mva: r.f64_or(4, "RATE1", 0.0)?,
            gi_pu: 0.0,
            bi_pu: 0.0,
            gj_pu: 0.0,
            bj_pu: 0.0,
            in_service: r.status(stat_at, "STAT", 1)?,
        });
    }
    Ok(())
}

/// The substation data of revisions 34 and 35 (node-breaker detail of buses that the bus and
/// branch data already describe) is read over to the end of the file, with a warning.
fn skip_substations(reader: &mut RecordReader, net: &mut Network) {
    if reader.finished {
        return;
    }
    let mut records = 0;
    while let Some((_, line)) = reader.next_raw_line() {
        let t = line.trim();
        if t.eq_ignore_ascii_case("Q") {
            reader.finished = true;
            break;
        }
        if !t.is_empty() && !section_end_marker(line) {
            records += 1;
        }
    }
    if records > 0 {
        net.warnings
            .push(format!("{}: substation data ({records} records) skipped: the bus and branch data describe the network", net.source));
    }
}

/// Raw winding data from lines 3–5 of a transformer record.
struct WindingData {
    windv: f64,
    nomv: f64,
    angle_deg: f64,
    rate_a: f64,
    cod: i64,
    cont: i64,
    table: i64,
}

/// `windv_default`: WINDV when the field is blank (1.0, or the bus base kV when CW = 2).
///
/// Winding lines: WINDV, NOMV, ANG, then up to revision 33 RATA, RATB, RATC, COD, CONT, RMA, RMI,
/// VMA, VMI, NTP, TAB, CR, CX (, CNXA); in 34 RATE1..RATE12, COD, CONT, RMA, ..., TAB, CR, CX,
/// CNXA (, NOD); in 35 RATE1..RATE12, COD, CONT, NOD, RMA, ..., TAB, CR, CX, CNXA.
fn read_winding(r: &Record, full: bool, prefix: u8, windv_default: f64, version: u32) -> Result<WindingData, RawError> {
    // Field names carry the winding number (WINDV1, NOMV1, ...) for messages.
    let names: [[&'static str; 7]; 3] = if version >= 34 {
        [
            ["WINDV1", "NOMV1", "ANG1", "RATE1-1", "COD1", "CONT1", "TAB1"],
            ["WINDV2", "NOMV2", "ANG2", "RATE2-1", "COD2", "CONT2", "TAB2"],
            ["WINDV3", "NOMV3", "ANG3", "RATE3-1", "COD3", "CONT3", "TAB3"],
        ]
    } else {
        [
            ["WINDV1", "NOMV1", "ANG1", "RATA1", "COD1", "CONT1", "TAB1"],
            ["WINDV2", "NOMV2", "ANG2", "RATA2", "COD2", "CONT2", "TAB2"],
            ["WINDV3", "NOMV3", "ANG3", "RATA3", "COD3", "CONT3", "TAB3"],
        ]
    };
    let (cod_at, tab_at) = match version {
        35.. => (15, 23),
        34 => (15, 22),
        _ => (6, 13),
    };
    let n = names[(prefix - 1) as usize];
    let windv = r.f64_or(0, n[0], windv_default)?;
    let nomv = r.f64_or(1, n[1], 0.0)?;
    if !full {
        return Ok(WindingData { windv, nomv, angle_deg: 0.0, rate_a: 0.0, cod: 0, cont: 0, table: 0 });
    }
    Ok(WindingData {
        windv,
        nomv,
        angle_deg: r.f64_or(2, n[2], 0.0)?,
        rate_a: r.f64_or(3, n[3], 0.0)?,
        cod: r.int_or(cod_at, n[4], 0)?,
        cont: r.int_or(cod_at + 1, n[5], 0)?,
        table: r.int_or(tab_at, n[6], 0)?,
    })
}

fn read_transformers(reader: &mut RecordReader, net: &mut Network) -> Result<Vec<PendingCorrection>, RawError> {
    let mut corrections = Vec::new();
    const SECTION: &str = "transformer";
    let mut next_star = net.buses.iter().map(|b| b.number).max().unwrap_or(0).max(999_999) + 1;
    let kv_of: HashMap<u32, f64> = net.buses.iter().map(|b| (b.number, b.base_kv)).collect();
    let version = net.version;
    while let Some(r1) = reader.next_record(SECTION)? {
        let i = r1.bus(0, "I", net)?;
        let j = r1.bus(1, "J", net)?;
        let k_raw = r1.int_or(2, "K", 0)?;
        let k = if k_raw == 0 { 0 } else { r1.bus(2, "K", net)? };
        let circuit = normalize_id(&r1.string_or(3, "1"));
        let cw = r1.int_or(4, "CW", 1)?;
        let cz = r1.int_or(5, "CZ", 1)?;
        let cm = r1.int_or(6, "CM", 1)?;
        for (code, name, max) in [(cw, "CW", 3), (cz, "CZ", 3), (cm, "CM", 2)] {
            if !(1..=max).contains(&code) {
                return Err(r1.bad(name, &code.to_string(), "code in range"));
            }
        }
        let mag1 = r1.f64_or(7, "MAG1", 0.0)?;
        let mag2 = r1.f64_or(8, "MAG2", 0.0)?;
        let name = r1.string_or(10, "").trim().to_string();
        let stat = r1.int_or(11, "STAT", 1)?;
        let r2 = reader.continuation(SECTION)?;
        let sbase = net.sbase_mva;
        let base_kv = |bus: u32| kv_of[&bus];
        // A blank WINDV is 1 pu, or with CW = 2 the bus base voltage in kV.
        let windv_default = |bus: u32| if cw == 2 && base_kv(bus) > 0.0 { base_kv(bus) } else { 1.0 };

        // Converts a winding's WINDV to a ratio on its bus base voltage (CW code).
        let ratio = |w: &WindingData, bus: u32| -> f64 {
            let kv = base_kv(bus);
            match cw {
                2 if kv > 0.0 => w.windv / kv,
                3 => {
                    let nomv = if w.nomv > 0.0 { w.nomv } else { kv };
                    if kv > 0.0 {
                        w.windv * nomv / kv
                    } else {
                        w.windv
                    }
                }
                _ => w.windv,
            }
        };
        // Converts a winding-pair impedance to system base (CZ code). With CZ = 2 or 3 it is in pu
        // on the winding MVA base and the winding's nominal voltage (NOMV of its first winding,
        // 0: the bus base), so the base change is SBASE/SBASEw · (NOMV/BASKV)².
        let voltage_factor = |w: &WindingData, bus: u32| {
            let kv = base_kv(bus);
            if cz != 1 && w.nomv > 0.0 && kv > 0.0 {
                (w.nomv / kv).powi(2)
            } else {
                1.0
            }
        };
        let impedance =
            |rec: &Record, ri: usize, xi: usize, si: usize, names: [&'static str; 3], volt: f64| -> Result<(f64, f64), RawError> {
                let rv = rec.f64_or(ri, names[0], 0.0)?;
                let xv = rec.f64_req(xi, names[1])?;
                let sw = rec.f64_or(si, names[2], sbase)?;
                if cz != 1 && sw <= 0.0 {
                    return Err(rec.bad(names[2], &sw.to_string(), "positive winding MVA base"));
                }
                Ok(match cz {
                    2 => (rv * sbase / sw * volt, xv * sbase / sw * volt),
                    3 => {
                        // R is the load loss in W, X the impedance magnitude in pu on the winding base.
                        let r_w = rv / 1.0e6 / sw;
                        let x_w = (xv * xv - r_w * r_w).max(0.0).sqrt();
                        (r_w * sbase / sw * volt, x_w * sbase / sw * volt)
                    }
                    _ => (rv, xv),
                })
            };
        let sbase12 = r2.f64_or(2, "SBASE1-2", sbase)?;
        // Magnetising admittance at bus I in pu on the system base and bus I's base voltage.
        let magnetizing = |nomv1: f64| -> (f64, f64) {
            if cm != 2 {
                return (mag1, mag2);
            }
            // MAG1: no-load loss in W; MAG2: exciting current in pu on SBASE1-2 and NOMV1
            // (NOMV1 = 0: bus I's base voltage). Y(system pu) = Y(winding pu) * SBASE1-2/SBASE * (BASKV/NOMV1)^2.
            let kv = base_kv(i);
            let volt = if nomv1 > 0.0 && kv > 0.0 { (kv / nomv1).powi(2) } else { 1.0 };
            let g = mag1 / 1.0e6 / sbase;
            let y = mag2 * sbase12 / sbase;
            (g * volt, -(y * y - g * g).max(0.0).sqrt() * volt)
        };
        let record_line = r1.line;

        if k == 0 {
            let r3 = reader.continuation(SECTION)?;
            let r4 = reader.continuation(SECTION)?;
            let w1 = read_winding(&r3, true, 1, windv_default(i), version)?;
            let w2 = read_winding(&r4, false, 2, windv_default(j), version)?;
            let (g_mag, b_mag) = magnetizing(w1.nomv);
            let (rs, xs) = impedance(&r2, 0, 1, 2, ["R1-2", "X1-2", "SBASE1-2"], voltage_factor(&w1, i))?;
            if rs == 0.0 && xs == 0.0 {
                return Err(r2.invalid("fields R1-2, X1-2: zero impedance transformers are not supported".into()));
            }
            if w1.table != 0 {
                let ratio1 = ratio(&w1, i);
                corrections.push(PendingCorrection::new(&r3, "TAB1", w1.table, net.transformers.len(), ratio1, w1.angle_deg, stat != 0));
            }
            net.transformers.push(Transformer {
                line: record_line,
                w1: Winding {
                    bus: i,
                    ratio: ratio(&w1, i),
                    angle_deg: w1.angle_deg,
                    control_mode: w1.cod,
                    controlled_bus: w1.cont,
                    rate_a_mva: w1.rate_a,
                },
                w2: Winding { bus: j, ratio: ratio(&w2, j), angle_deg: 0.0, control_mode: 0, controlled_bus: 0, rate_a_mva: 0.0 },
                circuit,
                name,
                r_pu: rs,
                x_pu: xs,
                g_mag_pu: g_mag,
                b_mag_pu: b_mag,
                in_service: stat != 0,
                three_winding_of: None,
            });
        } else {
            let r3 = reader.continuation(SECTION)?;
            let r4 = reader.continuation(SECTION)?;
            let r5 = reader.continuation(SECTION)?;
            let wd = [
                read_winding(&r3, true, 1, windv_default(i), version)?,
                read_winding(&r4, true, 2, windv_default(j), version)?,
                read_winding(&r5, true, 3, windv_default(k), version)?,
            ];
            let (g_mag, b_mag) = magnetizing(wd[0].nomv);
            let z12 = impedance(&r2, 0, 1, 2, ["R1-2", "X1-2", "SBASE1-2"], voltage_factor(&wd[0], i))?;
            let z23 = impedance(&r2, 3, 4, 5, ["R2-3", "X2-3", "SBASE2-3"], voltage_factor(&wd[1], j))?;
            let z31 = impedance(&r2, 6, 7, 8, ["R3-1", "X3-1", "SBASE3-1"], voltage_factor(&wd[2], k))?;
            let vm_star = r2.f64_or(9, "VMSTAR", 1.0)?;
            let va_star = r2.f64_or(10, "ANSTAR", 0.0)?;
            // Star-equivalent impedances of the three windings.
            let half = |a: (f64, f64), b: (f64, f64), c: (f64, f64)| ((a.0 + b.0 - c.0) / 2.0, (a.1 + b.1 - c.1) / 2.0);
            let zw = [half(z12, z31, z23), half(z12, z23, z31), half(z23, z31, z12)];
            let star = next_star;
            next_star += 1;
            net.buses.push(Bus {
                line: record_line,
                number: star,
                name: format!("STAR {i}-{j}-{k} {circuit}"),
                base_kv: 1.0,
                // STAT = 0 leaves the star point without branches: isolated, not an island of its own.
                kind: if stat == 0 { BusType::Isolated } else { BusType::Load },
                area: net.buses[net.bus_index(i).unwrap()].area,
                zone: net.buses[net.bus_index(i).unwrap()].zone,
                owner: 1,
                vm: if vm_star > 0.0 { vm_star } else { 1.0 },
                va_deg: va_star,
                is_star_point: true,
            });
            net.index_buses();
            net.three_winding_count += 1;
            let buses = [i, j, k];
            // STAT: 0 all out, 1 all in, 2 winding 2 out, 3 winding 3 out, 4 winding 1 out.
            let winding_in = |w: usize| match stat {
                0 => false,
                2 => w != 1,
                3 => w != 2,
                4 => w != 0,
                _ => true,
            };
            for w in 0..3 {
                let rec = [&r3, &r4, &r5][w];
                if wd[w].table != 0 {
                    const TAB: [&str; 3] = ["TAB1", "TAB2", "TAB3"];
                    let t = net.transformers.len();
                    corrections.push(PendingCorrection::new(
                        rec,
                        TAB[w],
                        wd[w].table,
                        t,
                        ratio(&wd[w], buses[w]),
                        wd[w].angle_deg,
                        winding_in(w),
                    ));
                }
                let (rw, xw) = zw[w];
                if rw == 0.0 && xw == 0.0 {
                    return Err(r2.invalid(format!("winding {} has zero star-equivalent impedance; not supported", w + 1)));
                }
                net.transformers.push(Transformer {
                    line: record_line,
                    w1: Winding {
                        bus: buses[w],
                        ratio: ratio(&wd[w], buses[w]),
                        angle_deg: wd[w].angle_deg,
                        control_mode: wd[w].cod,
                        controlled_bus: wd[w].cont,
                        rate_a_mva: wd[w].rate_a,
                    },
                    w2: Winding { bus: star, ratio: 1.0, angle_deg: 0.0, control_mode: 0, controlled_bus: 0, rate_a_mva: 0.0 },
                    circuit: circuit.clone(),
                    name: name.clone(),
                    r_pu: rw,
                    x_pu: xw,
                    g_mag_pu: if w == 0 { g_mag } else { 0.0 },
                    b_mag_pu: if w == 0 { b_mag } else { 0.0 },
                    in_service: winding_in(w),
                    three_winding_of: Some(record_line),
                });
            }
        }
    }
    Ok(corrections)
}

/// A transformer winding that names an impedance correction table (TAB); the tables follow the
/// transformer data, so the correction is applied once they are read.
pub(crate) struct PendingCorrection {
    at: Location,
    field: &'static str,
    table: i64,
    /// Position of the winding in `Network::transformers`.
    transformer: usize,
    /// The winding's off-nominal ratio (pu of its bus base voltage) and phase shift (degrees).
    ratio: f64,
    angle_deg: f64,
    in_service: bool,
}

impl PendingCorrection {
    fn new(rec: &Record, field: &'static str, table: i64, transformer: usize, ratio: f64, angle_deg: f64, in_service: bool) -> Self {
        Self { at: rec.at(), field, table, transformer, ratio, angle_deg, in_service }
    }
}

/// One impedance correction table: points (T, F) in ascending T, with F complex (revisions 34
/// and 35; the imaginary part is zero before).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CorrectionTable {
    pub points: Vec<(f64, f64, f64)>,
}

impl CorrectionTable {
    /// PSS/E's rule: the T values are phase-shift angles (degrees) when the first is below 0.5 or
    /// the last above 1.5, otherwise off-nominal turns ratios.
    pub fn is_angle_table(&self) -> bool {
        let first = self.points.first().map_or(1.0, |p| p.0);
        let last = self.points.last().map_or(1.0, |p| p.0);
        first < 0.5 || last > 1.5
    }

    /// The factor at `t`, linearly interpolated between the neighbouring points; outside the
    /// table's range the end point's factor holds.
    pub fn factor(&self, t: f64) -> (f64, f64) {
        let p = &self.points;
        if t <= p[0].0 {
            return (p[0].1, p[0].2);
        }
        for w in p.windows(2) {
            let (a, b) = (w[0], w[1]);
            if t <= b.0 {
                let s = (t - a.0) / (b.0 - a.0);
                return (a.1 + s * (b.1 - a.1), a.2 + s * (b.2 - a.2));
            }
        }
        let last = p[p.len() - 1];
        (last.1, last.2)
    }
}

/// Multiplies each corrected winding's series impedance by its table's factor at the winding's
/// ratio or angle (taps are held, so this is the impedance at the solved tap).
fn apply_impedance_corrections(
    net: &mut Network,
    pending: &[PendingCorrection],
    tables: &HashMap<i64, CorrectionTable>,
) -> Result<(), RawError> {
    for c in pending {
        let Some(table) = tables.get(&c.table) else {
            if c.in_service {
                return Err(RawError::Invalid {
                    at: c.at.clone(),
                    record: "transformer",
                    message: format!("field {}: impedance correction table {} is not in the impedance correction data", c.field, c.table),
                });
            }
            continue;
        };
        let t = if table.is_angle_table() { c.angle_deg } else { c.ratio };
        let (fr, fi) = table.factor(t);
        let tr = &mut net.transformers[c.transformer];
        let (r, x) = (tr.r_pu, tr.x_pu);
        tr.r_pu = r * fr - x * fi;
        tr.x_pu = r * fi + x * fr;
    }
    Ok(())
}

fn read_areas(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    while let Some(r) = reader.next_record("area")? {
        net.areas.push(Area {
            number: r.u32_req(0, "I")?,
            swing_bus: r.u32_or(1, "ISW", 0)?,
            p_desired_mw: r.f64_or(2, "PDES", 0.0)?,
            p_tolerance_mw: r.f64_or(3, "PTOL", 10.0)?,
            name: r.string_or(4, "").trim().to_string(),
        });
    }
    Ok(())
}

fn read_named_list(
    reader: &mut RecordReader,
    section: &'static str,
    _field: &'static str,
    out: &mut Vec<(u32, String)>,
) -> Result<(), RawError> {
    while let Some(r) = reader.next_record(section)? {
        let number = r.u32_req(0, "I")?;
        out.push((number, r.string_or(1, "").trim().to_string()));
    }
    Ok(())
}

fn skip_section(reader: &mut RecordReader, section: &'static str) -> Result<(), RawError> {
    while reader.next_record(section)?.is_some() {}
    Ok(())
}

/// Impedance correction data. Up to revision 33 one line per table: I, T1, F1, T2, F2, ... T11,
/// F11 (a pair with F = 0 ends it). In 34 and 35 a table runs over several lines: I, T1, Re(F1),
/// Im(F1), T2, ... and ends with a point 0, 0, 0.
fn read_impedance_tables(reader: &mut RecordReader, version: u32) -> Result<HashMap<i64, CorrectionTable>, RawError> {
    const SECTION: &str = "impedance correction table";
    let mut tables: HashMap<i64, CorrectionTable> = HashMap::new();
    let complex = version >= 34;
    while let Some(first) = reader.next_record(SECTION)? {
        let number = first.int_req(0, "I")?;
        if number <= 0 {
            return Err(first.bad("I", &number.to_string(), "table number (1 or more)"));
        }
        if tables.contains_key(&number) {
            return Err(first.invalid(format!("field I: impedance correction table {number} is defined twice")));
        }
        let mut points: Vec<(f64, f64, f64)> = Vec::new();
        let mut at = first.at();
        // (record, first field of its points)
        let mut rec = first;
        let mut start = 1;
        loop {
            let per = if complex { 3 } else { 2 };
            let mut ended = false;
            let mut k = start;
            while rec.text(k).is_some() || (complex && rec.text(k + 1).is_some()) {
                let n = points.len() + 1;
                let name = |s: &str| -> &'static str { field_name(s, n) };
                let t = rec.f64_or(k, name("T"), 0.0)?;
                let fr = rec.f64_or(k + 1, name(if complex { "ReF" } else { "F" }), 0.0)?;
                let fi = if complex { rec.f64_or(k + 2, name("ImF"), 0.0)? } else { 0.0 };
                k += per;
                if fr == 0.0 && fi == 0.0 {
                    if t == 0.0 || !complex {
                        ended = true;
                        break;
                    }
                    return Err(rec.bad(name("ReF"), "0", "non-zero correction factor"));
                }
                if !complex && fr < 0.0 {
                    return Err(rec.bad(name("F"), &fr.to_string(), "positive correction factor"));
                }
                if let Some(&(prev, _, _)) = points.last() {
                    if t <= prev {
                        return Err(rec.invalid(format!("field {}: T values must be strictly ascending ({t} after {prev})", name("T"))));
                    }
                }
                points.push((t, fr, fi));
            }
            if !complex || ended {
                break;
            }
            // Revisions 34 and 35: the table goes on on the next line.
            let Some((line_no, line)) = reader.next_raw_line() else {
                return Err(reader.truncated(SECTION));
            };
            if section_end_marker(line) {
                return Err(Record::new(line_no, SECTION, vec![], reader.file)
                    .invalid(format!("table {number} ends without its closing point 0, 0, 0")));
            }
            rec = Record::new(line_no, SECTION, tokenize(line), reader.file);
            at = rec.at();
            start = 0;
        }
        if points.len() < 2 {
            return Err(RawError::Invalid {
                at,
                record: SECTION,
                message: format!("table {number} has {} point(s); at least 2 are needed", points.len()),
            });
        }
        tables.insert(number, CorrectionTable { points });
    }
    Ok(tables)
}

/// `T3`, `F3`, `ReF3`, ... for messages (points beyond 12 share the name of the 12th).
fn field_name(prefix: &str, n: usize) -> &'static str {
    const T: [&str; 12] = ["T1", "T2", "T3", "T4", "T5", "T6", "T7", "T8", "T9", "T10", "T11", "T12+"];
    const F: [&str; 12] = ["F1", "F2", "F3", "F4", "F5", "F6", "F7", "F8", "F9", "F10", "F11", "F12+"];
    const RE: [&str; 12] =
        ["Re(F1)", "Re(F2)", "Re(F3)", "Re(F4)", "Re(F5)", "Re(F6)", "Re(F7)", "Re(F8)", "Re(F9)", "Re(F10)", "Re(F11)", "Re(F12+)"];
    const IM: [&str; 12] =
        ["Im(F1)", "Im(F2)", "Im(F3)", "Im(F4)", "Im(F5)", "Im(F6)", "Im(F7)", "Im(F8)", "Im(F9)", "Im(F10)", "Im(F11)", "Im(F12+)"];
    let k = n.clamp(1, 12) - 1;
    match prefix {
        "T" => T[k],
        "F" => F[k],
        "ReF" => RE[k],
        _ => IM[k],
    }
}

/// Two-terminal (LCC) DC lines, three lines per record:
/// NAME (an integer I in revision 30), MDC, RDC, SETVL, VSCHD, VCMOD, RCOMP, DELTI, METER, DCVMIN,
/// CCCITMX, CCCACC; then the rectifier and the inverter: IP, NB, ANMX, ANMN, RC, XC, EBAS, TR, TAP,
/// TMX, TMN, STP, IC, (revision 35: ND), IF, IT, ID, XCAP (, revision 34: ND). PSS/E 34 appended the
/// node number ND at the end of the record (as it did NREG and NOD elsewhere); 35 moved it after IC.
fn read_two_terminal_dc(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    const SECTION: &str = "two-terminal DC line";
    const NAMES: [[&str; 14]; 2] = [
        ["IPR", "NBR", "ANMXR", "ANMNR", "RCR", "XCR", "EBASR", "TRR", "TAPR", "TMXR", "TMNR", "STPR", "ICR", "XCAPR"],
        ["IPI", "NBI", "ANMXI", "ANMNI", "RCI", "XCI", "EBASI", "TRI", "TAPI", "TMXI", "TMNI", "STPI", "ICI", "XCAPI"],
    ];
    let xcap_at = if net.version >= 35 { 17 } else { 16 };
    while let Some(r) = reader.next_record(SECTION)? {
        let mdc = r.int_or(1, "MDC", 0)?;
        if !(0..=2).contains(&mdc) {
            return Err(r.bad("MDC", &mdc.to_string(), "DC line control mode (0 blocked, 1 power, 2 current)"));
        }
        let mut dc = TwoTerminalDc {
            line: r.line,
            name: r.string_or(0, "").trim().to_string(),
            mdc: mdc as u8,
            rdc_ohm: r.f64_req(2, "RDC")?,
            setvl: r.f64_req(3, "SETVL")?,
            vschd_kv: r.f64_req(4, "VSCHD")?,
            vcmod_kv: r.f64_or(5, "VCMOD", 0.0)?,
            rcomp_ohm: r.f64_or(6, "RCOMP", 0.0)?,
            delti: r.f64_or(7, "DELTI", 0.0)?,
            meter: r.string_or(8, "I").trim().chars().next().unwrap_or('I').to_ascii_uppercase(),
            dcvmin_kv: r.f64_or(9, "DCVMIN", 0.0)?,
            ..Default::default()
        };
        let on = dc.mdc != 0;
        if on {
            if dc.rdc_ohm < 0.0 {
                return Err(r.invalid(format!("field RDC: {} ohm must not be negative", dc.rdc_ohm)));
            }
            if dc.vschd_kv <= 0.0 {
                return Err(r.invalid(format!("field VSCHD: {} kV must be positive", dc.vschd_kv)));
            }
            if !(0.0..1.0).contains(&dc.delti) {
                return Err(r.invalid(format!("field DELTI: current margin {} must lie in [0, 1)", dc.delti)));
            }
            if dc.mdc == 2 && dc.setvl < 0.0 {
                return Err(r.invalid(format!("field SETVL: {} A: a current demand (MDC = 2) must not be negative", dc.setvl)));
            }
        }
        for (k, names) in NAMES.iter().enumerate() {
            let c = reader.continuation(SECTION)?;
            let conv = DcConverter {
                bus: if on { c.bus(0, names[0], net)? } else { c.int_or(0, names[0], 0)?.unsigned_abs() as u32 },
                bridges: c.f64_req(1, names[1])?,
                angle_max_deg: c.f64_req(2, names[2])?,
                angle_min_deg: c.f64_req(3, names[3])?,
                rc_ohm: c.f64_req(4, names[4])?,
                xc_ohm: c.f64_req(5, names[5])?,
                ebas_kv: c.f64_req(6, names[6])?,
                tr: c.f64_or(7, names[7], 1.0)?,
                tap: c.f64_or(8, names[8], 1.0)?,
                tap_max: c.f64_or(9, names[9], 1.5)?,
                tap_min: c.f64_or(10, names[10], 0.51)?,
                tap_step: c.f64_or(11, names[11], 0.00625)?,
            };
            if on {
                let bad = |field: &str, what: String| c.invalid(format!("field {field}: {what}"));
                if conv.bridges < 1.0 || conv.bridges.fract() != 0.0 {
                    return Err(bad(names[1], format!("{} bridges: must be a whole number, at least 1", conv.bridges)));
                }
                if !(0.0..90.0).contains(&conv.angle_min_deg) || !(conv.angle_min_deg..=90.0).contains(&conv.angle_max_deg) {
                    return Err(bad(
                        names[3],
                        format!("angle limits {} to {} degrees: need 0 <= ANMN <= ANMX <= 90", conv.angle_min_deg, conv.angle_max_deg),
                    ));
                }
                if conv.ebas_kv <= 0.0 {
                    return Err(bad(names[6], format!("{} kV must be positive", conv.ebas_kv)));
                }
                if conv.tr <= 0.0 {
                    return Err(bad(names[7], format!("{} must be positive", conv.tr)));
                }
                if conv.tap <= 0.0 {
                    return Err(bad(names[8], format!("{} must be positive", conv.tap)));
                }
                // The power flow moves the tap in steps of STP within TMN..TMX.
                if !(conv.tap_step > 0.0) {
                    return Err(bad(names[11], format!("tap step {} must be positive", conv.tap_step)));
                }
                if !(conv.tap_min > 0.0 && conv.tap_min <= conv.tap_max) {
                    return Err(bad(names[10], format!("tap range {} to {}: need 0 < TMN <= TMX", conv.tap_min, conv.tap_max)));
                }
                if c.f64_or(xcap_at, names[13], 0.0)? != 0.0 {
                    return Err(bad(names[13], "capacitor-commutated converters (XCAP != 0) are not supported".to_string()));
                }
            }
            if k == 0 {
                dc.rectifier = conv;
            } else {
                dc.inverter = conv;
            }
        }
        net.two_terminal_dc.push(dc);
    }
    Ok(())
}

/// VSC DC lines, three lines per record: NAME, MDC, RDC, O1, F1 .. O4, F4; then per converter
/// IBUS, TYPE, MODE, DCSET, ACSET, ALOSS, BLOSS, MINLOSS, SMAX, IMAX, PWF, MAXQ, MINQ, then
/// REMOT, RMPCT (up to 33), VSREG, RMPCT, NREG (34: NREG appended) or VSREG, NREG, RMPCT (35).
fn read_vsc_dc(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    const SECTION: &str = "VSC DC line";
    let v34 = net.version >= 34;
    while let Some(r) = reader.next_record(SECTION)? {
        let mdc = r.int_or(1, "MDC", 0)?;
        if !(0..=1).contains(&mdc) {
            return Err(r.bad("MDC", &mdc.to_string(), "VSC line status (0 or 1)"));
        }
        let mut dc = VscDc {
            line: r.line,
            name: r.string_or(0, "").trim().to_string(),
            mdc: mdc as u8,
            rdc_ohm: r.f64_req(2, "RDC")?,
            ..Default::default()
        };
        let on = dc.mdc != 0;
        if on && dc.rdc_ohm < 0.0 {
            return Err(r.invalid(format!("field RDC: {} ohm must not be negative", dc.rdc_ohm)));
        }
        for k in 0..2 {
            let c = reader.continuation(SECTION)?;
            let kind = c.int_req(1, "TYPE")?;
            if !(0..=2).contains(&kind) {
                return Err(c.bad("TYPE", &kind.to_string(), "converter type (0 out, 1 DC voltage, 2 MW control)"));
            }
            let mode = c.int_or(2, "MODE", 1)?;
            if on && kind != 0 && !(1..=2).contains(&mode) {
                return Err(c.bad("MODE", &mode.to_string(), "converter AC control mode (1 voltage, 2 power factor)"));
            }
            // NREG (a node of the substation data) is appended after RMPCT in 34 and sits between
            // VSREG and RMPCT in 35.
            let (remot_at, rmpct_at) = if net.version >= 35 { (13, 15) } else { (13, 14) };
            let conv = VscConverter {
                bus: if on { c.bus(0, "IBUS", net)? } else { c.int_or(0, "IBUS", 0)?.unsigned_abs() as u32 },
                kind: kind as u8,
                mode: mode as u8,
                dcset: c.f64_req(3, "DCSET")?,
                acset: c.f64_or(4, "ACSET", 1.0)?,
                aloss_kw: c.f64_or(5, "ALOSS", 0.0)?,
                bloss_kw_per_a: c.f64_or(6, "BLOSS", 0.0)?,
                minloss_kw: c.f64_or(7, "MINLOSS", 0.0)?,
                smax_mva: c.f64_or(8, "SMAX", 0.0)?,
                imax_a: c.f64_or(9, "IMAX", 0.0)?,
                pwf: c.f64_or(10, "PWF", 1.0)?,
                maxq_mvar: c.f64_or(11, "MAXQ", 9999.0)?,
                minq_mvar: c.f64_or(12, "MINQ", -9999.0)?,
                remote_bus: if on { c.bus_or_none(remot_at, if v34 { "VSREG" } else { "REMOT" }, net)? } else { 0 },
                rmpct: c.f64_or(rmpct_at, "RMPCT", 100.0)?,
            };
            if on && conv.imax_a > 0.0 && net.bus_index(conv.bus).is_some_and(|b| net.buses[b].base_kv <= 0.0) {
                return Err(c.invalid(format!(
                    "field IMAX: a current rating ({} A) needs a positive base voltage at bus {}",
                    conv.imax_a, conv.bus
                )));
            }
            if on && conv.kind == 1 && conv.dcset <= 0.0 {
                return Err(c.invalid(format!("field DCSET: {} kV: a DC voltage set point (TYPE = 1) must be positive", conv.dcset)));
            }
            if on && conv.kind != 0 && conv.mode == 2 && !(-1.0..=1.0).contains(&conv.acset) {
                return Err(c.invalid(format!("field ACSET: power factor {} must lie in [-1, 1]", conv.acset)));
            }
            if on && conv.kind != 0 && conv.mode == 1 && conv.acset <= 0.0 {
                return Err(c.invalid(format!("field ACSET: AC voltage set point {} pu must be positive", conv.acset)));
            }
            dc.converters[k] = conv;
        }
        if on {
            let kinds = (dc.converters[0].kind, dc.converters[1].kind);
            let ok = matches!(kinds, (1, 2) | (2, 1));
            if !ok {
                return Err(r.invalid(format!(
                    "field TYPE: converter types {} and {}: one converter must control the DC voltage (TYPE 1) and the other the MW (TYPE 2)",
                    kinds.0, kinds.1
                )));
            }
        }
        net.vsc_dc.push(dc);
    }
    Ok(())
}

/// Reads a section we do not model. `lines_per_record` = 0 means the record length varies, so
/// every record is taken to be in service. Any record in service is an error.
fn skip_unsupported(
    reader: &mut RecordReader,
    net: &mut Network,
    section: &'static str,
    lines_per_record: usize,
    in_service: impl Fn(&Record) -> Result<bool, RawError>,
) -> Result<(), RawError> {
    let mut total = 0;
    let mut active = 0;
    let mut first: Option<Location> = None;
    while let Some(r) = reader.next_record(section)? {
        total += 1;
        let on = in_service(&r)?;
        if on {
            active += 1;
            first.get_or_insert_with(|| r.at());
        }
        for _ in 1..lines_per_record.max(1) {
            reader.continuation(section)?;
        }
        if lines_per_record == 0 {
            // Variable-length records: consume lines until the section ends.
            while reader.next_record(section)?.is_some() {}
            break;
        }
    }
    if total > 0 {
        net.unsupported_counts.push((section, total, active));
    }
    if let Some(at) = first {
        return Err(RawError::Unsupported { at, section, count: active });
    }
    Ok(())
}

fn read_switched_shunts(reader: &mut RecordReader, net: &mut Network) -> Result<(), RawError> {
    const N_NAMES: [&str; 8] = ["N1", "N2", "N3", "N4", "N5", "N6", "N7", "N8"];
    const B_NAMES: [&str; 8] = ["B1", "B2", "B3", "B4", "B5", "B6", "B7", "B8"];
    const S_NAMES: [&str; 8] = ["S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8"];
    let v = net.version;
    while let Some(r) = reader.next_record("switched shunt")? {
        let bus = r.bus(0, "I", net)?;
        // 30, 31:    I, MODSW, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT, N1, B1, ... N8, B8
        // 32 to 34:  I, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT, N1, B1, ...
        //            (34 appends NREG)
        // 35:        I, 'ID', MODSW, ADJM, STAT, VSWHI, VSWLO, SWREG, NREG, RMPCT, 'RMIDNT', BINIT,
        //            S1, N1, B1, ... S8, N8, B8 (a block with S = 0 is out of service)
        let (id, mode_at, stat_at, vhi_at, rem_at, rmpct_at, binit_at, first_block, per_block) = match v {
            30 | 31 => ("1".to_string(), 1, None, 2, 4, 5, 7, 8, 2),
            35.. => (normalize_id(&r.string_or(1, "1")), 2, Some(4), 5, 7, 9, 11, 12, 3),
            _ => ("1".to_string(), 1, Some(3), 4, 6, 7, 9, 10, 2),
        };
        if v >= 35 {
            r.int_or(8, "NREG", 0)?;
        }
        let mut blocks = Vec::new();
        for b in 0..8 {
            let at = first_block + per_block * b;
            let (s_at, n_at) = if per_block == 3 { (Some(at), at + 1) } else { (None, at) };
            if r.text(n_at).is_none() && s_at.is_none_or(|k| r.text(k).is_none()) {
                break;
            }
            let on = match s_at {
                Some(k) => r.int_or(k, S_NAMES[b], 1)? != 0,
                None => true,
            };
            let n = r.int_or(n_at, N_NAMES[b], 0)?;
            let step = r.f64_or(n_at + 1, B_NAMES[b], 0.0)?;
            if n != 0 && on {
                blocks.push((n, step));
            }
        }
        net.switched_shunts.push(SwitchedShunt {
            line: r.line,
            bus,
            id,
            mode: r.int_or(mode_at, "MODSW", 1)?,
            in_service: match stat_at {
                Some(k) => r.status(k, "STAT", 1)?,
                None => true,
            },
            v_high_pu: r.f64_or(vhi_at, "VSWHI", 1.0)?,
            v_low_pu: r.f64_or(vhi_at + 1, "VSWLO", 1.0)?,
            remote_bus: r.bus_or_none(rem_at, if v >= 35 { "SWREG" } else { "SWREM" }, net)?,
            rmpct: r.f64_or(rmpct_at, "RMPCT", 100.0)?,
            binit_mvar: r.f64_or(binit_at, "BINIT", 0.0)?,
            blocks,
        });
    }
    Ok(())
}

/// Zero-impedance lines, as PSS/E treats them: a non-transformer branch with |R + jX| at or below
/// THRSHZ (GENERAL record, 0.0001 pu by default; 0 turns this off) is a jumper. Jumpers move from
/// `Network::lines` to `Network::jumpers`, and the buses that in-service jumpers join become one
/// bus for the solution: every bus of a group looks up (`Network::bus_index`) the group's
/// representative (its swing bus, else a generator bus, else its first bus), so the equipment of
/// all of them connects there and all of them report its voltage. Charging and line shunts of a
/// jumper are left out (named in the warning).
fn merge_jumpers(net: &mut Network) {
    let thr = net.zero_impedance_threshold_pu;
    if thr <= 0.0 {
        return;
    }
    let (jumpers, lines): (Vec<Line>, Vec<Line>) = std::mem::take(&mut net.lines).into_iter().partition(|l| l.r_pu.hypot(l.x_pu) <= thr);
    net.lines = lines;
    if jumpers.is_empty() {
        return;
    }
    let n = net.buses.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut joined = 0;
    let mut dropped_shunts = 0;
    for j in jumpers.iter().filter(|j| j.in_service) {
        let (a, b) = (net.bus_index(j.from_bus).unwrap(), net.bus_index(j.to_bus).unwrap());
        if net.buses[a].kind == BusType::Isolated || net.buses[b].kind == BusType::Isolated {
            continue;
        }
        joined += 1;
        if j.b_pu != 0.0 || j.gi_pu != 0.0 || j.bi_pu != 0.0 || j.gj_pu != 0.0 || j.bj_pu != 0.0 {
            dropped_shunts += 1;
        }
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let rank = |k: BusType| match k {
        BusType::Swing => 0,
        BusType::Generator => 1,
        _ => 2,
    };
    let mut merged_text = Vec::new();
    let mut solution_buses = 0;
    for members in groups.values().filter(|m| m.len() > 1) {
        solution_buses += 1;
        let rep = *members.iter().min_by_key(|&&i| (rank(net.buses[i].kind), i)).unwrap();
        // A load bus representative of a group with a generator bus takes the generator role.
        let best = members.iter().map(|&i| rank(net.buses[i].kind)).min().unwrap();
        if best == 1 && net.buses[rep].kind == BusType::Load {
            net.buses[rep].kind = BusType::Generator;
        }
        let rep_number = net.buses[rep].number;
        let swings = members.iter().filter(|&&i| net.buses[i].kind == BusType::Swing).count();
        let mut names: Vec<String> = Vec::new();
        for &i in members.iter().filter(|&&i| i != rep) {
            net.merged_buses.push((net.buses[i].number, rep_number));
            names.push(net.buses[i].number.to_string());
        }
        let mut text = format!("{} into {rep_number}", names.join(", "));
        if swings > 1 {
            text.push_str(&format!(" ({swings} swing buses: bus {rep_number} keeps the angle reference)"));
        }
        merged_text.push(text);
    }
    net.index_buses();
    let shown: Vec<&String> = merged_text.iter().take(20).collect();
    let more = if merged_text.len() > 20 { format!(" and {} more group(s)", merged_text.len() - 20) } else { String::new() };
    let mut w = format!(
        "{}: {} zero-impedance line(s) (|Z| <= THRSHZ = {} pu; {joined} in service) taken as jumpers",
        net.source,
        jumpers.len(),
        thr
    );
    if solution_buses > 0 {
        w.push_str(&format!("; buses merged for the solution: {}{more}", shown.iter().map(|s| s.as_str()).collect::<Vec<_>>().join("; ")));
    }
    if dropped_shunts > 0 {
        w.push_str(&format!("; the charging and line shunts of {dropped_shunts} of them are left out"));
    }
    net.warnings.push(w);
    net.jumpers = jumpers;
}

// ---------------------------------------------------------------------------------------------
// Topology check

/// Islands of in-service buses without a swing bus are de-energised (their buses become isolated,
/// IDE = 4) with a warning that lists them, as PSS/E does; an island may hold several swing buses.
/// Only a case where no island has a swing bus is refused.
fn check_islands(net: &mut Network) -> Result<(), RawError> {
    let islands = crate::network::ybus::islands(net);
    let has_swing = |island: &Vec<usize>| island.iter().any(|&b| net.buses[b].kind == BusType::Swing);
    let (live, dead): (Vec<&Vec<usize>>, Vec<&Vec<usize>>) = islands.iter().partition(|i| has_swing(i));
    if live.is_empty() {
        if let Some(island) = dead.first() {
            let first = &net.buses[island[0]];
            return Err(RawError::NoSwingBus { file: net.source.clone(), bus: first.number, line: first.line, size: island.len() });
        }
        return Ok(());
    }
    if dead.is_empty() {
        return Ok(());
    }
    let mut listed = Vec::new();
    let mut count = 0;
    for island in &dead {
        let numbers: Vec<String> =
            island.iter().filter(|&&b| !net.buses[b].is_star_point).map(|&b| net.buses[b].number.to_string()).collect();
        count += island.len();
        if listed.len() < 20 {
            let stars = island.len() - numbers.len();
            let star_note = if stars > 0 { format!(" and {stars} three-winding star point(s)") } else { String::new() };
            listed.push(format!("buses {}{star_note}", numbers.join(", ")));
        }
    }
    for island in &dead {
        for &b in island.iter() {
            net.buses[b].kind = BusType::Isolated;
        }
    }
    let more = if dead.len() > 20 { format!("; and {} more island(s)", dead.len() - 20) } else { String::new() };
    net.warnings.push(format!(
        "{}: {} island(s) without a swing bus (IDE = 3) de-energised ({count} bus(es), taken as isolated): {}{more}",
        net.source,
        dead.len(),
        listed.join("; ")
    ));
    Ok(())
}

#[cfg(test)]
#[path = "raw_revision_tests.rs"]
mod revision_tests;

#[cfg(test)]
#[path = "raw_feature_tests.rs"]
mod feature_tests;

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(line: &str) -> Vec<Option<String>> {
        tokenize(line).into_iter().map(|f| f.text.map(String::from)).collect()
    }

    #[test]
    fn tokenizer_handles_quotes_commas_slashes_and_empty_fields() {
        assert_eq!(
            texts(" 101,'BUS, 1/A', 138.0,,3 / comment, with 'quote'"),
            vec![Some("101".into()), Some("BUS, 1/A".into()), Some("138.0".into()), None, Some("3".into())]
        );
        assert_eq!(texts("1 2  3"), vec![Some("1".into()), Some("2".into()), Some("3".into())]);
        assert_eq!(texts("0 / END OF BUS DATA"), vec![Some("0".into())]);
    }

    #[test]
    fn tokenizer_keeps_a_blank_first_field() {
        // A record may start with a blank (defaulted) field, e.g. a transformer winding line with
        // WINDV left out.
        assert_eq!(texts(",230.0,0"), vec![None, Some("230.0".into()), Some("0".into())]);
        assert_eq!(texts(" , ,3"), vec![None, None, Some("3".into())]);
        assert_eq!(texts("1,2,"), vec![Some("1".into()), Some("2".into())]);
        assert!(texts("   ").is_empty());
    }

    #[test]
    fn numbers_accept_fortran_exponents() {
        assert_eq!(parse_real("1.5D-2"), Some(0.015));
        assert_eq!(parse_int("3.0"), Some(3));
        assert_eq!(parse_int("3.5"), None);
        assert_eq!(parse_real("abc"), None);
    }

    const SMALL: &str = "0,   100.00, 33, 0, 0, 60.00     / header
title one
title two
   1,'ONE, A/B', 138.0,3,1,1,1,1.05,0.0,1.1,0.9,1.1,0.9
   2,'TWO', 138.0,1,1,1,1,1.00,-5.0,1.1,0.9,1.1,0.9
0 / END OF BUS DATA, BEGIN LOAD DATA
   2,'1 ',1,1,1,50.0,10.0,0,0,0,0,1,1,0
0 / END OF LOAD DATA
0 / END OF FIXED SHUNT DATA
   1,'1 ',50.0,0.0,99,-99,1.05,0,100,0,0.2,0,0,1,1,100,200,0,1,1
0 / END OF GENERATOR DATA
   1,2,'1 ',0.01,0.1,0.02,100,100,100,0,0,0,0,1,1,0,1,1
0 / END OF BRANCH DATA
0 / END OF TRANSFORMER DATA
Q
";

    #[test]
    fn reads_a_small_case_and_stops_at_q() {
        let net = parse_raw(SMALL, "small.raw").unwrap();
        assert_eq!(net.buses.len(), 2);
        assert_eq!(net.buses[0].name, "ONE, A/B");
        assert_eq!(net.loads[0].pl_mw, 50.0);
        assert_eq!(net.generators[0].vs_pu, 1.05);
        assert_eq!(net.lines[0].b_pu, 0.02);
    }

    fn err(text: &str) -> String {
        parse_raw(text, "bad.raw").unwrap_err().to_string()
    }

    #[test]
    fn bad_input_names_file_line_record_and_field() {
        let e = err(&SMALL.replace("0.01,0.1,0.02", "0.01,x.1,0.02"));
        assert!(e.contains("bad.raw:12") && e.contains("branch record") && e.contains("field X"), "{e}");
        let e = err(&SMALL.replace("   1,2,'1 '", "   1,7,'1 '"));
        assert!(e.contains("bad.raw:12") && e.contains("field J") && e.contains("bus 7"), "{e}");
        let e = err(&SMALL.replace("   2,'TWO'", "   1,'TWO'"));
        assert!(e.contains("bad.raw:5") && e.contains("defined twice") && e.contains("line 4"), "{e}");
        let e = err(&SMALL[..SMALL.find("0 / END OF LOAD").unwrap()]);
        assert!(e.contains("file ends inside the load section"), "{e}");
        let e = err(&SMALL.replace("138.0,3,", "138.0,1,"));
        assert!(e.contains("no swing bus"), "{e}");
        let e = err(&SMALL.replace(" 33, 0", " 29, 0"));
        assert!(e.contains("revision 29"), "{e}");
    }

    /// AREA, ZONE and OWNER are unsigned: a negative value is an error at its file, line and
    /// field (it used to wrap to 4294967295).
    #[test]
    fn negative_area_zone_owner_are_errors_not_wrapped_numbers() {
        let bus2 = "   2,'TWO', 138.0,1,1,1,1,";
        for (line, from, to, field) in [
            (5, bus2, "   2,'TWO', 138.0,1,-1,1,1,", "field AREA"),
            (5, bus2, "   2,'TWO', 138.0,1,1,-3,1,", "field ZONE"),
            (5, bus2, "   2,'TWO', 138.0,1,1,1,-2,", "field OWNER"),
            (5, bus2, "   2,'TWO', 138.0,1,4294967296,1,1,", "field AREA"),
            (7, "   2,'1 ',1,1,1,", "   2,'1 ',1,-1,1,", "field AREA"),
            (7, "   2,'1 ',1,1,1,", "   2,'1 ',1,1,-1,", "field ZONE"),
            (7, "50.0,10.0,0,0,0,0,1,1,0", "50.0,10.0,0,0,0,0,-1,1,0", "field OWNER"),
        ] {
            assert!(SMALL.contains(from), "{from}");
            let e = err(&SMALL.replacen(from, to, 1));
            assert!(e.contains(&format!("bad.raw:{line}")) && e.contains(field) && e.contains("non-negative integer"), "{to}: {e}");
        }
        let ok = parse_raw(&SMALL.replacen(bus2, "   2,'TWO', 138.0,1,4294967295,0,7,", 1), "ok.raw").unwrap();
        assert_eq!((ok.buses[1].area, ok.buses[1].zone, ok.buses[1].owner), (u32::MAX, 0, 7));
    }

    #[test]
    fn two_terminal_dc_line_is_read_and_bad_fields_are_named() {
        let dc = |line1: &str, conv: &str| {
            SMALL.replace(
                "0 / END OF TRANSFORMER DATA\nQ\n",
                &format!("0 / END OF TRANSFORMER DATA\n0 / END OF AREA\n{line1}\n{conv}\n{conv}\n0 / END OF 2TDC\nQ\n"),
            )
        };
        let conv = "1,2,45,5,0,10,138,0.5,1,1.1,0.9,0.00625,0,0,0,'1',0";
        let net = parse_raw(&dc("'DC1',1,5,50,250,0,0,0,'R',0,20,1", conv), "ok.raw").unwrap();
        let d = &net.two_terminal_dc[0];
        assert_eq!((d.name.as_str(), d.mdc, d.rdc_ohm, d.setvl, d.vschd_kv, d.meter), ("DC1", 1, 5.0, 50.0, 250.0, 'R'));
        assert_eq!((d.rectifier.bus, d.rectifier.bridges, d.rectifier.xc_ohm, d.rectifier.tr), (1, 2.0, 10.0, 0.5));
        assert!(net.unsupported_counts.is_empty());
        // The old 13-field garbage record names the field it cannot read.
        let e = err(&dc("'DC1',1,5,500,0,0,0,0,0,'I',0,20,0", "1,2,3,4,5,6,7,8,9,10,11,12,13"));
        assert!(e.contains("bad.raw:16") && e.contains("two-terminal DC line") && e.contains("DCVMIN"), "{e}");
        // A blocked line (MDC = 0) is read without checks on its converters.
        let net = parse_raw(&dc("'DC1',0,5,50,250,0,0,0,'R',0,20,1", "99,0,0,0,0,0,0,0,0,0,0,0,0,0,0,'1',0"), "ok.raw").unwrap();
        assert_eq!(net.two_terminal_dc[0].mdc, 0);
    }
}

/// Transformer, load and section-layout checks against the PSS/E v32/v33 RAW format, with
/// hand-computed expected values.
#[cfg(test)]
mod format_tests {
    use super::*;
    use crate::network::ybus::branch_admittances;
    use faer::c64;

    const TOL: f64 = 1e-12;

    fn close(a: f64, b: f64, what: &str) {
        assert!((a - b).abs() <= TOL * (1.0 + b.abs()), "{what}: {a} vs expected {b}");
    }

    /// A v33 case: bus 1 (230 kV, swing), 2 (115 kV), 3 (13.8 kV), 4 (230 kV), lines 1-2, 1-3,
    /// 1-4 (so every bus is connected whatever the transformers do), and `xfmr` as the
    /// transformer section.
    fn case(xfmr: &str) -> String {
        format!(
            "0,   100.00, 33, 0, 0, 60.00     / test
title one
title two
1,'HV',  230.0,3,1,1,1,1.00,0.0,1.1,0.9,1.1,0.9
2,'MV',  115.0,1,1,1,1,1.00,0.0,1.1,0.9,1.1,0.9
3,'LV',   13.8,1,1,1,1,1.00,0.0,1.1,0.9,1.1,0.9
4,'HV2', 230.0,1,1,1,1,1.00,0.0,1.1,0.9,1.1,0.9
0 / END OF BUS DATA, BEGIN LOAD DATA
4,'1 ',1,1,1,10.0,5.0,1.0,2.0,3.0,-20.0,1,1,0
0 / END OF LOAD DATA, BEGIN FIXED SHUNT DATA
0 / END OF FIXED SHUNT DATA, BEGIN GENERATOR DATA
1,'1 ',50.0,0.0,99,-99,1.0,0,100,0,0.2,0,0,1,1,100,200,0,1,1
0 / END OF GENERATOR DATA, BEGIN BRANCH DATA
1,2,'1 ',0.01,0.1,0.0,0,0,0,0,0,0,0,1,1,0,1,1
1,3,'1 ',0.01,0.1,0.0,0,0,0,0,0,0,0,1,1,0,1,1
1,4,'1 ',0.01,0.1,0.0,0,0,0,0,0,0,0,1,1,0,1,1
0 / END OF BRANCH DATA, BEGIN TRANSFORMER DATA
{xfmr}0 / END OF TRANSFORMER DATA, BEGIN AREA DATA
0 / END OF AREA DATA
0 / END OF TWO-TERMINAL DC DATA
0 / END OF VSC DC LINE DATA
0 / END OF IMPEDANCE CORRECTION DATA
0 / END OF MULTI-TERMINAL DC DATA
0 / END OF MULTI-SECTION LINE DATA
0 / END OF ZONE DATA
0 / END OF INTER-AREA TRANSFER DATA
0 / END OF OWNER DATA
0 / END OF FACTS DEVICE DATA
0 / END OF SWITCHED SHUNT DATA
0 / END OF GNE DEVICE DATA
0 / END OF INDUCTION MACHINE DATA
Q
"
        )
    }

    fn parse(text: &str) -> Network {
        parse_raw(text, "t.raw").unwrap_or_else(|e| panic!("{e}"))
    }

    /// Winding line (3rd–5th record) with WINDV, NOMV and ANG; the rest default-like.
    fn winding(windv: &str, nomv: &str, ang: &str) -> String {
        format!("{windv},{nomv},{ang},100,100,100,0,0,1.1,0.9,1.1,0.9,33,0,0.0,0.0,0.0\n")
    }

    /// Three-winding record 1-2-3 with the given codes, MAG1/MAG2, STAT and line 2.
    fn three_winding(cw: u8, cz: u8, cm: u8, mag: &str, stat: u8, line2: &str, windings: [&str; 3]) -> String {
        format!("1,2,3,'1 ',{cw},{cz},{cm},{mag},2,'T3W',{stat},1,1.0\n{line2}\n{}{}{}", windings[0], windings[1], windings[2])
    }

    const Z_PAIRS: &str = "0.01,0.10,100.0,0.02,0.20,100.0,0.015,0.12,100.0,1.02,-3.5";

    fn plain_windings() -> [String; 3] {
        [winding("1.0", "0.0", "0.0"), winding("1.0", "0.0", "0.0"), winding("1.0", "0.0", "0.0")]
    }

    fn star_case(stat: u8) -> Network {
        let w = plain_windings();
        parse(&case(&three_winding(1, 1, 1, "0.001,-0.002", stat, Z_PAIRS, [&w[0], &w[1], &w[2]])))
    }

    #[test]
    fn three_winding_transformer_becomes_a_star_with_the_star_equivalent_impedances() {
        let net = star_case(1);
        assert_eq!(net.three_winding_count, 1);
        // Z12 = 0.01 + j0.10, Z23 = 0.02 + j0.20, Z31 = 0.015 + j0.12 (CZ = 1, system base):
        // Z1 = (Z12 + Z31 - Z23)/2 = 0.0025 + j0.01
        // Z2 = (Z12 + Z23 - Z31)/2 = 0.0075 + j0.09
        // Z3 = (Z23 + Z31 - Z12)/2 = 0.0125 + j0.11
        let expected = [(1u32, 0.0025, 0.01), (2, 0.0075, 0.09), (3, 0.0125, 0.11)];
        assert_eq!(net.transformers.len(), 3);
        let star = net.buses.iter().find(|b| b.is_star_point).expect("a star-point bus");
        assert_eq!(net.buses.iter().filter(|b| b.is_star_point).count(), 1);
        assert!(star.number > 999_999, "star number {} must not collide with RAW buses", star.number);
        assert_eq!(star.kind, BusType::Load);
        close(star.vm, 1.02, "VMSTAR");
        close(star.va_deg, -3.5, "ANSTAR");
        assert_eq!(net.raw_buses().count(), 4);
        for (t, (bus, r, x)) in net.transformers.iter().zip(expected) {
            assert_eq!(t.w1.bus, bus);
            assert_eq!(t.w2.bus, star.number);
            close(t.r_pu, r, "star R");
            close(t.x_pu, x, "star X");
            close(t.w1.ratio, 1.0, "ratio");
            close(t.w2.ratio, 1.0, "star-side ratio");
            assert!(t.in_service);
            assert!(t.three_winding_of.is_some());
        }
        // Magnetising admittance on winding 1 only (at bus I), CM = 1: taken as given.
        close(net.transformers[0].g_mag_pu, 0.001, "G");
        close(net.transformers[0].b_mag_pu, -0.002, "B");
        for t in &net.transformers[1..] {
            assert_eq!((t.g_mag_pu, t.b_mag_pu), (0.0, 0.0));
        }
    }

    #[test]
    fn three_winding_stat_codes() {
        // STAT: 0 all out, 1 all in, 2 only winding 2 out, 3 only winding 3 out, 4 only winding 1 out.
        for (stat, expected) in [(1u8, [true, true, true]), (2, [true, false, true]), (3, [true, true, false]), (4, [false, true, true])] {
            let net = star_case(stat);
            let got: Vec<bool> = net.transformers.iter().map(|t| t.in_service).collect();
            assert_eq!(got, expected, "STAT = {stat}");
        }
    }

    #[test]
    fn out_of_service_three_winding_transformer_leaves_an_isolated_star_point() {
        // With every winding out the star point has no branch; it must not count as an island
        // without a swing bus.
        let net = star_case(0);
        assert!(net.transformers.iter().all(|t| !t.in_service));
        let star = net.buses.iter().find(|b| b.is_star_point).unwrap();
        assert_eq!(star.kind, BusType::Isolated);
    }

    #[test]
    fn three_winding_cz2_uses_each_pair_base() {
        // SBASE1-2 = 50, SBASE2-3 = 200, SBASE3-1 = 100 MVA on a 100 MVA system:
        // Z12 = (0.01 + j0.10)·100/50 = 0.02 + j0.20, Z23 = (0.02 + j0.20)·100/200 = 0.01 + j0.10,
        // Z31 = 0.015 + j0.12. Star: Z1 = (0.02 + 0.015 - 0.01)/2 + j(0.20 + 0.12 - 0.10)/2 = 0.0125 + j0.11,
        // Z2 = (0.02 + 0.01 - 0.015)/2 + j(0.20 + 0.10 - 0.12)/2 = 0.0075 + j0.09,
        // Z3 = (0.01 + 0.015 - 0.02)/2 + j(0.10 + 0.12 - 0.20)/2 = 0.0025 + j0.01.
        let w = plain_windings();
        let line2 = "0.01,0.10,50.0,0.02,0.20,200.0,0.015,0.12,100.0,1.0,0.0";
        let net = parse(&case(&three_winding(1, 2, 1, "0,0", 1, line2, [&w[0], &w[1], &w[2]])));
        for (t, (r, x)) in net.transformers.iter().zip([(0.0125, 0.11), (0.0075, 0.09), (0.0025, 0.01)]) {
            close(t.r_pu, r, "R");
            close(t.x_pu, x, "X");
        }
    }

    #[test]
    fn three_winding_cw2_ratios_and_phase_shift() {
        // CW = 2: WINDVn in kV on buses of 230, 115 and 13.8 kV; ANG1 = 30°.
        let net = parse(&case(&three_winding(
            2,
            1,
            1,
            "0,0",
            1,
            Z_PAIRS,
            [&winding("241.5", "230.0", "30.0"), &winding("112.7", "115.0", "0.0"), &winding("13.8", "13.8", "0.0")],
        )));
        close(net.transformers[0].w1.ratio, 241.5 / 230.0, "winding 1 ratio");
        close(net.transformers[0].w1.ratio, 1.05, "winding 1 ratio = 1.05");
        close(net.transformers[1].w1.ratio, 0.98, "winding 2 ratio = 112.7/115");
        close(net.transformers[2].w1.ratio, 1.0, "winding 3 ratio");
        close(net.transformers[0].w1.angle_deg, 30.0, "ANG1");
    }

    /// Two-winding record 1-4 with the given codes, MAG1/MAG2, line 2 and windings.
    fn two_winding(cw: u8, cz: u8, cm: u8, mag: &str, line2: &str, w1: &str, w2: &str) -> String {
        format!("1,4,0,'1 ',{cw},{cz},{cm},{mag},2,'T2W',1,1,1.0\n{line2}\n{w1}{w2}\n")
    }

    fn single(text: String) -> Transformer {
        let net = parse(&case(&text));
        assert_eq!(net.transformers.len(), 1);
        assert_eq!(net.three_winding_count, 0);
        assert!(!net.buses.iter().any(|b| b.is_star_point));
        net.transformers[0].clone()
    }

    #[test]
    fn two_winding_cw2_winding_voltages_in_kv() {
        // Bus 1 and bus 4 are 230 kV. WINDV1 = 241.5 kV -> 1.05; WINDV2 = 218.5 kV -> 0.95.
        let t = single(two_winding(2, 1, 1, "0,0", "0.0,0.1,100", &winding("241.5", "230", "0"), "218.5,230"));
        close(t.w1.ratio, 1.05, "WINDV1");
        close(t.w2.ratio, 0.95, "WINDV2");
        // A blank WINDV with CW = 2 is the bus base voltage: ratio 1 (not 1 kV / 230 kV).
        let t = single(two_winding(2, 1, 1, "0,0", "0.0,0.1,100", &winding("", "230", "0"), ",230"));
        close(t.w1.ratio, 1.0, "blank WINDV1");
        close(t.w2.ratio, 1.0, "blank WINDV2");
    }

    #[test]
    fn two_winding_cw3_ratio_in_pu_of_nomv() {
        // CW = 3: WINDV1 = 1.05 pu of NOMV1 = 220 kV on a 230 kV bus -> 1.05·220/230;
        // NOMV2 = 0 means the bus base voltage, so WINDV2 = 0.98 stays 0.98.
        let t = single(two_winding(3, 1, 1, "0,0", "0.0,0.1,100", &winding("1.05", "220", "0"), "0.98,0"));
        close(t.w1.ratio, 1.05 * 220.0 / 230.0, "WINDV1");
        close(t.w2.ratio, 0.98, "WINDV2");
    }

    #[test]
    fn two_winding_cz2_and_cz3() {
        // CZ = 2: 0.005 + j0.05 pu on SBASE1-2 = 50 MVA is 0.01 + j0.10 pu on 100 MVA (the
        // per-unit impedance doubles when the base MVA doubles).
        let w1 = winding("1.0", "0", "0");
        let t = single(two_winding(1, 2, 1, "0,0", "0.005,0.05,50", &w1, "1.0,0"));
        close(t.r_pu, 0.01, "R (CZ = 2)");
        close(t.x_pu, 0.10, "X (CZ = 2)");
        // CZ = 3: load loss 250 kW and |Z| = 0.1 pu on 50 MVA: R = 0.25 MW / 50 MVA = 0.005 pu,
        // X = sqrt(0.1² - 0.005²) = sqrt(0.009975) pu on 50 MVA; on 100 MVA both double.
        let t = single(two_winding(1, 3, 1, "0,0", "250000.0,0.1,50", &w1, "1.0,0"));
        close(t.r_pu, 0.01, "R (CZ = 3)");
        close(t.x_pu, 2.0 * 0.009975f64.sqrt(), "X (CZ = 3)");
    }

    #[test]
    fn two_winding_cz2_and_cz3_on_a_nominal_voltage_off_the_bus_base() {
        // CZ = 2 with NOMV1 = 220 kV on a 230 kV bus: 0.005 + j0.05 pu on (50 MVA, 220 kV) is
        // that times 100/50 · (220/230)² on (100 MVA, 230 kV).
        let f = 2.0 * (220.0f64 / 230.0).powi(2);
        let w1 = winding("1.0", "220", "0");
        let t = single(two_winding(1, 2, 1, "0,0", "0.005,0.05,50", &w1, "1.0,0"));
        close(t.r_pu, 0.005 * f, "R (CZ = 2, NOMV1 220 kV)");
        close(t.x_pu, 0.05 * f, "X (CZ = 2, NOMV1 220 kV)");
        let t = single(two_winding(1, 3, 1, "0,0", "250000.0,0.1,50", &w1, "1.0,0"));
        close(t.r_pu, 0.005 * f, "R (CZ = 3, NOMV1 220 kV)");
        close(t.x_pu, 0.009975f64.sqrt() * f, "X (CZ = 3, NOMV1 220 kV)");
        // CZ = 1 is on the system base already: NOMV1 does not change it.
        let t = single(two_winding(1, 1, 1, "0,0", "0.005,0.05,100", &w1, "1.0,0"));
        close(t.x_pu, 0.05, "X (CZ = 1)");
    }

    #[test]
    fn two_winding_cm2_no_load_loss_and_exciting_current() {
        // CM = 2: MAG1 = 100 kW no-load loss, MAG2 = 0.005 pu exciting current on SBASE1-2 = 50
        // MVA at NOMV1. With NOMV1 = 0 (= bus base 230 kV): G = 0.1 MW / 100 MVA = 0.001 pu,
        // |Y| = 0.005·50/100 = 0.0025 pu, B = -sqrt(0.0025² - 0.001²) = -sqrt(5.25e-6).
        let t = single(two_winding(1, 1, 2, "100000.0,0.005", "0.0,0.1,50", &winding("1.0", "0", "0"), "1.0,0"));
        close(t.g_mag_pu, 0.001, "G");
        close(t.b_mag_pu, -(5.25e-6f64).sqrt(), "B");
        // NOMV1 = 220 kV on the 230 kV bus: the admittance in pu of the bus base voltage scales
        // by (230/220)².
        let t = single(two_winding(1, 1, 2, "100000.0,0.005", "0.0,0.1,50", &winding("1.0", "220", "0"), "1.0,0"));
        let k = (230.0f64 / 220.0).powi(2);
        close(t.g_mag_pu, 0.001 * k, "G at NOMV1 = 220");
        close(t.b_mag_pu, -(5.25e-6f64).sqrt() * k, "B at NOMV1 = 220");
    }

    #[test]
    fn phase_shift_sign_follows_psse() {
        // PSS/E: "ANG1 is positive when the winding one bus voltage leads the winding two bus
        // voltage". With bus 4 open-circuited (I_t = 0), ytf·V1 + ytt·V4 = 0 gives
        // V1/V4 = -ytt/ytf, which must be 1.05∠+30° for WINDV1 = 1.05, ANG1 = 30°.
        let net = parse(&case(&two_winding(1, 1, 1, "0,0", "0.0,0.1,100", &winding("1.05", "0", "30.0"), "1.0,0")));
        let (f, t) = (net.bus_index(1).unwrap(), net.bus_index(4).unwrap());
        // Lines come first in the branch list, transformers after them: take the last 1-4 block.
        let b = branch_admittances(&net).into_iter().rfind(|b| (b.from, b.to) == (f, t)).expect("the transformer block");
        let ratio: c64 = -b.ytt / b.ytf;
        close(ratio.norm(), 1.05, "|V1/V4|");
        close(ratio.arg().to_degrees(), 30.0, "angle of V1/V4");
        // The magnetising admittance sits at bus I on the bus side of the tap (pu of bus I's base).
        let mut net = net;
        net.transformers[0].b_mag_pu = -0.5;
        let b2 = branch_admittances(&net).into_iter().rfind(|b| (b.from, b.to) == (f, t)).unwrap();
        close((b2.yff - b.yff).im, -0.5, "magnetising B at bus I");
        close((b2.ytt - b.ytt).norm(), 0.0, "nothing at bus J");
    }

    #[test]
    fn load_yq_sign_follows_psse() {
        // The load at bus 4: PL 10, QL 5, IP 1, IQ 2, YP 3, YQ -20 ("YQ is a negative quantity for
        // an inductive load"): an inductive 20 Mvar constant-admittance load that draws Mvar.
        let net = star_case(1);
        let l = &net.loads[0];
        assert_eq!((l.pl_mw, l.ql_mvar, l.ip_mw, l.iq_mvar, l.yp_mw), (10.0, 5.0, 1.0, 2.0, 3.0));
        close(l.yq_mvar, 20.0, "yq_mvar (positive = draws Mvar)");
    }

    #[test]
    fn generator_fields_in_psse_order() {
        // I, ID, PG, QG, QT, QB, VS, IREG, MBASE, ZR, ZX, RT, XT, GTAP, STAT, RMPCT, PT, PB,
        // O1, F1, O2, F2, O3, F3, O4, F4, WMOD, WPF
        let text = case("").replace(
            "1,'1 ',50.0,0.0,99,-99,1.0,0,100,0,0.2,0,0,1,1,100,200,0,1,1\n",
            "1,'G1',50.0,7.0,99,-98,1.02,4,120,0.01,0.2,0.003,0.04,1.025,1,60,200,10,1,1,0,1,0,1,0,1,1,0.9\n",
        );
        let g = &parse(&text).generators[0];
        assert_eq!((g.bus, g.id.as_str()), (1, "G1"));
        assert_eq!((g.pg_mw, g.qg_mvar, g.qmax_mvar, g.qmin_mvar, g.vs_pu, g.ireg), (50.0, 7.0, 99.0, -98.0, 1.02, 4));
        assert_eq!((g.mbase_mva, g.zr_pu, g.zx_pu, g.rt_pu, g.xt_pu, g.gtap), (120.0, 0.01, 0.2, 0.003, 0.04, 1.025));
        assert!(g.in_service);
        assert_eq!((g.rmpct, g.pmax_mw, g.pmin_mw, g.wmod, g.wpf), (60.0, 200.0, 10.0, 1, 0.9));
    }

    #[test]
    fn switched_shunt_fields_v33() {
        // I, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT, N1, B1, N2, B2
        let text = case("")
            .replace("0 / END OF SWITCHED SHUNT DATA", "4,1,0,1,1.05,0.95,2,80.0,'',35.0,2,15.0,1,-10.0\n0 / END OF SWITCHED SHUNT DATA");
        let s = &parse(&text).switched_shunts[0];
        assert_eq!((s.bus, s.mode, s.in_service, s.remote_bus), (4, 1, true, 2));
        assert_eq!((s.v_high_pu, s.v_low_pu, s.rmpct, s.binit_mvar), (1.05, 0.95, 80.0, 35.0));
        assert_eq!(s.blocks, vec![(2, 15.0), (1, -10.0)]);
    }

    /// The same network written as a v32 file: 9-field bus records, no CNXA1 on transformer line
    /// 3, and no induction machine section (GNE is the last section before Q).
    #[test]
    fn reads_a_v32_file() {
        let w = winding("1.0", "0.0", "0.0");
        let w_v32 = w.trim_end().rsplit_once(',').unwrap().0.to_string() + "\n";
        let mut text = case(&three_winding(1, 1, 1, "0,0", 1, Z_PAIRS, [&w_v32, &w_v32, &w_v32]))
            .replace(", 33, 0, 0, 60.00", ", 32, 0, 0, 60.00")
            .replace(",1.1,0.9,1.1,0.9\n", "\n")
            .replace("0 / END OF INDUCTION MACHINE DATA\n", "");
        text = text.replace("0 / END OF SWITCHED SHUNT DATA", "4,1,0,1,1.05,0.95,0,100.0,'',12.5,1,12.5\n0 / END OF SWITCHED SHUNT DATA");
        let net = parse(&text);
        assert_eq!(net.version, 32);
        assert_eq!(net.raw_buses().count(), 4);
        assert_eq!(net.three_winding_count, 1);
        close(net.transformers[1].x_pu, 0.09, "star X2");
        assert_eq!(net.switched_shunts[0].binit_mvar, 12.5);
        assert_eq!(net.switched_shunts[0].blocks, vec![(1, 12.5)]);
    }

    #[test]
    fn v32_file_written_with_an_induction_machine_terminator_is_accepted() {
        // Some writers emit every v33 terminator also for REV = 32; the extra section is ignored.
        let text = case("").replace(", 33, 0, 0, 60.00", ", 32, 0, 0, 60.00");
        assert_eq!(parse(&text).version, 32);
    }

    #[test]
    fn v33_file_may_end_with_q_before_the_last_sections() {
        let text = case("");
        let cut = text.find("0 / END OF SWITCHED SHUNT DATA").unwrap();
        let net = parse(&format!("{}Q\n", &text[..cut]));
        assert!(net.switched_shunts.is_empty());
    }

    #[test]
    fn in_service_induction_machine_is_refused_in_v33() {
        let text = case("")
            .replace("0 / END OF INDUCTION MACHINE DATA", "4,'1 ',1,1,1,1,1,1,1,1,100,13.8,1,5.0\n0 / END OF INDUCTION MACHINE DATA");
        let e = parse_raw(&text, "t.raw").unwrap_err().to_string();
        assert!(e.contains("induction machine") && e.contains("not supported"), "{e}");
    }

    #[test]
    fn three_winding_impedance_correction_scales_the_winding_star_impedance() {
        // Winding 2 (WINDV2 = 1.05) names table 3: (0.9, 1.2), (1.1, 1.0), so F(1.05) = 1.2 -
        // 0.2·0.75 = 1.05 and its star impedance 0.0075 + j0.09 becomes 0.007875 + j0.0945;
        // windings 1 and 3 keep 0.0025 + j0.01 and 0.0125 + j0.11.
        let w = plain_windings();
        let w2 = "1.05,0.0,0.0,100,100,100,0,0,1.1,0.9,1.1,0.9,33,3,0.0,0.0,0.0\n";
        let text = case(&three_winding(1, 1, 1, "0,0", 1, Z_PAIRS, [&w[0], w2, &w[2]]))
            .replace("0 / END OF IMPEDANCE CORRECTION DATA", "3, 0.9, 1.2, 1.1, 1.0\n0 / END OF IMPEDANCE CORRECTION DATA");
        let net = parse(&text);
        close(net.transformers[1].r_pu, 0.007875, "R2");
        close(net.transformers[1].x_pu, 0.0945, "X2");
        close(net.transformers[0].x_pu, 0.01, "X1");
        close(net.transformers[2].x_pu, 0.11, "X3");
    }
}
