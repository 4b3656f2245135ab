//! PSS/E DYR (dynamic data) reader.
//!
//! A DYR file is a sequence of free-format records `IBUS 'MODEL' ID ICON... CON... /`:
//!
//! * values are separated by blanks and/or commas, and a record may span any number of lines;
//! * the record ends at `/`. Several records may share a line; whatever follows a `/` on the
//!   same line and does not start a new record (`integer 'NAME' ...`) is a comment;
//! * the model name is normally quoted (`'GENROU'`), a bare name is accepted too; the machine id
//!   may be quoted (`'1 '`) or bare (`1`) and is normalised with [`network::normalize_id`];
//! * numbers may be written `1`, `1.`, `.5`, `1E-3` or with a Fortran exponent `1.0D-3`;
//! * blank lines and lines that start with `//` or `@!` are comments.
//!
//! Model names are looked up in [`crate::models::REGISTRY`] (case-insensitive). A record of a
//! model outside the registry is an error, or, with [`DyrOptions::skip_unknown_models`], is kept
//! in [`DyrData::skipped`] so it can be reported.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use crate::models::governor::{DegovPowerWorld, DegovReading};
use crate::models::{self, GovernorParams, ModelEntry, ModelFamily, ModelParams, ParamError};
use crate::network::{self, Network};

/// How to read a DYR file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DyrOptions {
    /// Keep records of models outside the registry in [`DyrData::skipped`] instead of failing.
    pub skip_unknown_models: bool,
    /// Which tool's equations a DEGOV record gets: PSS/E's (the default) or PowerWorld
    /// Simulator's, where K is the reciprocal of droop ([`models::governor::DegovPowerWorld`];
    /// docs/models.md#degov).
    pub degov: DegovReading,
}

/// One parsed DYR record.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DynamicRecord {
    /// Line (1-based) where the record starts.
    pub line: usize,
    pub bus: u32,
    /// Machine id, normalised (no quotes or blanks, upper case).
    pub machine_id: String,
    pub model: ModelParams,
    /// Which file of a merged set the record comes from: 0 is [`DyrData::source`], k > 0 is
    /// `DyrData::more_sources[k - 1]` (see [`DyrData::append`]).
    #[serde(skip)]
    pub file: usize,
}

/// A record of a model this crate does not have (only with `skip_unknown_models`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SkippedRecord {
    pub line: usize,
    pub bus: u32,
    pub machine_id: String,
    /// The model name as written in the file (without quotes).
    pub model_name: String,
    /// Which file of a merged set the record comes from (as [`DynamicRecord::file`]).
    #[serde(skip)]
    pub file: usize,
}

/// The content of a DYR file.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct DyrData {
    /// File the data was read from (for messages).
    pub source: String,
    pub records: Vec<DynamicRecord>,
    pub skipped: Vec<SkippedRecord>,
    /// Files appended after the first one (`gridsim simulate --dyr A --dyr B`), in order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub more_sources: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum DyrError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}:{line}: {model} at bus {bus} id {id}: bad number '{text}' for {field}")]
    BadNumber { file: String, line: usize, model: &'static str, bus: u32, id: String, field: &'static str, text: String },
    #[error("{file}:{line}: {model} at bus {bus} id {id}: ICON {field} must be an integer, found '{text}'")]
    NonIntegerIcon { file: String, line: usize, model: &'static str, bus: u32, id: String, field: &'static str, text: String },
    /// A value the model cannot run with ([`crate::models::CheckParams`]); `line` is the line the
    /// value is on.
    #[error("{file}:{line}: {model} at bus {bus} id {id}: {field} = {text} {rule}")]
    InvalidParameter {
        file: String,
        line: usize,
        model: &'static str,
        bus: u32,
        id: String,
        field: &'static str,
        text: String,
        rule: String,
    },
    #[error("{file}:{line}: {model} at bus {bus} id {id}: expected {expected} values ({icons} ICONs + {cons} CONs), found {found}")]
    WrongValueCount {
        file: String,
        line: usize,
        model: &'static str,
        bus: u32,
        id: String,
        expected: usize,
        icons: usize,
        cons: usize,
        found: usize,
    },
    #[error("{file}:{line}: unknown dynamic model '{model}' at bus {bus} id {id} (not in gridsim's model registry{})", did_you_mean(.suggestion))]
    UnknownModel {
        file: String,
        line: usize,
        model: String,
        bus: u32,
        id: String,
        /// The nearest registry name, if the model looks like a typo of one.
        suggestion: Option<&'static str>,
    },
    #[error("{file}:{line}: record '{record}' is not terminated by '/' ({until})")]
    UnterminatedRecord { file: String, line: usize, record: String, until: String },
    #[error("{file}:{line}: bad bus number '{text}' (expected a positive integer)")]
    BadBusNumber { file: String, line: usize, text: String },
    #[error("{file}:{line}: {message}")]
    Syntax { file: String, line: usize, message: String },
    #[error("{file}:{line}: {model} at bus {bus} id {id}: no such generator in {raw}")]
    UnknownMachine { file: String, line: usize, model: &'static str, bus: u32, id: String, raw: String },
    #[error("{file}:{line}: {model} at bus {bus} id {id}: the machine already has {family} model {first_model} ({})", first_at(.first_file, *.first_line))]
    DuplicateModel {
        file: String,
        line: usize,
        model: &'static str,
        bus: u32,
        id: String,
        family: ModelFamily,
        first_model: &'static str,
        first_line: usize,
        /// The first record's file when it is another file of a merged set (`--dyr A --dyr B`).
        first_file: Option<String>,
    },
}

