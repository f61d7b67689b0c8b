//! What a trace says of the run that recorded it: the model (its
//! description and a hash of what it names), the weather, the run period
//! and its year, the controller and the settings the controller ran with.
//! `octopus replay TRACE` builds the same controller from it with no flags;
//! a flag given overrides its part, and a mismatch names the overrides that
//! changed the calendar or the model.
//!
//! Paths under the project are kept relative to its root, so that a trace
//! recorded in one checkout replays in another.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::config::{self, ConfigFile, ControllerEntry, FallbackChoice, Period, RewardEntry, CALENDAR_YEAR};

/// A trace's context, as its `# context: ` header line holds it (JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceContext {
    /// The model's name, as reports give it.
    pub model_name: String,
    /// Its description (TOML), relative to the project root when under it.
    pub model: PathBuf,
    /// SHA-256 of the description and of the IDF it names, as recorded.
    pub model_sha256: String,
    /// A bundled weather name or an EPW's path.
    pub weather: String,
    /// The run period as `M/D-M/D`, the days as they ran.
    pub period: String,
    /// The calendar year the period's days fell in.
    pub year: i32,
    pub controller: ControllerEntry,
    pub reward: RewardEntry,
    pub fallback: FallbackChoice,
}

impl TraceContext {
    /// The context of a run of `model_path` under `config`'s settings.
    pub fn of(
        model_path: &Path,
        model: &config::Model,
        weather: &str,
        period: &Period,
        controller: &ControllerEntry,
        config: &ConfigFile,
    ) -> Result<TraceContext> {
        let root = config::project_root();
        let mut controller = controller.clone();
        if let Some(checkpoint) = controller.checkpoint_mut() {
            *checkpoint = under_root(checkpoint, &root);
        }
        let (weather_file, _) = config::weather(weather, &root);
        let bundled = config::WEATHER.iter().any(|(name, _, _)| *name == weather);
        Ok(TraceContext {
            model_name: model.name.clone(),
            model: under_root(model_path, &root),
            model_sha256: model_hash(model_path, model)?,
            weather: if bundled { weather.to_owned() } else { absolute(&weather_file).display().to_string() },
            period: period_days(period),
            year: CALENDAR_YEAR,
            controller,
            reward: config.reward.clone(),
            fallback: config.fallback.unwrap_or_default(),
        })
    }

    /// The header line's text.
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("a trace context serialises")
    }

    /// The context in `trace`'s header, if it has one (traces recorded
    /// before there was one have none).
    pub fn read(trace: &Path) -> Result<Option<TraceContext>> {
        let Some(line) = octopus_cosim::trace::read_context(trace)? else { return Ok(None) };
        let context = serde_json::from_str(&line)
            .with_context(|| format!("{}: the trace's context cannot be read", trace.display()))?;
        Ok(Some(context))
    }

    /// The run configuration it stands for, paths resolved from the
    /// project root: what `replay` starts from when no `--config` is given.
    pub fn config(&self) -> ConfigFile {
        let root = config::project_root();
        let mut controller = self.controller.clone();
        if let Some(checkpoint) = controller.checkpoint_mut() {
            *checkpoint = root.join(&*checkpoint);
        }
        ConfigFile {
            model: Some(root.join(&self.model)),
            weather: Some(self.weather.clone()),
            period: Some(self.period.clone()),
            controller: Some(controller),
            reward: self.reward.clone(),
            fallback: Some(self.fallback),
            ..ConfigFile::default()
        }
    }

    /// One line for the user: what the recording ran.
    pub fn summary(&self) -> String {
        format!(
            "{} ({}), {}, {} {}, controller {}",
            self.model_name,
            self.model.display(),
            self.weather,
            self.period,
            self.year,
            serde_json::to_string(&self.controller).expect("a controller serialises")
        )
    }
}

/// SHA-256 over the model description and the IDF it names, in hex: a
/// change to either (a field, a mapping) changes it.
pub fn model_hash(model_path: &Path, model: &config::Model) -> Result<String> {
    let mut hasher = Sha256::new();
    for path in [model_path, model.idf.as_path()] {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        hasher.update((bytes.len() as u64).to_le_bytes());
        hasher.update(&bytes);
    }
    Ok(hasher.finalize().iter().map(|byte| format!("{byte:02x}")).collect())
}

/// `M/D-M/D`, which `--period` reads back as the same days.
fn period_days(period: &Period) -> String {
    use chrono::Datelike;
    format!("{}/{}-{}/{}", period.begin.month(), period.begin.day(), period.end.month(), period.end.day())
}

fn absolute(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_owned())
}

/// `path` relative to `root` where it lies under it, else absolute.
fn under_root(path: &Path, root: &Path) -> PathBuf {
    let path = absolute(path);
    match path.strip_prefix(absolute(root)) {
        Ok(relative) => relative.to_owned(),
        Err(_) => path,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_period_is_written_as_the_days_it_ran() {
        let day = |m, d| chrono::NaiveDate::from_ymd_opt(CALENDAR_YEAR, m, d).unwrap();
        let cases = [
            (Period { name: "January".into(), begin: day(1, 1), end: day(1, 31) }, "1/1-1/31"),
            (Period { name: "1/9-1/10".into(), begin: day(1, 9), end: day(1, 10) }, "1/9-1/10"),
            (Period { name: "whole year".into(), begin: day(1, 1), end: day(12, 31) }, "1/1-12/31"),
        ];
        for (period, expected) in cases {
            assert_eq!(period_days(&period), expected, "{}", period.name);
        }
    }

    #[test]
    fn paths_under_the_root_are_kept_relative_to_it() {
        let root = tempfile::tempdir().unwrap();
        let inside = root.path().join("models/office.toml");
        std::fs::create_dir_all(inside.parent().unwrap()).unwrap();
        std::fs::write(&inside, "").unwrap();
        assert_eq!(under_root(&inside, root.path()), Path::new("models/office.toml"));
        let elsewhere = tempfile::tempdir().unwrap();
        assert_eq!(under_root(elsewhere.path(), root.path()), absolute(elsewhere.path()));
    }
}
