//! `gridsim-server`: the gRPC co-simulation server (service `gridsim.v1.GridSim`, health and
//! reflection). Prints `gridsim-server listening on ADDR` on stdout once it accepts connections;
//! with `--http`, the line `gridsim-server http on ADDR` comes first.

use std::io::IsTerminal;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::Parser;
use gridsim::rpc::{serve, ServerConfig};

/// Co-simulation server: hosts power-system simulations that agents drive over gRPC.
#[derive(Parser, Debug)]
#[command(name = "gridsim-server", version)]
struct Args {
    /// Address to listen on (loopback by default; port 0 picks a free port).
    #[arg(long, default_value = "127.0.0.1:50051")]
    listen: SocketAddr,
    /// A case folder (a RAW file, a DYR file and optionally scenario.toml), or a folder of case
    /// folders such as ../shared/cases; repeatable. The IEEE 9-bus case is embedded and always
    /// available.
    ///
    /// A case is named after its folder. Without scenario.toml a case gets the project's scenario
    /// for that name (cases/<name>/scenario.toml, e.g. ACTIVSg2000), or else the default one:
    /// 1 s agent steps after a 5 s warm-up, 50 steps, no disturbance, every load bus monitored and
    /// every generator with an exciter controlled (Vref 0.9 to 1.3 pu); a Reset can override any
    /// of it. The scenario file may name several DYR files (`dyr = ["a.dyr", "b.dyr"]`, read in
    /// order as `gridsim simulate --dyr a.dyr --dyr b.dyr`) and variants served as further cases
    /// (`[variants.renewables]` with `dyr = ["renewables.dyr"]`: case `<name>-renewables`, the
    /// case's DYR files then these; ACTIVSg2000's scenario defines that one). The server does not
    /// start when a --case-dir cannot be read or holds no case, or a case folder has a RAW file but
    /// no DYR file (or its scenario names one it lacks); a subfolder without a RAW file is skipped
    /// with a warning.
    #[arg(long = "case-dir")]
    case_dirs: Vec<PathBuf>,
    /// Most sessions held at once; Reset beyond it is RESOURCE_EXHAUSTED.
    #[arg(long, default_value_t = 256)]
    max_sessions: usize,
    /// Seconds without a request after which a session is closed.
    #[arg(long, default_value_t = 600.0)]
    session_idle_timeout: f64,
    /// PEM certificate chain: serve TLS (with --tls-key).
    #[arg(long)]
    tls_cert: Option<PathBuf>,
    /// PEM private key of --tls-cert.
    #[arg(long)]
    tls_key: Option<PathBuf>,
    /// Require `authorization: Bearer TOKEN` on GridSim calls (health and reflection stay open).
    /// Also read from GRIDSIM_AUTH_TOKEN, which keeps it out of the process list.
    #[arg(long)]
    auth_token: Option<String>,
    /// Seconds in-flight calls may take to finish after SIGINT/SIGTERM.
    #[arg(long, default_value_t = 10.0)]
    shutdown_grace: f64,
    /// Also serve the dashboard (/), Prometheus metrics (/metrics) and /healthz over HTTP at this
    /// address, e.g. 127.0.0.1:8080 (off by default). With a token, all but /healthz need it.
    #[arg(long, value_name = "ADDR")]
    http: Option<SocketAddr>,
    /// Simulation threads: Step, the items of a StepBatch (stepped in parallel) and Reset builds
    /// run on at most this many threads (default: the number of cores).
    #[arg(long, value_name = "N", default_value_t = gridsim::rpc::default_threads())]
    threads: usize,
    /// Most snapshots (Snapshot RPC) held at once; Snapshot beyond it is RESOURCE_EXHAUSTED.
    /// Snapshots live until DeleteSnapshot or the server's exit (they are not reaped), each with
    /// the memory of a session (see ListCases' snapshot_memory_bytes).
    #[arg(long, value_name = "N", default_value_t = 64)]
    max_snapshots: usize,
    /// Most memory all snapshots together may hold, MiB (their memory_bytes estimates);
    /// Snapshot beyond it is RESOURCE_EXHAUSTED.
    #[arg(long, value_name = "MIB", default_value_t = 4096)]
    max_snapshot_memory_mb: u64,
    /// Longest warm-up a Reset may ask for (scenario warmup_s), simulated seconds; beyond it the
    /// Reset is INVALID_ARGUMENT (reason LIMIT_EXCEEDED), as for every --max-* limit below.
    #[arg(long, value_name = "S", default_value_t = 600.0)]
    max_warmup_s: f64,
    /// Most integration steps of one request: of a Reset's warm-up (warmup_s /
    /// integration_step_s), or of one agent step (agent_step_s / integration_step_s).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    max_integration_steps: u64,
    /// Largest step limit of an episode (scenario max_steps).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    max_episode_steps: u32,
    /// Longest history window, agent steps: of the observation (observation_history_s) and of
    /// the reward (window_s), each divided by agent_step_s.
    #[arg(long, value_name = "N", default_value_t = 1_000)]
    max_history_steps: usize,
    /// Most monitored buses of a scenario.
    #[arg(long, value_name = "N", default_value_t = 4_096)]
    max_monitored_buses: usize,
    /// Most values of one observation (monitored buses x history samples). A StepBatch answer
    /// holds up to --max-batch-size observations.
    #[arg(long, value_name = "N", default_value_t = 20_000)]
    max_observation_size: usize,
    /// Most items of a scenario's disturbance (scheduled load changes, random_load_step buses, or random_contingency contingencies).
    #[arg(long, value_name = "N", default_value_t = 1_000)]
    max_disturbance_changes: usize,
    /// Most items of one StepBatch (also at most --max-sessions).
    #[arg(long, value_name = "N", default_value_t = 256)]
    max_batch_size: usize,
    /// Largest request message, bytes; a larger one is RESOURCE_EXHAUSTED (reason
    /// MESSAGE_TOO_LARGE).
    #[arg(long, value_name = "BYTES", default_value_t = 4 << 20)]
    max_message_bytes: usize,
    /// Longest wall time of one call, seconds: the deadline of a call that sets none (and the
    /// cap of a longer grpc-timeout). A Reset, Step or StepBatch past its deadline stops between
    /// two integration steps with DEADLINE_EXCEEDED.
    #[arg(long, value_name = "S", default_value_t = 300.0)]
    request_timeout: f64,
}