impl DyrData {
    /// The file a record of this (possibly merged) set was read from.
    pub fn file_of(&self, file: usize) -> &str {
        match file {
            0 => &self.source,
            k => self.more_sources.get(k - 1).map_or(self.source.as_str(), String::as_str),
        }
    }

    /// `file:line` of a record, for messages.
    pub fn location(&self, r: &DynamicRecord) -> String {
        format!("{}:{}", self.file_of(r.file), r.line)
    }

    /// Adds the records of another file after this one's (several DYR files for one case: later
    /// records add to earlier ones). A model given twice for the same unit and slot is reported
    /// by [`DyrData::check_against`], naming both files and lines.
    pub fn append(&mut self, other: DyrData) {
        let base = 1 + self.more_sources.len();
        self.more_sources.push(other.source);
        self.more_sources.extend(other.more_sources);
        self.records.extend(other.records.into_iter().map(|r| DynamicRecord { file: base + r.file, ..r }));
        self.skipped.extend(other.skipped.into_iter().map(|r| SkippedRecord { file: base + r.file, ..r }));
    }

    /// Number of records per model name (registry names, e.g. `"GENROU"`).
    pub fn model_counts(&self) -> BTreeMap<String, usize> {
        let mut counts = BTreeMap::new();
        for r in &self.records {
            *counts.entry(r.model.model_name().to_string()).or_insert(0) += 1;
        }
        counts
    }

    /// Number of skipped records per model name (upper case).
    pub fn skipped_counts(&self) -> BTreeMap<String, usize> {
        let mut counts = BTreeMap::new();
        for r in &self.skipped {
            *counts.entry(r.model_name.to_ascii_uppercase()).or_insert(0) += 1;
        }
        counts
    }

    /// Checks that every record names a generator (bus, id) of `net` and that no machine has two
    /// models of the same family.
    pub fn check_against(&self, net: &Network) -> Result<(), DyrError> {
        let mut first: HashMap<(u32, &str, ModelFamily), &DynamicRecord> = HashMap::new();
        for r in &self.records {
            let model = r.model.model_name();
            if net.generator_index(r.bus, &r.machine_id).is_none() {
                return Err(DyrError::UnknownMachine {
                    file: self.file_of(r.file).to_string(),
                    line: r.line,
                    model,
                    bus: r.bus,
                    id: r.machine_id.clone(),
                    raw: if net.source.is_empty() { "the network".to_string() } else { net.source.clone() },
                });
            }
            let family = r.model.family();
            if let Some(f) = first.get(&(r.bus, r.machine_id.as_str(), family)) {
                return Err(DyrError::DuplicateModel {
                    file: self.file_of(r.file).to_string(),
                    line: r.line,
                    model,
                    bus: r.bus,
                    id: r.machine_id.clone(),
                    family,
                    first_model: f.model.model_name(),
                    first_line: f.line,
                    first_file: (f.file != r.file).then(|| self.file_of(f.file).to_string()),
                });
            }
            first.insert((r.bus, r.machine_id.as_str(), family), r);
        }
        Ok(())
    }
}

/// Where the first of two duplicate records is: `line N` in the same file, `FILE:N` in another.
fn first_at(file: &Option<String>, line: usize) -> String {
    match file {
        Some(f) => format!("{f}:{line}"),
        None => format!("line {line}"),
    }
}

fn did_you_mean(suggestion: &Option<&'static str>) -> String {
    suggestion.map(|s| format!("; did you mean '{s}'?")).unwrap_or_default()
}

/// Reads a DYR file. Messages name the file by its path as given.
pub fn read_dyr(path: &Path, opts: &DyrOptions) -> Result<DyrData, DyrError> {
    let source = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| DyrError::Io { file: path.display().to_string(), source: e })?;
    parse_dyr(&String::from_utf8_lossy(&bytes), &source, opts)
}

/// Parses DYR text; `source` names the file in messages.
pub fn parse_dyr(text: &str, source: &str, opts: &DyrOptions) -> Result<DyrData, DyrError> {
    let tokens = tokenize(text, source)?;
    let mut data = DyrData { source: source.to_string(), ..DyrData::default() };
    let mut record: Vec<Token> = Vec::new();
    for tok in tokens {
        if tok.kind == Kind::Slash {
            if !record.is_empty() {
                parse_record(&record, source, opts, &mut data)?;
                record.clear();
            }
        } else {
            record.push(tok);
        }
    }
    if let Some(t) = record.first() {
        return Err(DyrError::UnterminatedRecord {
            file: source.to_string(),
            line: t.line,
            record: head(&record),
            until: "the file ends first".to_string(),
        });
    }
    Ok(data)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A bare word or number.
    Word,
    /// A quoted string (text without the quotes).
    Quoted,
    /// The record terminator `/`.
    Slash,
}

