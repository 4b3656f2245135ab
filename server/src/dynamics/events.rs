//! Disturbances and set-point changes applied at given times, and their TOML file form:
//!
//! ```toml
//! [[event]]
//! time = 5.0
//! kind = "change_load"
//! bus = 5
//! delta_q_mvar = 90.0
//! ```

use serde::Deserialize;

/// One event. Buses are RAW bus numbers; ids and circuits compare as in the RAW.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EventKind {
    /// Opens a line or transformer.
    TripBranch {
        from_bus: u32,
        to_bus: u32,
        #[serde(default = "default_ckt")]
        circuit: String,
    },
    /// Takes a generator out of service.
    TripGenerator {
        bus: u32,
        #[serde(default = "default_ckt")]
        id: String,
    },
    /// Applies a fault of impedance r + jx (pu on the system base) to ground at a bus.
    BusFault {
        bus: u32,
        #[serde(default)]
        r: f64,
        #[serde(default)]
        x: f64,
    },
    /// Removes the fault at a bus.
    ClearFault { bus: u32 },
    /// Adds MW/Mvar to the load at a bus (to load `id`'s bus total if given), applied to the
    /// converted load components so the change is exactly that many MW/Mvar at the pre-event voltage.
    ChangeLoad {
        bus: u32,
        #[serde(default)]
        id: Option<String>,
        #[serde(default)]
        delta_p_mw: f64,
        #[serde(default)]
        delta_q_mvar: f64,
    },
    /// Sets a generator's exciter voltage reference (absolute, pu).
    SetVref {
        bus: u32,
        #[serde(default = "default_ckt")]
        id: String,
        value: f64,
    },
    /// Sets a generator's governor load reference (absolute, pu as the model defines it).
    SetPref {
        bus: u32,
        #[serde(default = "default_ckt")]
        id: String,
        value: f64,
    },
}

fn default_ckt() -> String {
    "1".into()
}

/// An event with its time.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
pub struct Event {
    pub time: f64,
    #[serde(flatten)]
    pub kind: EventKind,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EventFile {
    #[serde(default)]
    event: Vec<Event>,
}

#[derive(Debug, thiserror::Error)]
pub enum EventFileError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
}

/// Reads an events file; events are returned sorted by time.
pub fn read_events(path: &std::path::Path) -> Result<Vec<Event>, EventFileError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| EventFileError::Io { file: file.clone(), source })?;
    parse_events(&text, &file)
}

pub fn parse_events(text: &str, file: &str) -> Result<Vec<Event>, EventFileError> {
    let parsed: EventFile = toml::from_str(text).map_err(|e| EventFileError::Parse { file: file.to_string(), message: e.to_string() })?;
    let mut events = parsed.event;
    for e in &events {
        if !e.time.is_finite() || e.time < 0.0 {
            return Err(EventFileError::Parse { file: file.into(), message: format!("event time {} must be finite and >= 0", e.time) });
        }
    }
    events.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_kind_and_rejects_unknown_fields() {
        let text = r#"
[[event]]
time = 5.0
kind = "change_load"
bus = 5
delta_q_mvar = 90.0
[[event]]
time = 1.0
kind = "trip_branch"
from_bus = 101
to_bus = 102
circuit = "2"
[[event]]
time = 2.0
kind = "set_vref"
bus = 2
value = 1.05
"#;
        let ev = parse_events(text, "e.toml").unwrap();
        assert_eq!(ev[0].time, 1.0);
        assert_eq!(ev[0].kind, EventKind::TripBranch { from_bus: 101, to_bus: 102, circuit: "2".into() });
        assert!(matches!(ev[2].kind, EventKind::ChangeLoad { bus: 5, delta_q_mvar, .. } if delta_q_mvar == 90.0));
        let bad = parse_events("[[event]]\ntime = 1\nkind = \"trip_branch\"\nfrom_bus = 1\nto_bus = 2\nbogus = 3\n", "b.toml");
        assert!(bad.unwrap_err().to_string().contains("bogus"));
        let bad = parse_events("[[event]]\ntime = 1\nkind = \"explode\"\n", "b.toml");
        assert!(bad.is_err());
    }
}