/// More simulation threads than this is a typo, not a machine.
const MAX_THREADS: usize = 4096;

/// The stop signal (SIGINT or SIGTERM). The handlers are installed here, when it is called (inside
/// the runtime, before the server binds), not when the future is first polled: a SIGTERM that
/// arrives right after "listening on" must stop the server gracefully, not kill it.
fn stop_signal() -> std::io::Result<impl std::future::Future<Output = ()>> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let mut term = signal(SignalKind::terminate())?;
        let mut int = signal(SignalKind::interrupt())?;
        Ok(async move {
            tokio::select! {
                _ = int.recv() => tracing::info!("SIGINT"),
                _ = term.recv() => tracing::info!("SIGTERM"),
            }
        })
    }
    #[cfg(not(unix))]
    {
        Ok(async {
            let _ = tokio::signal::ctrl_c().await;
        })
    }
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        // Colours only on a terminal: a log written to a file or a pipe stays plain text.
        .with_ansi(std::io::stderr().is_terminal())
        .init();
    if !(args.session_idle_timeout.is_finite() && args.session_idle_timeout > 0.0) {
        eprintln!("gridsim-server: --session-idle-timeout must be a positive number of seconds");
        return std::process::ExitCode::from(2);
    }
    if !(args.shutdown_grace.is_finite() && args.shutdown_grace >= 0.0) {
        eprintln!("gridsim-server: --shutdown-grace must be a number of seconds >= 0");
        return std::process::ExitCode::from(2);
    }
    if !(args.request_timeout.is_finite() && args.request_timeout > 0.0 && args.request_timeout <= 1e9) {
        eprintln!("gridsim-server: --request-timeout must be a positive number of seconds");
        return std::process::ExitCode::from(2);
    }
    if args.threads == 0 || args.threads > MAX_THREADS {
        eprintln!("gridsim-server: --threads must be in 1..={MAX_THREADS} (got {})", args.threads);
        return std::process::ExitCode::from(2);
    }
    let limits = gridsim::rpc::limits::Limits {
        max_warmup_s: args.max_warmup_s,
        max_integration_steps: args.max_integration_steps,
        max_episode_steps: args.max_episode_steps,
        max_history_steps: args.max_history_steps,
        max_monitored_buses: args.max_monitored_buses,
        max_observation_size: args.max_observation_size,
        max_disturbance_changes: args.max_disturbance_changes,
        max_batch_size: args.max_batch_size,
        max_snapshot_memory_bytes: args.max_snapshot_memory_mb.saturating_mul(1 << 20),
        max_message_bytes: args.max_message_bytes,
        request_timeout: Duration::from_secs_f64(args.request_timeout),
    };
    if let Err(e) = limits.validate() {
        eprintln!("gridsim-server: {e}");
        return std::process::ExitCode::from(2);
    }
    let config = ServerConfig {
        limits,
        threads: args.threads,
        max_snapshots: args.max_snapshots,
        shutdown_grace: Duration::from_secs_f64(args.shutdown_grace),
        listen: args.listen,
        case_dirs: args.case_dirs,
        max_sessions: args.max_sessions,
        session_idle_timeout: Duration::from_secs_f64(args.session_idle_timeout),
        tls_cert: args.tls_cert,
        tls_key: args.tls_key,
        http_listen: args.http,
        auth_token: args.auth_token.or_else(|| std::env::var("GRIDSIM_AUTH_TOKEN").ok()).filter(|t| !t.is_empty()),
    };
    let runtime = match tokio::runtime::Builder::new_multi_thread().enable_all().build() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("gridsim-server: cannot start the runtime: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(async {
        let stop = match stop_signal() {
            Ok(stop) => stop,
            Err(e) => {
                eprintln!("gridsim-server: cannot install the SIGTERM/SIGINT handlers: {e}");
                return Ok(Err(()));
            }
        };
        serve(
            config,
            |bound| {
                use std::io::Write;
                if let Some(http) = bound.http {
                    println!("gridsim-server http on {http}");
                }
                println!("gridsim-server listening on {}", bound.grpc);
                let _ = std::io::stdout().flush();
            },
            stop,
        )
        .await
        .map(Ok)
    });
    match result {
        Ok(Ok(())) => std::process::ExitCode::SUCCESS,
        Ok(Err(())) => std::process::ExitCode::FAILURE,
        Err(e) => {
            eprintln!("gridsim-server: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