#[derive(Debug, Clone, Copy)]
struct Token<'a> {
    kind: Kind,
    text: &'a str,
    line: usize,
}

fn tokenize<'a>(text: &'a str, file: &str) -> Result<Vec<Token<'a>>, DyrError> {
    let mut out = Vec::new();
    for (k, line_text) in text.lines().enumerate() {
        let line = k + 1;
        let trimmed = line_text.trim_start();
        if trimmed.starts_with("//") || trimmed.starts_with("@!") {
            continue;
        }
        let first_on_line = out.len();
        let bytes = line_text.as_bytes();
        let mut i = 0;
        // Every index where the text is cut is at an ASCII delimiter or the end, so slices stay
        // on character boundaries.
        while i < bytes.len() {
            let c = bytes[i];
            if c.is_ascii_whitespace() || c == b',' {
                i += 1;
            } else if c == b'/' {
                out.push(Token { kind: Kind::Slash, text: "/", line });
                i += 1;
            } else if c == b'\'' || c == b'"' {
                let Some(len) = line_text[i + 1..].find(c as char) else {
                    return Err(DyrError::Syntax {
                        file: file.to_string(),
                        line,
                        message: format!("unterminated quoted string {}", &line_text[i..]),
                    });
                };
                out.push(Token { kind: Kind::Quoted, text: &line_text[i + 1..i + 1 + len], line });
                i += len + 2;
            } else {
                let start = i;
                while i < bytes.len() && !(bytes[i].is_ascii_whitespace() || matches!(bytes[i], b',' | b'/' | b'\'' | b'"')) {
                    i += 1;
                }
                out.push(Token { kind: Kind::Word, text: &line_text[start..i], line });
            }
        }
        drop_comment_after_slash(&mut out, first_on_line);
    }
    Ok(out)
}

/// Removes what follows a `/` on the current line (tokens from `first_on_line`) unless it starts a
/// new record.
fn drop_comment_after_slash(tokens: &mut Vec<Token>, first_on_line: usize) {
    let mut i = first_on_line;
    while i < tokens.len() {
        if tokens[i].kind == Kind::Slash && i + 1 < tokens.len() && !starts_record(&tokens[i + 1..]) {
            tokens.truncate(i + 1);
            return;
        }
        i += 1;
    }
}

/// `integer 'NAME'` or `integer NAME` (a bare name starting with a letter).
fn starts_record(tokens: &[Token]) -> bool {
    match tokens {
        [bus, model, ..] => {
            bus.kind == Kind::Word
                && !bus.text.is_empty()
                && bus.text.bytes().all(|b| b.is_ascii_digit())
                && match model.kind {
                    Kind::Quoted => true,
                    Kind::Word => model.text.bytes().next().is_some_and(|b| b.is_ascii_alphabetic()),
                    Kind::Slash => false,
                }
        }
        _ => false,
    }
}

/// The first tokens of a record, for messages.
fn head(record: &[Token]) -> String {
    let shown: Vec<String> =
        record.iter().take(3).map(|t| if t.kind == Kind::Quoted { format!("'{}'", t.text) } else { t.text.to_string() }).collect();
    let more = if record.len() > 3 { " ..." } else { "" };
    format!("{}{more}", shown.join(" "))
}

fn parse_record(record: &[Token], file: &str, opts: &DyrOptions, data: &mut DyrData) -> Result<(), DyrError> {
    let line = record[0].line;
    let syntax = |message: String| DyrError::Syntax { file: file.to_string(), line, message };
    let [bus_tok, model_tok, id_tok, values @ ..] = record else {
        return Err(syntax(format!("record '{}' ends before its model name and machine id", head(record))));
    };
    let bus: u32 =
        bus_tok.text.trim().parse().map_err(|_| DyrError::BadBusNumber { file: file.to_string(), line, text: bus_tok.text.to_string() })?;
    let model_name = model_tok.text.trim();
    let machine_id = network::normalize_id(id_tok.text);
    if model_name.is_empty() {
        return Err(syntax(format!("record '{}' has an empty model name", head(record))));
    }

    let Some(entry) = models::lookup(model_name) else {
        if opts.skip_unknown_models {
            check_swallowed_record(record, file)?;
            data.skipped.push(SkippedRecord { line, bus, machine_id, model_name: model_name.to_string(), file: 0 });
            return Ok(());
        }
        return Err(DyrError::UnknownModel {
            file: file.to_string(),
            line,
            model: model_name.to_string(),
            bus,
            id: machine_id,
            suggestion: models::nearest_name(model_name),
        });
    };
    if bus == 0 {
        return Err(DyrError::BadBusNumber { file: file.to_string(), line, text: bus_tok.text.to_string() });
    }
    if values.len() != entry.value_count() {
        check_swallowed_record(record, file)?;
        return Err(DyrError::WrongValueCount {
            file: file.to_string(),
            line,
            model: entry.name,
            bus,
            id: machine_id,
            expected: entry.value_count(),
            icons: entry.icon_count,
            cons: entry.con_count,
            found: values.len(),
        });
    }
    let numbers = parse_values(values, entry, file, bus, &machine_id)?;
    let model = (entry.build)(&numbers).map_err(|e| match e {
        ParamError::NotInteger { field, index, .. } => DyrError::NonIntegerIcon {
            file: file.to_string(),
            line,
            model: entry.name,
            bus,
            id: machine_id.clone(),
            field,
            text: values.get(index).map_or_else(String::new, |t| t.text.to_string()),
        },
        ParamError::Invalid { field, value, rule, .. } => {
            let token = entry.field_names.iter().position(|f| *f == field).and_then(|k| values.get(k));
            DyrError::InvalidParameter {
                file: file.to_string(),
                line: token.map_or(line, |t| t.line),
                model: entry.name,
                bus,
                id: machine_id.clone(),
                field,
                text: token.map_or_else(|| value.to_string(), |t| t.text.to_string()),
                rule,
            }
        }
        ParamError::WrongCount { icons, cons, found, .. } => DyrError::WrongValueCount {
            file: file.to_string(),
            line,
            model: entry.name,
            bus,
            id: machine_id.clone(),
            expected: icons + cons,
            icons,
            cons,
            found,
        },
    })?;
    let model = match model {
        ModelParams::Governor(GovernorParams::Degov(p)) if opts.degov == DegovReading::PowerWorld => DegovPowerWorld(p).into(),
        other => other,
    };
    data.records.push(DynamicRecord { line, bus, machine_id, model, file: 0 });
    Ok(())
}

