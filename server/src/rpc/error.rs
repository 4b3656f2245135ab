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
    #[error("the server holds its maximum of {0} sessions: close one or try later")]
    TooManySessions(usize),
    #[error("unknown snapshot '{0}' (deleted, or never created)")]
    SnapshotNotFound(String),
    #[error("the server holds its maximum of {0} snapshots (gridsim-server --max-snapshots): delete one with DeleteSnapshot")]
    TooManySnapshots(usize),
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

/// The metadata key of an error status's reason (see [`SessionError::reason`]).
pub const REASON_KEY: &str = "gridsim-error-reason";

impl SessionError {
    /// The status code. UNAVAILABLE is left to the transport (no server, connection lost), so a
    /// client can read it as "no server".
    pub fn code(&self) -> Code {
        match self {
            SessionError::CaseNotFound { .. } | SessionError::SessionNotFound(_) | SessionError::SnapshotNotFound(_) => Code::NotFound,
            SessionError::TooManySessions(_) | SessionError::TooManySnapshots(_) => Code::ResourceExhausted,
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
            SessionError::SessionNotFound(_) => "UNKNOWN_SESSION",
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
        let mut status = Status::new(e.code(), e.to_string());
        status.metadata_mut().insert(REASON_KEY, MetadataValue::from_static(e.reason()));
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
    }
}
