//! The one mapping from the server's errors to gRPC status codes, and the machine-readable
//! reason every error status carries in its metadata (clients branch on the code and reason,
//! never on the message text; proto/README.md lists the reasons).

use tonic::metadata::MetadataValue;
use tonic::{Code, Status};

use crate::scenario::EpisodeError;

/// What a session request can run into.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("unknown case '{name}' (cases: {known})")]
    CaseNotFound { name: String, known: String },
    #[error("unknown session '{0}' (closed, reaped after being idle, or never created)")]
    SessionNotFound(String),
    /// A session the server closed recently, with why (its step panicked or was interrupted,
    /// CloseSession, the reaper).
    #[error("session '{id}' was closed: {why}")]
    SessionClosed { id: String, why: String },
    #[error("the server holds its maximum of {0} sessions: close one or try later")]
    TooManySessions(usize),
    #[error("unknown snapshot '{0}' (deleted, or never created)")]
    SnapshotNotFound(String),
    #[error("the server holds its maximum of {0} snapshots (gridsim-server --max-snapshots): delete one with DeleteSnapshot")]
    TooManySnapshots(usize),
    #[error(
        "a snapshot of {need} bytes would take the snapshots' memory to {total} bytes, beyond the server's limit of {limit} bytes (gridsim-server --max-snapshot-memory-mb): delete one with DeleteSnapshot"
    )]
    SnapshotMemoryFull { need: u64, total: u64, limit: u64 },
    /// A request field beyond one of the server's limits (`rpc::limits`); the message names the
    /// limit and its flag.
    #[error("{0}")]
    LimitExceeded(String),
    #[error("the request is larger than the server's limit of {0} bytes per message (gridsim-server --max-message-bytes)")]
    MessageTooLarge(usize),
    /// The call's deadline passed or its client went away while it waited or simulated; the
    /// message says what became of the session.
    #[error("{message}")]
    Stopped { why: StopReason, message: String },
    /// The engine cannot simulate the case (an unsupported model, …).
    #[error("case '{name}' cannot be simulated: {reason}")]
    CaseUnsupported { name: String, reason: String },
    /// The case's files cannot be read, parsed or solved (a DYR with an unknown model, a power
    /// flow that fails, a scenario that does not fit the network, …).
    #[error("case '{name}' cannot be loaded: {reason}")]
    CaseLoadFailed { name: String, reason: String },
    #[error("{0}")]
    InvalidArgument(String),
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    #[error("internal error: {0}")]
    Internal(String),
}

/// Why a call's work was stopped (`rpc::pool::StopSignal`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// Its deadline passed (the client's grpc-timeout or `--request-timeout`): DEADLINE_EXCEEDED.
    Deadline,
    /// Its client cancelled the call or went away: CANCELLED.
    Cancelled,
}

/// The longest status message sent, bytes: a message echoes request fields (a case name, a
/// session id), and a status travels in an HTTP/2 header, which clients cap (8 to 16 KiB).
pub const MAX_STATUS_MESSAGE: usize = 2048;

/// `text` cut to at most `max` bytes at a character boundary, marked when cut.
pub fn clip(text: &str, max: usize) -> std::borrow::Cow<'_, str> {
    if text.len() <= max {
        return text.into();
    }
    let mut end = max.saturating_sub(3);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}...", &text[..end]).into()
}

/// The metadata key of an error status's reason (see [`SessionError::reason`]).
pub const REASON_KEY: &str = "gridsim-error-reason";

/// The metadata key of the scenario field an `INVALID_SCENARIO` error is about
/// ([`crate::scenario::ScenarioError::field`], e.g. `disturbance.bus_fault.bus`).
pub const FIELD_KEY: &str = "gridsim-error-field";

impl SessionError {
    /// The status code. UNAVAILABLE is left to the transport (no server, connection lost), so a
    /// client can read it as "no server".
    pub fn code(&self) -> Code {
        match self {
            SessionError::CaseNotFound { .. }
            | SessionError::SessionNotFound(_)
            | SessionError::SessionClosed { .. }
            | SessionError::SnapshotNotFound(_) => Code::NotFound,
            SessionError::TooManySessions(_)
            | SessionError::TooManySnapshots(_)
            | SessionError::SnapshotMemoryFull { .. }
            | SessionError::MessageTooLarge(_) => Code::ResourceExhausted,
            SessionError::LimitExceeded(_) => Code::InvalidArgument,
            SessionError::Stopped { why: StopReason::Deadline, .. } => Code::DeadlineExceeded,
            SessionError::Stopped { why: StopReason::Cancelled, .. } | SessionError::Episode(EpisodeError::Interrupted(_)) => {
                Code::Cancelled
            }
            SessionError::CaseUnsupported { .. } | SessionError::CaseLoadFailed { .. } => Code::FailedPrecondition,
            SessionError::InvalidArgument(_) => Code::InvalidArgument,
            SessionError::Episode(EpisodeError::InvalidScenario(_) | EpisodeError::InvalidAction(_)) => Code::InvalidArgument,
            SessionError::Episode(EpisodeError::Ended(_)) => Code::FailedPrecondition,
            SessionError::Episode(EpisodeError::Build(_)) => Code::FailedPrecondition,
            SessionError::Internal(_) => Code::Internal,
        }
    }

