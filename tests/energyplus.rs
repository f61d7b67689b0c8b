//! Co-simulation with the real EnergyPlus 25.2: a clean run, and each way a
//! run can fail. These tests fail, never skip, when EnergyPlus is missing
//! (`scripts/setup.sh` installs it).

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::time::{Duration, Instant};

use harness::{chicago, energyplus, test_zone_idf, test_zone_spec, validator_python};
use octopus_control::{ControlError, Controller, Setback, Step};
use octopus_cosim::bcvtb_home::BcvtbHome;
use octopus_cosim::energyplus::run_energyplus;
use octopus_cosim::{EnergyPlus, ModelInput, RunError, RunPlan, SessionErrorKind, SessionOptions, Version, Wiring};

fn plan(idf: &Path, dir: &Path, energyplus: &EnergyPlus) -> RunPlan {
    RunPlan {
        idf: ModelInput::File(idf.to_owned()),
        weather: chicago(),
        dir: dir.to_owned(),
        wiring: Wiring { spec: test_zone_spec(), schedule_suffix: energyplus.version.schedule_suffix().into() },
        connect_timeout: Duration::from_secs(60),
        session: SessionOptions { read_timeout: Duration::from_secs(20), ..Default::default() },
        record: None,
    }
}

/// Sends `signal` to the EnergyPlus whose command line names `dir`, at the
/// exchange `at`, then carries on like the setback controller.
struct SignalAt {
    at: u64,
    signal: &'static str,
    dir: String,
    inner: Setback,
}

