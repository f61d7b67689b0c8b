//! `octopus serve` as a person uses it: the command it prints runs as
//! printed, and a client that never speaks or stalls ends it in time. These
//! run the real binary (and, for the printed command, the real EnergyPlus).

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::exit_within;

fn serve(dir: &std::path::Path, extra: &[&str]) -> (Child, std::sync::mpsc::Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_octopus"))
        .args(["serve", "--workdir", dir.to_str().unwrap(), "--period", "1/9-1/9"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("octopus starts");
    let stdout = child.stdout.take().unwrap();
    let (lines, received) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if lines.send(line).is_err() {
                break;
            }
        }
    });
    (child, received)
}

/// The first printed line that `pick` accepts.
fn printed(lines: &std::sync::mpsc::Receiver<String>, pick: impl Fn(&str) -> Option<String>) -> String {
    loop {
        let line = lines.recv_timeout(Duration::from_secs(60)).expect("serve prints its banner");
        if let Some(found) = pick(&line) {
            return found;
        }
    }
}

fn port(lines: &std::sync::mpsc::Receiver<String>) -> u16 {
    printed(lines, |line| line.strip_prefix("octopus: port ").map(str::to_owned)).parse().unwrap()
}

#[test]
fn the_printed_command_runs_as_printed() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path().join("office");
    let (mut child, lines) = serve(&dir, &[]);
    let command = printed(&lines, |line| line.strip_prefix("  ").filter(|c| c.starts_with("cd ")).map(str::to_owned));
    assert!(!command.contains("WEATHER"), "the weather is a real file: {command}");
    // A plain shell elsewhere, with nothing of the project on its PATH.
    let status = Command::new("sh")
        .args(["-c", &command])
        .current_dir(scratch.path())
        .env("PATH", "/usr/bin:/bin")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "{command} failed: {status}");
    let (status, _, stderr) = exit_within(&mut child, Duration::from_secs(60));
    assert!(status.success(), "serve failed: {stderr}");
    let table: Vec<String> = lines.try_iter().collect();
    assert!(table.iter().any(|l| l.starts_with("octopus serve: octopus_office")), "{table:?}");
    assert!(table.iter().any(|l| l.contains("steps 96 (40 occupied)")), "{table:?}");
}

#[test]
fn a_client_that_never_speaks_ends_serve_within_the_first_message_timeout() {
    let scratch = tempfile::tempdir().unwrap();
    let (mut child, lines) = serve(&scratch.path().join("silent"), &["--first-message-timeout", "2"]);
    let _client = TcpStream::connect(("127.0.0.1", port(&lines))).unwrap();
    let (status, waited, stderr) = exit_within(&mut child, Duration::from_secs(20));
    assert!(!status.success());
    assert!(waited < Duration::from_secs(2 + 3), "ended after {waited:?}");
    assert!(stderr.contains("at exchange 0: no message from EnergyPlus within 2s"), "{stderr}");
}

#[test]
fn a_client_that_stalls_after_some_exchanges_ends_serve_within_the_read_timeout() {
    let scratch = tempfile::tempdir().unwrap();
    let (mut child, lines) = serve(&scratch.path().join("stall"), &["--read-timeout", "1"]);
    let mut client = TcpStream::connect(("127.0.0.1", port(&lines))).unwrap();
    client.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut replies = BufReader::new(client.try_clone().unwrap());
    // Three exchanges of the office's 22 outputs, then silence.
    for step in 0..3 {
        let values = vec!["1.0"; 22].join(" ");
        writeln!(client, "2 0 22 0 0 {} {values}", step * 900).unwrap();
        let mut reply = String::new();
        replies.read_line(&mut reply).unwrap();
        assert!(reply.starts_with("2 0 5 0 0 "), "reply {reply:?}");
    }
    let stalled = Instant::now();
    let (status, _, stderr) = exit_within(&mut child, Duration::from_secs(20));
    assert!(!status.success());
    assert!(stalled.elapsed() < Duration::from_secs(1 + 5), "ended {:?} after the stall", stalled.elapsed());
    assert!(stderr.contains("at exchange 3 (t = 1800 s): no message from EnergyPlus within 1s"), "{stderr}");
}
