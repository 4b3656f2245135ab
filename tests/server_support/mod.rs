//! Starts the real `gridsim-server` binary on a free loopback port and connects the generated
//! client to it.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

pub use gridsim::rpc::pb;
pub use pb::grid_sim_client::GridSimClient;
use tonic::transport::Channel;

/// A running server; killed when dropped.
pub struct TestServer {
    pub child: Child,
    pub addr: String,
    /// The HTTP listener's address when started with `--http`.
    pub http_addr: Option<String>,
}

impl TestServer {
    /// Starts the server with extra flags and waits for its "listening on" line.
    pub fn start(args: &[&str]) -> Self {
        Self::start_with_env(args, &[])
    }

    /// As [`TestServer::start`], with extra environment variables.
    pub fn start_with_env(args: &[&str], env: &[(&str, &str)]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_gridsim-server"))
            .args(["--listen", "127.0.0.1:0"])
            .args(args)
            .envs(env.iter().copied())
            .env("RUST_LOG", std::env::var("RUST_LOG").unwrap_or_else(|_| "warn".into()))
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start gridsim-server");
        let stdout = child.stdout.take().unwrap();
        let mut lines = BufReader::new(stdout).lines();
        let mut http_addr = None;
        let addr = loop {
            let line = lines.next().expect("gridsim-server exited before listening").expect("read stdout");
            if let Some(a) = line.strip_prefix("gridsim-server http on ") {
                http_addr = Some(a.trim().to_string());
            }
            if let Some(a) = line.strip_prefix("gridsim-server listening on ") {
                break a.trim().to_string();
            }
        };
        // Keep draining stdout so the server never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        Self { child, addr, http_addr }
    }

    pub fn url(&self) -> String {
        format!("http://{}", self.addr)
    }

    pub async fn channel(&self) -> Channel {
        Channel::from_shared(self.url()).unwrap().connect().await.expect("connect")
    }

    pub async fn client(&self) -> GridSimClient<Channel> {
        GridSimClient::new(self.channel().await)
    }

    /// Sends SIGTERM and waits for the exit status.
    pub fn terminate(&mut self) -> std::process::ExitStatus {
        let pid = self.child.id().to_string();
        Command::new("kill").args(["-TERM", &pid]).status().expect("kill -TERM");
        self.child.wait().expect("wait")
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn reset_request(case: &str, seed: u64) -> pb::ResetRequest {
    pb::ResetRequest { case: case.into(), seed, ..Default::default() }
}

/// Resets a 9-bus episode and returns (session id, initial Vrefs).
pub async fn reset_ieee9(client: &mut GridSimClient<Channel>, seed: u64) -> (String, Vec<f64>) {
    let r = client.reset(reset_request("ieee9", seed)).await.expect("reset").into_inner();
    let aref = r.action_bounds.iter().map(|b| b.initial_vref).collect();
    (r.session_id, aref)
}
