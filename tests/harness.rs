//! Shared pieces of the integration tests: the fake EnergyPlus that plays a
//! recorded trace over TCP, a one-session server, and access to the real
//! EnergyPlus and the bundled test zone.

use std::net::{Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};

use octopus_bcvtb::config::{Input, OutputVariable};
use octopus_control::Controller;
use octopus_cosim::connection::Connection;
use octopus_cosim::session::run_session;
use octopus_cosim::trace::{read_trace, Recorder, TraceLine};
use octopus_cosim::{EnergyPlus, InputSpec, SessionError, SessionOptions, SessionSpec, SessionSummary};
use tokio::net::{TcpListener, TcpStream};
use tokio::task::JoinHandle;

/// The checkout's root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ sits in the checkout").to_owned()
}

/// A trace under `tests/traces`.
pub fn trace(name: &str) -> Vec<TraceLine> {
    read_trace(&repo_root().join("tests/traces").join(name)).expect("the recorded trace reads")
}

/// What the bundled test zone exchanges (energyplus_models/test_zone/test_zone.toml).
pub fn test_zone_spec() -> SessionSpec {
    let input = |schedule: &str, min, max| InputSpec { input: Input::Schedule(schedule.into()), min, max };
    let output = |key: &str, name: &str| OutputVariable { key: key.into(), name: name.into() };
    SessionSpec {
        inputs: vec![input("HtgSP", 10.0, 30.0), input("ClgSP", 18.0, 40.0)],
        outputs: vec![
            output("Environment", "Site Outdoor Air Drybulb Temperature"),
            output("ZONE ONE", "Zone Mean Air Temperature"),
            output("ZONE ONE Ideal Loads", "Zone Ideal Loads Supply Air Total Heating Energy"),
            output("ZONE ONE Ideal Loads", "Zone Ideal Loads Supply Air Total Cooling Energy"),
        ],
    }
}

/// Starts a server for one session on 127.0.0.1 port 0, as `octopus serve`
/// does, and returns its address and the session's outcome to await.
pub async fn serve_once<C: Controller + 'static>(
    spec: SessionSpec,
    mut controller: C,
    options: SessionOptions,
    record: Option<PathBuf>,
) -> (SocketAddr, JoinHandle<Result<SessionSummary, SessionError>>) {
    let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).await.expect("bind on loopback");
    let address = listener.local_addr().unwrap();
    controller.start(&spec.layout()).expect("the controller fits the test zone");
    let session = tokio::spawn(async move {
        let (stream, _) = listener.accept().await.expect("a client connects");
        let mut recorder = record.map(|path| Recorder::create(&path, false).expect("create the trace"));
        let mut connection = Connection::new(stream, options.max_line);
        let outcome = run_session(&mut connection, &spec, &mut controller, &options, recorder.as_mut()).await;
        if let Some(recorder) = recorder {
            recorder.finish().unwrap();
        }
        outcome
    });
    (address, session)
}

pub use octopus_cosim::replay::{Divergence, Replayed};

/// The fake EnergyPlus: connects to `address` and plays EnergyPlus's side of
/// `trace`, checking every server line against the recorded one.
pub async fn play(trace: &[TraceLine], address: SocketAddr) -> Result<Replayed, Divergence> {
    let stream = TcpStream::connect(address).await.expect("connect to the server");
    stream.set_nodelay(true).unwrap();
    octopus_cosim::replay::play(trace, stream).await
}

/// The real EnergyPlus. Panics, failing the test, when it cannot be found:
/// these tests must not pass by skipping. `scripts/setup.sh` installs it.
pub async fn energyplus() -> EnergyPlus {
    match EnergyPlus::locate(None).await {
        Ok(energyplus) => energyplus,
        Err(error) => panic!("these tests need the real EnergyPlus: {error}"),
    }
}

/// The Python that validates variables.cfg; panics like [`energyplus`].
pub async fn validator_python() -> PathBuf {
    match octopus_cosim::energyplus::locate_validator_python() {
        Ok(python) => python,
        Err(error) => panic!("these tests need the variables.cfg validator: {error}"),
    }
}

/// The bundled weather file: Chicago O'Hare TMY3.
pub fn chicago() -> PathBuf {
    repo_root().join("weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw")
}

/// A copy of the test zone's IDF in `dir` whose run period is 1 January to
/// `last_day` January, with `edit` applied to its text.
pub fn test_zone_idf(dir: &Path, last_day: u32, edit: impl FnOnce(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(repo_root().join("energyplus_models/test_zone/test_zone.idf")).unwrap();
    let marker = "  31,                      !- End Day of Month";
    assert!(text.contains(marker), "the test zone's run period has changed; update the test harness");
    let text = text.replace(marker, &format!("  {last_day},                       !- End Day of Month"));
    let path = dir.join("test_zone_short.idf");
    std::fs::write(&path, edit(text)).unwrap();
    path
}