impl Controller for SignalAt {
    fn decide(&mut self, step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError> {
        if step.index == self.at {
            let status = std::process::Command::new("pkill").args([self.signal, "-f", &self.dir]).status().unwrap();
            assert!(status.success(), "pkill found the EnergyPlus of {}", self.dir);
        }
        self.inner.decide(step, inputs)
    }
}

fn still_running(dir: &str) -> bool {
    std::process::Command::new("pgrep").args(["-f", dir]).status().unwrap().success()
}

#[tokio::test]
async fn a_three_day_run_completes_with_one_exchange_per_zone_step() {
    let energyplus = energyplus().await;
    assert_eq!((energyplus.version.major, energyplus.version.minor), (25, 2));
    let scratch = tempfile::tempdir().unwrap();
    let idf = test_zone_idf(scratch.path(), 3, |text| text);
    let run_dir = scratch.path().join("run");
    let mut controller = Setback::office_default();
    let report =
        run_energyplus(&energyplus, &plan(&idf, &run_dir, &energyplus), &validator_python().await, &mut controller)
            .await
            .expect("the run completes");
    assert_eq!(report.summary.steps, 3 * 96);
    assert_eq!(report.summary.exchanges, 3 * 96 + 1);
    assert_eq!(report.summary.last_time, 3.0 * 86400.0);
    assert_eq!(report.summary.clamped, 0);
    // EnergyPlus ran in the run directory and left its files there.
    for file in ["socket.cfg", "variables.cfg", "eplusout.err", "eplusout.eso", "energyplus.log"] {
        assert!(run_dir.join(file).is_file(), "{file} is in the run directory");
    }
    let err = std::fs::read_to_string(run_dir.join("eplusout.err")).unwrap();
    assert!(err.contains("EnergyPlus Completed Successfully"), "{err}");
}

#[tokio::test]
async fn energyplus_killed_mid_run_is_an_error_and_leaves_no_process() {
    let energyplus = energyplus().await;
    let scratch = tempfile::tempdir().unwrap();
    let idf = test_zone_idf(scratch.path(), 3, |text| text);
    let run_dir = scratch.path().join("killed");
    let dir = run_dir.to_string_lossy().into_owned();
    let mut controller = SignalAt { at: 100, signal: "-KILL", dir: dir.clone(), inner: Setback::office_default() };
    let error =
        run_energyplus(&energyplus, &plan(&idf, &run_dir, &energyplus), &validator_python().await, &mut controller)
            .await
            .expect_err("a killed EnergyPlus fails the run");
    let RunError::Session { source, status, .. } = &error else { panic!("{error:?}") };
    assert!(matches!(source.kind, SessionErrorKind::ClosedBeforeEnd | SessionErrorKind::Read(_)), "{source:?}");
    assert!(source.exchange >= 100);
    assert_eq!(status.and_then(|s| s.signal()), Some(9), "EnergyPlus was reaped with its SIGKILL status");
    assert!(!still_running(&dir));
}

#[tokio::test]
async fn a_stalled_energyplus_times_out_and_is_killed() {
    let energyplus = energyplus().await;
    let scratch = tempfile::tempdir().unwrap();
    let idf = test_zone_idf(scratch.path(), 3, |text| text);
    let run_dir = scratch.path().join("stalled");
    let dir = run_dir.to_string_lossy().into_owned();
    let mut plan = plan(&idf, &run_dir, &energyplus);
    plan.session.read_timeout = Duration::from_secs(1);
    let mut controller = SignalAt { at: 50, signal: "-STOP", dir: dir.clone(), inner: Setback::office_default() };
    let started = Instant::now();
    let error = run_energyplus(&energyplus, &plan, &validator_python().await, &mut controller)
        .await
        .expect_err("a stalled EnergyPlus fails the run");
    let RunError::Session { source, status, .. } = &error else { panic!("{error:?}") };
    assert!(matches!(source.kind, SessionErrorKind::Timeout(t) if t == Duration::from_secs(1)), "{source:?}");
    assert_eq!(source.exchange, 51);
    assert_eq!(status.and_then(|s| s.signal()), Some(9));
    assert!(started.elapsed() < Duration::from_secs(30));
    assert!(!still_running(&dir));
}

#[tokio::test]
async fn an_idf_with_a_typo_fails_before_connecting_quoting_eplusout_err() {
    let energyplus = energyplus().await;
    let scratch = tempfile::tempdir().unwrap();
    let idf = test_zone_idf(scratch.path(), 3, |text| {
        text.replacen("ZoneControl:Thermostat,", "ZoneControl:Thermostatt,", 1)
    });
    let run_dir = scratch.path().join("typo");
    let started = Instant::now();
    let error = run_energyplus(
        &energyplus,
        &plan(&idf, &run_dir, &energyplus),
        &validator_python().await,
        &mut Setback::office_default(),
    )
    .await
    .expect_err("a broken IDF fails the run");
    let RunError::ExitedBeforeConnecting { status, errors } = &error else { panic!("{error:?}") };
    assert!(!status.success());
    assert!(errors.iter().any(|l| l.contains("** Severe  **") && l.contains("ZoneControl:Thermostatt")), "{errors:#?}");
    assert!(errors.iter().any(|l| l.contains("**  Fatal  **")), "{errors:#?}");
    assert!(error.to_string().contains("eplusout.err says:"));
    assert!(started.elapsed() < Duration::from_secs(30), "no wait for the connect timeout");
}

#[tokio::test]
async fn a_missing_weather_file_is_named_before_energyplus_starts() {
    let energyplus = energyplus().await;
    let scratch = tempfile::tempdir().unwrap();
    let idf = test_zone_idf(scratch.path(), 3, |text| text);
    let mut plan = plan(&idf, &scratch.path().join("run"), &energyplus);
    plan.weather = scratch.path().join("nowhere.epw");
    let error = run_energyplus(&energyplus, &plan, &validator_python().await, &mut Setback::office_default())
        .await
        .expect_err("no weather, no run");
    assert!(error.to_string().starts_with("cannot find the weather file"), "{error}");
    assert!(error.to_string().contains("nowhere.epw"), "{error}");
}

#[tokio::test]
async fn an_energyplus_that_never_connects_times_out_and_is_reaped() {
    let scratch = tempfile::tempdir().unwrap();
    let fake = scratch.path().join("energyplus");
    std::fs::write(&fake, "#!/bin/sh\nexec sleep 60\n").unwrap();
    std::fs::set_permissions(&fake, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let sleeper = EnergyPlus { binary: fake, version: Version { major: 25, minor: 2, patch: 0 }, found_by: "test" };
    let idf = test_zone_idf(scratch.path(), 3, |text| text);
    let run_dir = scratch.path().join("silent");
    let mut plan = plan(&idf, &run_dir, &sleeper);
    plan.connect_timeout = Duration::from_secs(1);
    let started = Instant::now();
    let error = run_energyplus(&sleeper, &plan, &validator_python().await, &mut Setback::office_default())
        .await
        .expect_err("no connection, no run");
    assert!(matches!(error, RunError::NeverConnected { within, .. } if within == Duration::from_secs(1)), "{error:?}");
    assert!(started.elapsed() < Duration::from_secs(10));
    assert!(!still_running(&run_dir.to_string_lossy()));
}

#[tokio::test]
async fn the_java_stand_in_really_validates_variables_cfg_against_the_dtd() {
    let python = validator_python().await;
    let scratch = tempfile::tempdir().unwrap();
    let home = BcvtbHome::create(scratch.path(), &python).unwrap();
    let validate = |cfg: &str| {
        let file = scratch.path().join("variables.cfg");
        std::fs::write(&file, cfg).unwrap();
        std::process::Command::new(home.bin.join("java"))
            .arg("-jar")
            .arg(home.home.join("lib/xml/build/jar/DTDValidator.jar"))
            .arg(&file)
            .arg(home.home.join("lib/xml/"))
            .output()
            .unwrap()
    };
    let spec = test_zone_spec();
    let good = octopus_bcvtb::config::variables_cfg(&octopus_bcvtb::config::Variables {
        inputs: spec.inputs.iter().map(|i| i.input.clone()).collect(),
        outputs: spec.outputs.clone(),
    });
    assert!(validate(&good).status.success());
    for bad in [
        good.replace("source=\"Ptolemy\"", "source=\"Matlab\""),
        good.replace("<EnergyPlus schedule", "<EnergyPIus schedule"),
        good.replace("</BCVTB-variables>", ""),
    ] {
        let output = validate(&bad);
        assert!(!output.status.success(), "{bad}");
        assert!(!output.stderr.is_empty());
    }
    let other = std::process::Command::new(home.bin.join("java")).arg("-version").output().unwrap();
    assert!(!other.status.success(), "the stand-in runs nothing but the validator");
}

/// Runs the stand-in `java` of `home` on `file` as EnergyPlus does.
fn java(home: &BcvtbHome, file: &Path) -> std::process::Output {
    std::process::Command::new(home.bin.join("java"))
        .arg("-jar")
        .arg(home.home.join("lib/xml/build/jar/DTDValidator.jar"))
        .arg(file)
        .arg(home.home.join("lib/xml/"))
        .output()
        .unwrap()
}

#[test]
fn the_java_stand_in_passes_the_copy_octopus_validated_without_a_python() {
    // No Python at all behind this stand-in: only the shortcut can pass.
    let scratch = tempfile::tempdir().unwrap();
    let home = BcvtbHome::create(scratch.path(), Path::new("/nonexistent/python3")).unwrap();
    let spec = test_zone_spec();
    let good = octopus_bcvtb::config::variables_cfg(&octopus_bcvtb::config::Variables {
        inputs: spec.inputs.iter().map(|i| i.input.clone()).collect(),
        outputs: spec.outputs.clone(),
    });
    let file = scratch.path().join("variables.cfg");
    std::fs::write(&file, &good).unwrap();
    assert!(!java(&home, &file).status.success(), "nothing validated yet, and no Python to validate with");
    home.mark_validated(&good).unwrap();
    assert!(java(&home, &file).status.success(), "the validated copy passes at once");
    std::fs::write(&file, good.replace("ZONE ONE", "ZONE TWO")).unwrap();
    assert!(!java(&home, &file).status.success(), "an edited file is validated again");
}

#[tokio::test]
async fn a_validator_python_without_lxml_is_named_before_the_session() {
    let energyplus = energyplus().await;
    let scratch = tempfile::tempdir().unwrap();
    // The venv's Python without its site-packages: no lxml.
    let python = scratch.path().join("python-without-lxml");
    std::fs::write(&python, format!("#!/bin/sh\nexec '{}' -I -S \"$@\"\n", validator_python().await.display()))
        .unwrap();
    std::fs::set_permissions(&python, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let idf = test_zone_idf(scratch.path(), 1, |text| text);
    let mut plan = plan(&idf, &scratch.path().join("run"), &energyplus);
    // A variables.cfg no other test writes, so that this process has not
    // validated it before.
    plan.wiring.spec.outputs.reverse();
    let error =
        run_energyplus(&energyplus, &plan, &python, &mut Setback::office_default()).await.expect_err("no lxml, no run");
    let message = error.to_string();
    assert!(matches!(error, RunError::NoValidator { .. }), "{error:?}");
    assert!(message.contains("cannot import lxml") && message.contains("python-without-lxml"), "{message}");
    assert!(!still_running(&plan.dir.to_string_lossy()));
}

#[tokio::test]
async fn a_controller_that_does_not_fit_fails_before_energyplus_starts() {
    let energyplus = energyplus().await;
    let scratch = tempfile::tempdir().unwrap();
    let idf = test_zone_idf(scratch.path(), 3, |text| text);
    let run_dir = scratch.path().join("misfit");
    let mut three_values = octopus_control::Fixed::new(vec![20.0, 25.0, 1.0]);
    let error =
        run_energyplus(&energyplus, &plan(&idf, &run_dir, &energyplus), &validator_python().await, &mut three_values)
            .await
            .expect_err("three values for two inputs");
    assert!(matches!(error, RunError::Controller(_)), "{error:?}");
    assert!(!run_dir.exists(), "nothing was prepared or spawned");
}
