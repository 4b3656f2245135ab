//! Entry points of the fuzz targets (`fuzz/`, run by `scripts/fuzz.sh`), here in the library so
//! that the normal test suite replays the committed regression inputs through exactly the same
//! code (`tests/fuzz_regressions.rs`) without a fuzzer. Each takes arbitrary bytes and must
//! return (an error is fine) without panicking, hanging or allocating without bound.

use std::sync::OnceLock;

use prost::Message;

use crate::rpc::cases::{CaseSet, LoadedCase};
use crate::rpc::limits::Limits;
use crate::rpc::pb;
use crate::scenario::{Episode, ScenarioFile};

/// The fuzz targets by name (the names of `fuzz/fuzz_targets/*.rs` and of the folders of
/// `fuzz/regressions/`).
pub type Target = fn(&[u8]);

/// (name, body) of each target.
pub const TARGETS: &[(&str, Target)] = &[("raw", raw), ("dyr", dyr), ("events", events), ("scenario", scenario), ("request", request)];

/// A PSS/E RAW file: the reader.
pub fn raw(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::io::raw::parse_raw(text, "fuzz.raw");
    }
}

/// A DYR file: the reader, and its cross-check against the embedded 9-bus network.
pub fn dyr(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(d) = crate::io::dyr::parse_dyr(text, "fuzz.dyr", &Default::default()) {
            let _ = d.check_against(ieee9().network());
        }
    }
}

/// An events TOML file (`gridsim simulate --events`).
pub fn events(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::dynamics::events::parse_events(text, "fuzz.events.toml");
    }
}

/// A case folder's scenario.toml, with every preset resolved and validated against the 9-bus case.
pub fn scenario(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(file) = ScenarioFile::parse(text, "fuzz.scenario.toml") {
            let net = ieee9().network();
            let _ = file.scenario().validate(net);
            for p in file.presets.keys() {
                let _ = file.with_preset(p).map(|s| s.validate(net));
            }
        }
    }
}

/// The server's request path without the transport: the first two bytes give the length of an
/// encoded ResetRequest, the rest is an encoded StepBatchRequest. The Reset's scenario is built
/// as the server builds it (case scenario, preset, overrides), checked against the server's
/// limits (tightened here so that one input costs milliseconds), and its episode on the embedded
/// 9-bus case is stepped with the batch's actions, one after the other.
pub fn request(data: &[u8]) {
    if data.len() < 2 {
        return;
    }
    let n = (usize::from(data[0]) << 8 | usize::from(data[1])).min(data.len() - 2);
    let (reset, steps) = data[2..].split_at(n);
    let Ok(req) = pb::ResetRequest::decode(reset) else { return };
    let Ok(batch) = pb::StepBatchRequest::decode(steps) else { return };
    let case = ieee9();
    let Ok(params) = crate::rpc::convert::scenario_for_reset(case, &req) else { return };
    let limits = Limits {
        max_warmup_s: 10.0,
        max_integration_steps: 5_000,
        max_episode_steps: 20,
        max_history_steps: 50,
        max_monitored_buses: 64,
        max_observation_size: 1_000,
        max_disturbance_changes: 20,
        ..Limits::default()
    };
    if limits.check_scenario(case, &params).is_err() {
        return;
    }
    let Ok(mut episode) = Episode::new(&case.case, params, req.seed) else { return };
    for item in batch.steps.iter().take(8) {
        if episode.step(&item.action).is_err() {
            break;
        }
    }
}

fn ieee9() -> &'static LoadedCase {
    static CASE: OnceLock<std::sync::Arc<LoadedCase>> = OnceLock::new();
    CASE.get_or_init(|| {
        CaseSet::discover(&[])
            .expect("the embedded cases")
            .find("IEEE9")
            .expect("the embedded 9-bus case")
            .load()
            .expect("the embedded 9-bus case loads")
    })
}