    /// A stable name of what went wrong, finer than the code (NOT_FOUND is an unknown case or an
    /// unknown session): sent as the `gridsim-error-reason` metadata of the status.
    pub fn reason(&self) -> &'static str {
        match self {
            SessionError::CaseNotFound { .. } => "UNKNOWN_CASE",
            SessionError::SessionNotFound(_) | SessionError::SessionClosed { .. } => "UNKNOWN_SESSION",
            SessionError::SnapshotMemoryFull { .. } => "SNAPSHOT_MEMORY_FULL",
            SessionError::LimitExceeded(_) => "LIMIT_EXCEEDED",
            SessionError::MessageTooLarge(_) => "MESSAGE_TOO_LARGE",
            SessionError::Stopped { why: StopReason::Deadline, .. } => "DEADLINE_EXCEEDED",
            SessionError::Stopped { why: StopReason::Cancelled, .. } | SessionError::Episode(EpisodeError::Interrupted(_)) => "CANCELLED",
            SessionError::TooManySessions(_) => "TOO_MANY_SESSIONS",
            SessionError::SnapshotNotFound(_) => "UNKNOWN_SNAPSHOT",
            SessionError::TooManySnapshots(_) => "TOO_MANY_SNAPSHOTS",
            SessionError::CaseUnsupported { .. } => "CASE_UNSUPPORTED",
            SessionError::CaseLoadFailed { .. } => "CASE_LOAD_FAILED",
            SessionError::InvalidArgument(_) => "INVALID_ARGUMENT",
            SessionError::Episode(EpisodeError::InvalidScenario(_)) => "INVALID_SCENARIO",
            SessionError::Episode(EpisodeError::InvalidAction(_)) => "INVALID_ACTION",
            SessionError::Episode(EpisodeError::Ended(_)) => "EPISODE_OVER",
            SessionError::Episode(EpisodeError::Build(_)) => "SIMULATION_BUILD_FAILED",
            SessionError::Internal(_) => "INTERNAL",
        }
    }
}

impl From<SessionError> for Status {
    fn from(e: SessionError) -> Self {
        let mut status = Status::new(e.code(), clip(&e.to_string(), MAX_STATUS_MESSAGE).into_owned());
        status.metadata_mut().insert(REASON_KEY, MetadataValue::from_static(e.reason()));
        if let SessionError::Episode(EpisodeError::InvalidScenario(s)) = &e {
            // A field path is ASCII from the engine's own names, but it is checked: a value that
            // cannot be a header is left out, not sent broken.
            if let Ok(v) = MetadataValue::try_from(clip(&s.field, 256).as_ref()) {
                status.metadata_mut().insert(FIELD_KEY, v);
            }
        }
        status
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes() {
        let s: Status = SessionError::TooManySessions(3).into();
        assert_eq!(s.code(), Code::ResourceExhausted);
        let s: Status = SessionError::Episode(EpisodeError::Ended("truncated".into())).into();
        assert_eq!(s.code(), Code::FailedPrecondition);
        let s: Status = SessionError::Episode(EpisodeError::InvalidAction("x".into())).into();
        assert_eq!(s.code(), Code::InvalidArgument);
        let s: Status = SessionError::SessionNotFound("abc".into()).into();
        assert_eq!(s.code(), Code::NotFound);
        assert!(s.message().contains("abc"));
        assert_eq!(s.metadata().get(REASON_KEY).unwrap(), "UNKNOWN_SESSION");
        let s: Status = SessionError::CaseNotFound { name: "x".into(), known: "ieee9".into() }.into();
        assert_eq!((s.code(), s.metadata().get(REASON_KEY).unwrap().to_str().unwrap()), (Code::NotFound, "UNKNOWN_CASE"));
        // A case that cannot load is the case's fault, not a missing server.
        let s: Status = SessionError::CaseLoadFailed { name: "x".into(), reason: "x.dyr:10: unknown dynamic model".into() }.into();
        assert_eq!(s.code(), Code::FailedPrecondition);
        assert!(s.message().contains("x.dyr:10"));
        // Messages that echo a huge request field are cut to fit a header.
        let s: Status = SessionError::SessionNotFound("é".repeat(5000)).into();
        assert!(s.message().len() <= MAX_STATUS_MESSAGE && s.message().ends_with("..."), "{}", s.message().len());
        let s: Status = SessionError::Stopped { why: StopReason::Deadline, message: "late".into() }.into();
        assert_eq!((s.code(), s.metadata().get(REASON_KEY).unwrap().to_str().unwrap()), (Code::DeadlineExceeded, "DEADLINE_EXCEEDED"));
        let bad =
            crate::scenario::ScenarioError::new("disturbance.bus_fault.bus", "disturbance.bus_fault.bus = 99: bus 99 is not in the case");
        let s: Status = SessionError::Episode(EpisodeError::InvalidScenario(bad)).into();
        assert_eq!((s.code(), s.metadata().get(REASON_KEY).unwrap().to_str().unwrap()), (Code::InvalidArgument, "INVALID_SCENARIO"));
        assert_eq!(s.metadata().get(FIELD_KEY).unwrap(), "disturbance.bus_fault.bus");
        assert!(s.message().contains("bus 99 is not in the case"), "{}", s.message());
        let s: Status = SessionError::LimitExceeded("warmup_s (gridsim-server --max-warmup-s)".into()).into();
        assert_eq!((s.code(), s.metadata().get(REASON_KEY).unwrap().to_str().unwrap()), (Code::InvalidArgument, "LIMIT_EXCEEDED"));
    }
}