/// A missing '/' shows up as a record that swallows the next one: reports that as an
/// unterminated record when the values hold `integer 'MODEL'` with MODEL in the registry.
fn check_swallowed_record(record: &[Token], file: &str) -> Result<(), DyrError> {
    let values = record.get(3..).unwrap_or_default();
    let next = (0..values.len()).find(|&k| starts_record(&values[k..]) && models::lookup(values[k + 1].text).is_some());
    match next {
        Some(k) => Err(DyrError::UnterminatedRecord {
            file: file.to_string(),
            line: record[0].line,
            record: head(record),
            until: format!("it runs into '{}' on line {}", values[k + 1].text, values[k + 1].line),
        }),
        None => Ok(()),
    }
}

fn parse_values(values: &[Token], entry: &ModelEntry, file: &str, bus: u32, id: &str) -> Result<Vec<f64>, DyrError> {
    values
        .iter()
        .enumerate()
        .map(|(k, t)| {
            parse_number(t.text).ok_or_else(|| DyrError::BadNumber {
                file: file.to_string(),
                line: t.line,
                model: entry.name,
                bus,
                id: id.to_string(),
                field: entry.field_names.get(k).copied().unwrap_or("?"),
                text: t.text.to_string(),
            })
        })
        .collect()
}

/// Parses a Fortran-style number: `1`, `-1.`, `.5`, `1E-3`, `1.0D-3`. Rejects anything else,
/// including `inf`, `nan` and values that overflow.
fn parse_number(text: &str) -> Option<f64> {
    let s = text.trim();
    if !s.bytes().any(|b| b.is_ascii_digit())
        || !s.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E' | b'd' | b'D'))
    {
        return None;
    }
    // Fortran's D exponent is rare: the copy that turns it into E only where there is one.
    let value = if s.bytes().any(|b| matches!(b, b'd' | b'D')) { s.replace(['d', 'D'], "E").parse::<f64>() } else { s.parse::<f64>() };
    value.ok().filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::{ExciterParams, GovernorParams, MachineParams, StabilizerParams};
    use crate::network::Generator;
    use std::path::PathBuf;

    fn parse(text: &str) -> Result<DyrData, DyrError> {
        parse_dyr(text, "t.dyr", &DyrOptions::default())
    }

    /// A shared data folder, or None (after a skip message) when it is absent outside CI.
    fn shared_dir(env_var: &str, default: &str) -> Option<PathBuf> {
        let dir = std::env::var_os(env_var).map(PathBuf::from).unwrap_or_else(|| PathBuf::from(default));
        if dir.is_dir() {
            return Some(dir);
        }
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{} not found (set {env_var})", dir.display());
        }
        eprintln!("skipping: {} not found (set {env_var})", dir.display());
        None
    }

    #[test]
    fn activsg2000_model_counts_match_the_reference_table() {
        let Some(dir) = shared_dir("GRIDSIM_ACTIVSG2000_DIR", concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/cases/ACTIVSg2000"))
        else {
            return;
        };
        let data = read_dyr(&dir.join("ACTIVSg2000.dyr"), &DyrOptions::default()).unwrap();
        assert_eq!(data.source, dir.join("ACTIVSg2000.dyr").display().to_string());
        assert!(data.skipped.is_empty());
        // Records per model, counted in the shipped ACTIVSg2000.dyr (docs/models.md#record-layout).
        let expected: BTreeMap<String, usize> = [
            ("GENROU", 410),
            ("GENSAL", 25),
            ("IEEET1", 23),
            ("ESDC1A", 12),
            ("ESDC2A", 1),
            ("EXAC1", 6),
            ("EXAC2", 38),
            ("ESAC1A", 4),
            ("ESAC6A", 7),
            ("ESST4B", 278),
            ("EXPIC1", 61),
            ("SCRX", 5),
            ("IEEEG1", 43),
            ("HYGOV", 25),
            ("GGOV1", 367),
            ("IEEEST", 434),
        ]
        .into_iter()
        .map(|(m, n)| (m.to_string(), n))
        .collect();
        assert_eq!(data.model_counts(), expected);
        assert_eq!(data.records.len(), 1739);

        // The first record spans two lines (CRLF file); spot-check where its values land.
        let first = &data.records[0];
        assert_eq!((first.line, first.bus, first.machine_id.as_str()), (1, 1048, "1"));
        let ModelParams::Machine(MachineParams::Genrou(g)) = &first.model else { panic!("{first:?}") };
        assert_eq!((g.tpdo, g.xq, g.s12), (6.5287, 1.9832, 0.6653));
        let ggov = data.records.iter().find(|r| r.model.model_name() == "GGOV1").unwrap();
        assert_eq!(ggov.line, 4);
        let ModelParams::Governor(GovernorParams::Ggov1(g)) = &ggov.model else { panic!() };
        assert_eq!((g.rselect, g.flag, g.trate, g.rdown), (1, 1, 390.24, -99.0));
        // Doc section 10: every IEEEST is MODE 1 with KS = 3; all ESST4B have KIM = 0.
        for r in &data.records {
            match &r.model {
                ModelParams::Stabilizer(StabilizerParams::Ieeest(p)) => {
                    assert_eq!((p.mode, p.ks), (1, 3.0))
                }
                ModelParams::Exciter(ExciterParams::Esst4b(p)) => assert_eq!(p.kim, 0.0),
                _ => {}
            }
        }
    }

    #[test]
    fn every_shared_validation_dyr_parses() {
        let Some(dir) = shared_dir("GRIDSIM_PSSE_VALIDATION_DIR", concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/validation/psse"))
        else {
            return;
        };
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .flat_map(|d| std::fs::read_dir(d).unwrap().filter_map(|e| e.ok().map(|e| e.path())))
            .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("dyr")))
            .collect();
        files.sort();
        assert!(files.len() >= 12, "found only {files:?}");
        // Models of validation cases that gridsim does not build yet (tests/validation_psse.rs
        // lists the same cases as missing, and fails if one of them starts to run).
        const NOT_YET_BUILT: &[&str] = &[];
        for f in &files {
            let data = match read_dyr(f, &DyrOptions::default()) {
                Ok(data) => data,
                Err(DyrError::UnknownModel { model, .. }) if NOT_YET_BUILT.contains(&model.as_str()) => continue,
                Err(e) => panic!("{e}"),
            };
            assert!(!data.records.is_empty(), "{}", f.display());
            // Every case has exactly one machine model (or renewable converter) per machine.
            let machines =
                data.records.iter().filter(|r| matches!(r.model.family(), ModelFamily::Machine | ModelFamily::Converter)).count();
            let distinct: std::collections::HashSet<_> = data.records.iter().map(|r| (r.bus, r.machine_id.clone())).collect();
            assert_eq!(machines, distinct.len(), "{}", f.display());
        }
        let tvc = read_dyr(&dir.join("EXST1/TVC_System.dyr"), &DyrOptions::default()).unwrap();
        let names: Vec<_> = tvc.records.iter().map(|r| r.model.model_name()).collect();
        assert_eq!(names, ["GENCLS", "GENSAL", "EXST1", "HYGOV"]);
        let tgov = read_dyr(&dir.join("TGOV1/ThreeBus_TGOV1.dyr"), &DyrOptions::default()).unwrap();
        let ModelParams::Exciter(ExciterParams::Esac1a(e)) = &tgov.records[3].model else { panic!() };
        assert_eq!((e.ka, e.vrmax, e.vrmin), (200.0, 10.0, -10.0));
    }

    #[test]
    fn wrong_value_count_names_model_machine_and_counts() {
        let text = "\n// comment\n  1048 'GGOV1' 1  1  1  0.04  1  0.05  -0.05  10  2  0  1  1  0.15  0.1289  1.3041  0.2  0.5  0  0  3  1  1  1  0  0.1  -0.1  0  0.01  10  0.1  390.24  0  4  5  99  /\n";
        let e = parse_dyr(text, "ACTIVSg2000.dyr", &DyrOptions::default()).unwrap_err();
        assert!(matches!(e, DyrError::WrongValueCount { line: 3, expected: 35, found: 34, .. }), "{e:?}");
        assert_eq!(e.to_string(), "ACTIVSg2000.dyr:3: GGOV1 at bus 1048 id 1: expected 35 values (2 ICONs + 33 CONs), found 34");
    }

    #[test]
    fn bad_number_names_the_field() {
        let e = parse("102 'SEXS' 1  0.4 5.0 20.O 1.0 -50.0 50.0 /").unwrap_err();
        match &e {
            DyrError::BadNumber { line, model, field, text, .. } => {
                assert_eq!((*line, *model, *field, text.as_str()), (1, "SEXS", "K", "20.O"));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(e.to_string(), "t.dyr:1: SEXS at bus 102 id 1: bad number '20.O' for K");
        // The line is the value's own line in a multi-line record.
        let e = parse("102 'GENCLS' 1\n 3.0\n x /").unwrap_err();
        assert!(matches!(&e, DyrError::BadNumber { line: 3, field: "D", .. }), "{e:?}");
        for bad in ["inf", "nan", "1e999", "--1", "."] {
            let e = parse(&format!("1 'GENCLS' 1 1.0 {bad} /")).unwrap_err();
            assert!(matches!(e, DyrError::BadNumber { .. }), "{bad}: {e:?}");
        }
    }

    #[test]
    fn fractional_icon_is_rejected_naming_the_field() {
        let e = parse("1048 'IEEEST' 1  1.5  0  1.013  0.013  0  0  1.013  0.113  0  0.02  0  0  1.65  1.65  3  0.1  -0.1  0  0 /")
            .unwrap_err();
        assert!(matches!(&e, DyrError::NonIntegerIcon { field, text, .. } if *field == "MODE" && text == "1.5"), "{e:?}");
        assert!(e.to_string().contains("ICON MODE"), "{e}");
    }

    /// A value the model cannot run with is an error naming the file, the line the value is on,
    /// the model, the machine, the field (PSS/E symbol) and what it must be; values PSS/E data
    /// uses to bypass a block (zero lags, a zero transducer) are accepted.
    #[test]
    fn invalid_parameter_values_name_the_file_line_and_field() {
        let ieeet1 = |vrmax: &str, kf: &str, tf: &str| {
            format!("     2 'IEEET1' 1    0.0000       20.000       0.20000       {vrmax}      -5.0000\n     1.0000       0.31400      {kf}  {tf}      0.0000       1.5000\n     0.40180E-01  2.5000       0.19028    /\n")
        };
        parse(&ieee9_prefix(&ieeet1("5.0000", "0.63000E-01", "0.35000"))).unwrap();
        // Inverted regulator limits, reported on VRMAX's line (the record's first).
        let e = parse(&ieee9_prefix(&ieeet1("-6.0000", "0.63000E-01", "0.35000"))).unwrap_err();
        assert!(
            matches!(&e, DyrError::InvalidParameter { line: 2, model: "IEEET1", bus: 2, field: "VRMAX", text, .. } if text == "-6.0000"),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "t.dyr:2: IEEET1 at bus 2 id 1: VRMAX = -6.0000 is below VRMIN = -5 (the limits are the wrong way round)"
        );
        // A rate feedback gain with a zero time constant (line 3), but not with a zero gain too.
        let e = parse(&ieee9_prefix(&ieeet1("5.0000", "0.63000E-01", "0.0000"))).unwrap_err();
        assert!(matches!(&e, DyrError::InvalidParameter { line: 3, field: "TF", .. }), "{e:?}");
        assert!(e.to_string().contains("TF = 0.0000 must be > 0"), "{e}");
        parse(&ieee9_prefix(&ieeet1("5.0000", "0.0000", "0.0000"))).unwrap();
        // A machine time constant of zero, and a reactance ordering the flux equations divide by.
        let genrou = |tpdo: &str, xl: &str| {
            format!("     2 'GENROU' 1    {tpdo}   0.03 0.535 0.05 3.3333 0.0 1.71994 1.65984 0.23002 0.37805 0.161 {xl} 0.09 0.38 /\n")
        };
        let e = parse(&genrou("0.0", "0.10003")).unwrap_err();
        assert!(matches!(&e, DyrError::InvalidParameter { line: 1, model: "GENROU", field: "T'do", .. }), "{e:?}");
        let e = parse(&genrou("6.0", "0.3")).unwrap_err();
        assert!(e.to_string().ends_with("X'd = 0.23002 must be > Xl = 0.3 (the flux coefficients divide by X'd − Xl)"), "{e}");
        // A droop of zero.
        let e = parse("1 'TGOV1' 1 0.0 0.5 1.0 0.0 2.1 7.0 0.0 /").unwrap_err();
        assert!(matches!(&e, DyrError::InvalidParameter { field: "R", .. }), "{e:?}");
        parse("1 'TGOV1' 1 0.05 0.0 1.0 0.0 2.1 0.0 0.0 /").unwrap(); // T1 = T3 = 0 bypass their blocks
    }

    /// A one-line GENCLS record before `rest`, so `rest` starts on line 2.
    fn ieee9_prefix(rest: &str) -> String {
        format!("1 'GENCLS' 1 3 0 /\n{rest}")
    }

    #[test]
    fn unknown_model_is_an_error_unless_skipped() {
        let text = "1 'GENCLS' 1 3 0 /\n1 'URGS3T' 1  0.05 0.4 0.1 3.0 0.9 2.0 1.0 -0.05 0.0 /\n2 'PSS3B' '1 ' 1 0 /\n";
        let e = parse(text).unwrap_err();
        assert!(matches!(&e, DyrError::UnknownModel { line: 2, model, bus: 1, .. } if model == "URGS3T"), "{e:?}");
        assert!(e.to_string().contains("'URGS3T'"), "{e}");
        assert!(!e.to_string().contains("did you mean"), "{e}");
        // A typo of a known name gets the nearest one.
        let e = parse("1 'GENCLS' 1 3 0 /\n1 'IEET1' 1 0 /\n").unwrap_err();
        assert!(matches!(&e, DyrError::UnknownModel { line: 2, suggestion: Some("IEEET1"), .. }), "{e:?}");
        assert!(e.to_string().ends_with("(not in gridsim's model registry; did you mean 'IEEET1'?)"), "{e}");

        let data = parse_dyr(text, "t.dyr", &DyrOptions { skip_unknown_models: true, ..Default::default() }).unwrap();
        assert_eq!(data.records.len(), 1);
        assert_eq!(
            data.skipped,
            vec![
                SkippedRecord { line: 2, bus: 1, machine_id: "1".into(), model_name: "URGS3T".into(), file: 0 },
                SkippedRecord { line: 3, bus: 2, machine_id: "1".into(), model_name: "PSS3B".into(), file: 0 },
            ]
        );
        assert_eq!(data.skipped_counts().get("URGS3T"), Some(&1));
        // A model PSS/E has but gridsim does not is never silently taken for another.
        assert!(matches!(parse("1 'ESST1A' 1 0 /"), Err(DyrError::UnknownModel { .. })));
    }

    #[test]
    fn unterminated_record_is_an_error() {
        let e = parse("1 'GENCLS' 1 3 0 /\n2 'GENCLS' 1\n 3 0\n").unwrap_err();
        assert!(matches!(&e, DyrError::UnterminatedRecord { line: 2, .. }), "{e:?}");
        assert!(e.to_string().contains("2 'GENCLS' 1"), "{e}");
        // A missing '/' in the middle of the file is reported as such, not as a count mismatch.
        let e = parse("1 'GENCLS' 1 3 0\n2 'GENCLS' 1 3 0 /").unwrap_err();
        assert!(matches!(&e, DyrError::UnterminatedRecord { line: 1, until, .. } if until.contains("line 2")), "{e:?}");
        // Also when the unterminated record is of a skipped model: the next record is not lost.
        let skip = DyrOptions { skip_unknown_models: true, ..Default::default() };
        let e = parse_dyr("1 'TGOV5' 1 0.05 0.4\n2 'GENCLS' 1 3 0 /", "t.dyr", &skip).unwrap_err();
        assert!(matches!(&e, DyrError::UnterminatedRecord { line: 1, .. }), "{e:?}");
    }

    #[test]
    fn record_spanning_lines_and_records_sharing_a_line() {
        let text = "  102 'GENROU' 1     8.0000      0.30000E-01  0.40000      0.50000E-01\r\n\
                    \x20      6.1750      0.50000E-01   1.8000       1.7000      0.30000\r\n\
                    \x20     0.55000      0.25000      0.20000      0.10000      0.8000      /\r\n\
                    101 'GENCLS' 1 0 0 / 103 'GENCLS' '2 ' 1.5, 2. / trailing comment\r\n";
        let data = parse(text).unwrap();
        assert_eq!(data.records.len(), 3);
        let r = &data.records[0];
        assert_eq!((r.line, r.bus), (1, 102));
        let ModelParams::Machine(MachineParams::Genrou(g)) = &r.model else { panic!() };
        assert_eq!((g.tppdo, g.h, g.xl, g.s12), (0.03, 6.175, 0.2, 0.8));
        let (a, b) = (&data.records[1], &data.records[2]);
        assert_eq!((a.line, a.bus, b.line, b.bus, b.machine_id.as_str()), (4, 101, 4, 103, "2"));
        let ModelParams::Machine(MachineParams::Gencls(c)) = &b.model else { panic!() };
        assert_eq!((c.h, c.d), (1.5, 2.0));
    }

    #[test]
    fn free_format_variants() {
        // Unquoted model, commas, Fortran D exponent, '.5', '1.', value glued to '/', comment lines.
        let text = "@! PSS/E comment\n// another\n\n5,GENCLS,A, .5D0,1.\n/\n6 'gencls' 1 1E-3 -.25/\n";
        let data = parse(text).unwrap();
        assert_eq!(data.records.len(), 2);
        let ModelParams::Machine(MachineParams::Gencls(c)) = &data.records[0].model else { panic!() };
        assert_eq!((data.records[0].line, data.records[0].machine_id.as_str(), c.h, c.d), (4, "A", 0.5, 1.0));
        let ModelParams::Machine(MachineParams::Gencls(c)) = &data.records[1].model else { panic!() };
        assert_eq!((c.h, c.d), (1e-3, -0.25));
        assert_eq!(parse("").unwrap().records.len(), 0);
        assert_eq!(parse_number("1.0D-3"), Some(1e-3));
        assert_eq!(parse_number("+2.5e+1"), Some(25.0));
    }

    #[test]
    fn bad_bus_numbers_and_truncated_records() {
        for text in ["-5 'GENCLS' 1 0 0 /", "x 'GENCLS' 1 0 0 /", "0 'GENCLS' 1 0 0 /", "1.5 'GENCLS' 1 0 0 /"] {
            assert!(matches!(parse(text), Err(DyrError::BadBusNumber { line: 1, .. })), "{text}");
        }
        assert!(matches!(parse("1 'GENCLS' /"), Err(DyrError::Syntax { .. })));
        assert!(matches!(parse("1 'GENCLS 1 0 0 /"), Err(DyrError::Syntax { .. })));
    }

    #[test]
    fn never_panics_on_mangled_input() {
        let base = "  1048 'GENROU' 1  6.52 0.05 1.26 0.08 5.0 0.0 2.12\n 1.98 0.17 0.44 0.10 0.07 0.14 0.66 /\n\
                    1048 'IEEEST' 1  1  0  1.013  0.013  0  0  1.013  0.113  0  0.02  0  0  1.65  1.65  3  0.1  -0.1  0  0  /\n";
        let junk = ["", "/", "'", "\"", ",", "é", "\u{0}", "1 'X'", "//", "@!", "9999999999999", "1e400"];
        for cut in 0..=base.len() {
            if !base.is_char_boundary(cut) {
                continue;
            }
            for j in junk {
                let text = format!("{}{j}{}", &base[..cut], &base[cut..]);
                let _ = parse(&text);
                let _ = parse_dyr(&text, "t.dyr", &DyrOptions { skip_unknown_models: true, ..Default::default() });
            }
        }
    }

    fn network_with(gens: &[(u32, &str)]) -> Network {
        let mut net = Network::default();
        net.source = "case.raw".into();
        for &(bus, id) in gens {
            net.generators.push(Generator {
                line: 0,
                bus,
                id: id.into(),
                pg_mw: 0.0,
                qg_mvar: 0.0,
                qmax_mvar: 0.0,
                qmin_mvar: 0.0,
                vs_pu: 1.0,
                ireg: 0,
                mbase_mva: 100.0,
                zr_pu: 0.0,
                zx_pu: 0.2,
                rt_pu: 0.0,
                xt_pu: 0.0,
                gtap: 1.0,
                in_service: true,
                rmpct: 100.0,
                pmax_mw: 0.0,
                pmin_mw: 0.0,
                wmod: 0,
                wpf: 1.0,
            });
        }
        net
    }

    #[test]
    fn check_against_finds_unknown_machines_and_duplicates() {
        let net = network_with(&[(1, "1"), (2, "G1")]);
        let ok = parse("1 'GENCLS' '1 ' 3 0 /\n2 'GENCLS' g1 3 0 /\n2 'SEXS' 'G1' 0.4 5 20 1 -50 50 /").unwrap();
        ok.check_against(&net).unwrap();

        let e = parse("1 'GENCLS' 1 3 0 /\n3 'GENCLS' 1 3 0 /").unwrap().check_against(&net).unwrap_err();
        assert!(matches!(&e, DyrError::UnknownMachine { line: 2, bus: 3, .. }), "{e:?}");
        assert_eq!(e.to_string(), "t.dyr:2: GENCLS at bus 3 id 1: no such generator in case.raw");

        let dup = parse("1 'GENCLS' 1 3 0 /\n1 'SEXS' 1 0.4 5 20 1 -50 50 /\n1 'GENROU' 1 6.0 0.03 0.535 0.05 3.3333 0.0 1.72 1.66 0.23 0.378 0.161 0.1 0.09 0.38 /").unwrap();
        let e = dup.check_against(&net).unwrap_err();
        match &e {
            DyrError::DuplicateModel { line, first_line, model, first_model, family, .. } => {
                assert_eq!((*line, *first_line, *model, *first_model, *family), (3, 1, "GENROU", "GENCLS", ModelFamily::Machine));
            }
            other => panic!("{other:?}"),
        }
        assert!(e.to_string().contains("line 1") && e.to_string().starts_with("t.dyr:3:"), "{e}");
    }

    #[test]
    fn appended_files_keep_their_names_in_messages() {
        let net = network_with(&[(1, "1"), (2, "G1")]);
        let opts = DyrOptions::default();
        let mut data = parse_dyr("1 'GENCLS' 1 3 0 /\n", "a.dyr", &opts).unwrap();
        data.append(parse_dyr("\n2 'GENCLS' G1 3 0 /\n1 'SEXS' 1 0.4 5 20 1 -50 50 /", "b.dyr", &opts).unwrap());
        data.check_against(&net).unwrap();
        assert_eq!(data.records.len(), 3);
        assert_eq!(data.location(&data.records[2]), "b.dyr:3");
        assert_eq!(data.location(&data.records[0]), "a.dyr:1");

        data.append(
            parse_dyr("2 'GENROU' G1 6.0 0.03 0.535 0.05 3.3333 0.0 1.72 1.66 0.23 0.378 0.161 0.1 0.09 0.38 /", "c.dyr", &opts).unwrap(),
        );
        let e = data.check_against(&net).unwrap_err();
        assert_eq!(e.to_string(), "c.dyr:1: GENROU at bus 2 id G1: the machine already has machine model GENCLS (b.dyr:2)");
        let mut unknown = parse_dyr("1 'GENCLS' 1 3 0 /", "a.dyr", &opts).unwrap();
        unknown.append(parse_dyr("3 'GENCLS' 1 3 0 /", "b.dyr", &opts).unwrap());
        assert!(unknown.check_against(&net).unwrap_err().to_string().starts_with("b.dyr:1: GENCLS at bus 3"));
    }
}
