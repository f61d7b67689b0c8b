//! `octopus-energyplus-worker`, the API transport's process, as its parent
//! sees it: arguments in, frames through the shared page, an exit status
//! that says how it went.
//!
//! Being an integration test of this package also makes the workspace's
//! `cargo test` build the worker into its profile's folder (`target/release`
//! under scripts/test.sh), beside the `octopus`
//! and `octopus-agents` that the other packages' tests run with
//! `--transport api` (they find it there, as a user's install does).

use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use octopus_cosim::api::shared_page::{FromWorker, Shared, Waiting};
use octopus_cosim::api::{hand_over, library_beside, WORKER_NAME};
use octopus_cosim::EnergyPlus;

fn worker(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_octopus-energyplus-worker")).args(args).output().expect("the worker starts")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The API library of the EnergyPlus that `scripts/setup.sh` installs.
fn library() -> PathBuf {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let energyplus = runtime
        .block_on(EnergyPlus::locate(None))
        .unwrap_or_else(|error| panic!("these tests need the real EnergyPlus: {error}"));
    library_beside(&energyplus.binary).expect("the canmet EnergyPlus ships libenergyplusapi beside its binary")
}

#[test]
fn the_worker_is_built_under_the_name_octopus_looks_for() {
    let built = Path::new(env!("CARGO_BIN_EXE_octopus-energyplus-worker"));
    assert_eq!(built.file_name().unwrap(), WORKER_NAME);
}

#[test]
fn an_argument_the_worker_does_not_know_is_named_and_nothing_runs() {
    let output = worker(&["--library", "/nowhere/libenergyplusapi.so", "--frobnicate", "--", "in.idf"]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(stderr(&output).contains("unknown argument \"--frobnicate\""), "{}", stderr(&output));
    assert!(output.stdout.is_empty(), "no frame before the configuration is whole");
}

#[test]
fn a_file_that_is_not_the_energyplus_library_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("libenergyplusapi.so");
    std::fs::write(&fake, "not a shared object").unwrap();
    let log = dir.path().join("energyplus.log");
    let output = worker(&["--library", fake.to_str().unwrap(), "--log", log.to_str().unwrap(), "--", "in.idf"]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(stderr(&output).contains(fake.to_str().unwrap()), "{}", stderr(&output));
}

#[test]
fn a_worker_started_without_its_exchange_page_says_so_before_energyplus_runs() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("energyplus.log");
    let library = library();
    let output = worker(&["--library", library.to_str().unwrap(), "--log", log.to_str().unwrap(), "--", "in.idf"]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(stderr(&output).contains("no exchange page on descriptor 3"), "{}", stderr(&output));
    let logged = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(logged.is_empty(), "EnergyPlus never started, so it wrote nothing: {logged}");
}

/// EnergyPlus itself refuses the input: the parent hears it in one
/// `Finished` frame with EnergyPlus's code, and EnergyPlus's messages are
/// in the log and eplusout.err, where the parent quotes them from.
#[test]
fn energyplus_refusing_its_input_is_one_finished_frame_and_exit_status_1() {
    let dir = tempfile::tempdir().unwrap();
    let idf = dir.path().join("in.idf");
    std::fs::write(&idf, "Version, 25.2;\nZone, Lonely Zone, 0, 0, 0, 0, 1, 1;\nNot:An:Object, 1;\n").unwrap();
    let log = dir.path().join("energyplus.log");
    let library = library();
    let (mut shared, fd) = Shared::create(0, 0).unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_octopus-energyplus-worker"));
    command
        .args(["--library", library.to_str().unwrap(), "--log", log.to_str().unwrap(), "--"])
        .args(["--output-directory", dir.path().to_str().unwrap(), idf.to_str().unwrap()])
        .current_dir(dir.path())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    hand_over(&mut command, fd.as_raw_fd(), None);
    let child = command.spawn().expect("the worker starts");
    let far = Instant::now() + Duration::from_secs(60);
    let frame = shared.wait_frame(Waiting::Sleep, far, || None::<()>).expect("a frame");
    let output = child.wait_with_output().unwrap();

    assert_eq!(output.status.code(), Some(1), "{}", stderr(&output));
    match frame {
        FromWorker::Finished { code, clean } => {
            assert_ne!(code, 0, "EnergyPlus's own failure code");
            assert!(clean, "nothing stopped it: it ended by itself");
        }
        step => panic!("no step before the input is read: {step:?}"),
    }
    assert!(output.stdout.is_empty(), "nothing on stdout: the frames go through the shared page");
    let err = std::fs::read_to_string(dir.path().join("eplusout.err")).expect("EnergyPlus wrote eplusout.err");
    assert!(err.contains("\"Not:An:Object\" is not a valid Object Type"), "{err}");
    assert!(err.contains("**  Fatal  **"), "{err}");
}
