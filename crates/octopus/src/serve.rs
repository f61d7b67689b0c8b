//! `octopus serve`: prepare a folder and wait for an EnergyPlus that a
//! person starts in it, with the command to paste.

use std::path::Path;

use anyhow::{ensure, Context, Result};
use octopus_building::BuildingController;
use octopus_cosim::energyplus::{locate_validator_python, prepare_dir, serve_prepared, validate_variables_cfg};
use octopus_cosim::EnergyPlus;

use crate::cli::{Common, ServeArgs};
use crate::run::{finish, resolve, Resolved};
use octopus_env::config::{self, seconds, session_options, ConfigFile, CALENDAR_YEAR};
use octopus_env::report::RunInfo;
use octopus_env::simulation::{building_setup, controllable_model, policy, wiring};

/// In serve mode a person starts EnergyPlus, so wait longer.
const DEFAULT_SERVE_CONNECT_TIMEOUT_S: f64 = 3600.0;

async fn locate(common: &Common, config: &ConfigFile) -> Result<EnergyPlus> {
    let explicit = common.energyplus.as_deref().or(config.energyplus.path.as_deref());
    let energyplus = EnergyPlus::locate(explicit).await?;
    tracing::info!(binary = %energyplus.binary.display(), version = %energyplus.version, found_by = energyplus.found_by, "found EnergyPlus");
    Ok(energyplus)
}

/// A word for `sh`, single-quoted.
fn shell_quote(word: &str) -> String {
    format!("'{}'", word.replace('\'', "'\\''"))
}

/// The command `serve` prints: pasted into a shell, it starts EnergyPlus in
/// `dir` on `weather`, on CPU `cpu` (the one the session keeps to) if given.
fn serve_command(dir: &Path, weather: &Path, cpu: Option<usize>) -> String {
    format!(
        "cd {} && . ./energyplus-env.sh && {}energyplus -w {} -d out in.idf",
        shell_quote(&dir.display().to_string()),
        cpu.map(|cpu| format!("taskset -c {cpu} ")).unwrap_or_default(),
        shell_quote(&weather.display().to_string())
    )
}

pub async fn command(args: ServeArgs) -> Result<()> {
    ensure!(
        args.common.exchange.transport.is_none_or(|t| t == octopus_env::config::TransportChoice::Bcvtb),
        "serve speaks BCVTB to an EnergyPlus you start (which may be one without the API): --transport does not apply"
    );
    let resolved = resolve(&args.common)?;
    let Resolved { config, model, .. } = &resolved;
    // The version decides the schedule-name suffix; without a findable
    // EnergyPlus the 25.x rule applies (and the config can override it).
    let energyplus = match locate(&args.common, config).await {
        Ok(energyplus) => Some(energyplus),
        Err(error) => {
            tracing::warn!(%error, "EnergyPlus version unknown; assuming 25.x schedule names");
            None
        }
    };
    let python = locate_validator_python()?;
    let period_choice = args.common.period.clone().or_else(|| config.period.clone());
    let (copy, period) = controllable_model(
        model,
        period_choice.as_deref(),
        energyplus.as_ref(),
        config.energyplus.keep_output.unwrap_or(false),
        octopus_idf::Interface::Bcvtb,
    )?;
    let (policy, label) = policy(&resolved.controller, model, None)?;
    let mut controller = config.with_fallback(BuildingController::new(building_setup(model, config, &period)?, policy));
    let wiring = wiring(model, config, energyplus.as_ref().map(|e| e.version));
    let prepared = prepare_dir(&args.workdir, &wiring, &python).await?;
    validate_variables_cfg(&prepared, &python).await?;
    let dir = prepared.dir.clone();
    let idf = dir.join("in.idf");
    std::fs::write(&idf, copy).with_context(|| format!("cannot write {}", idf.display()))?;
    let choice =
        args.weather.clone().or_else(|| config.weather.clone()).unwrap_or_else(|| model.default_weather.clone());
    config::check_weather(&choice)?;
    let (weather, _) = config::weather(&choice, &config::project_root());
    let weather = weather.canonicalize().with_context(|| format!("cannot resolve {}", weather.display()))?;
    let env_file = dir.join("energyplus-env.sh");
    // The java stand-in first, then the EnergyPlus that Octopus found, so that
    // the printed command runs the same EnergyPlus `octopus run` would.
    let mut path = vec![shell_quote(&prepared.bcvtb.bin.display().to_string())];
    if let Some(folder) = energyplus.as_ref().and_then(|e| e.binary.canonicalize().ok()?.parent().map(Path::to_owned)) {
        path.push(shell_quote(&folder.display().to_string()));
    }
    std::fs::write(
        &env_file,
        format!(
            "# Source this before starting EnergyPlus in {dir}\nexport BCVTB_HOME={home}\nexport PATH={path}:\"$PATH\"\n",
            dir = dir.display(),
            home = shell_quote(&prepared.bcvtb.home.display().to_string()),
            path = path.join(":"),
        ),
    )
    .with_context(|| format!("cannot write {}", env_file.display()))?;
    // This session runs on this thread; the EnergyPlus the user starts keeps
    // to the same CPU through the printed command's taskset, where there is one.
    let pinning = octopus_env::simulation::pinning(config.energyplus.pin.unwrap_or_default());
    let cpu = pinning.cpu.filter(|_| octopus_cosim::energyplus::find_on_path("taskset").is_some());
    let _pinned = cpu.and_then(octopus_env::simulation::PinnedThread::to);
    println!("octopus: listening on {} for {}", prepared.address, model.name);
    println!("octopus: port {}", prepared.address.port());
    println!(
        "octopus: start EnergyPlus in {dir}:\n  {command}",
        dir = dir.display(),
        command = serve_command(&dir, &weather, cpu),
    );
    let connect = args.common.connect_timeout.or(config.timeouts.connect_s).unwrap_or(DEFAULT_SERVE_CONNECT_TIMEOUT_S);
    let options =
        session_options(config.timeouts.first_message_s, args.common.read_timeout.or(config.timeouts.read_s))?;
    let record = crate::run::recording(
        &args.common,
        &resolved.model_path,
        model,
        &choice,
        period_choice.as_deref(),
        &resolved.controller,
        config,
    )?;
    let served = serve_prepared(
        prepared,
        &wiring.spec,
        seconds(connect, "the connect timeout")?,
        &options,
        record,
        &mut controller,
    )
    .await
    .with_context(|| format!("serving {} in {}", model.name, dir.display()))?;
    let period_label = format!("{} {CALENDAR_YEAR}", period.name);
    let info = RunInfo {
        model: &model.name,
        weather: "as EnergyPlus was started",
        period: &period_label,
        controller: &label,
        mode: "serve",
        energyplus: energyplus.map(|e| e.version.to_string()),
        dir: &dir,
        timing: None,
    };
    finish(&info, &controller, &served.summary, args.common.json)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_for_sh() {
        let cases = [("/tmp/office", "'/tmp/office'"), ("it's here", "'it'\\''s here'"), ("", "''")];
        for (word, quoted) in cases {
            assert_eq!(shell_quote(word), quoted);
        }
        assert_eq!(
            serve_command(Path::new("/tmp/a b"), Path::new("/w/c.epw"), None),
            "cd '/tmp/a b' && . ./energyplus-env.sh && energyplus -w '/w/c.epw' -d out in.idf"
        );
        assert_eq!(
            serve_command(Path::new("/tmp/o"), Path::new("/w/c.epw"), Some(1)),
            "cd '/tmp/o' && . ./energyplus-env.sh && taskset -c 1 energyplus -w '/w/c.epw' -d out in.idf"
        );
    }
}
