//! `[training]`: what the episodes run on, the agent's state and actions,
//! and the rules it acts under.

use std::path::PathBuf;

use anyhow::{ensure, Context, Result};
use octopus_building::Rules;
use octopus_building::StateItem;
use octopus_building::{ActionConfig, Branch};
use serde::Deserialize;

/// The state items a `[training] state` list names.
pub fn state_items(names: &[String]) -> Result<Vec<StateItem>> {
    octopus_building::state_items(names).context("[training] state")
}

/// `[training]`: what the episodes run on.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TrainingEntry {
    /// Weather per episode, cycled: bundled names or EPW paths.
    pub weathers: Vec<String>,
    /// Run period per episode, cycled: months or M/D-M/D.
    pub periods: Vec<String>,
    /// Write a checkpoint every this many episodes (and after the last).
    pub checkpoint_every: u64,
    /// Save the replay buffer with each checkpoint, so that a resumed run
    /// learns from the same experience (large: about 1 kB a transition).
    pub save_replay: bool,
    /// Also keep every checkpoint, without the replay buffer, under
    /// `snapshots/episode-NNNN/` (about 1.4 MB each for ours), so that the
    /// agent to ship can be chosen on validation weather among a run's
    /// episodes (early stopping) rather than taken from its last one.
    pub keep_checkpoints: bool,
    /// Earlier steps in the state, besides the current one.
    pub history: usize,
    /// BDQ's branches (the paper's ablation): any of hvac, lighting, blind, window.
    pub branches: Vec<String>,
    /// Levels per branch, in the order hvac, lighting, blind, window, each
    /// spread evenly over the paper's range (15–31.25 °C, dimming 0–1,
    /// 1–180°, opening 0–1). The paper's are 66, 33, 33, 33.
    pub levels: [usize; 4],
    /// The window branch's levels run from the first opening fraction to the
    /// second (the paper's 0–1). In this office an opening past a quarter
    /// costs HVAC energy in every month measured (Merced's July: −10 % at a
    /// quarter, +3 % at a half, +48 % fully open), so `[0.0, 0.25]` keeps the
    /// levels, and their exploration, where opening can pay.
    pub window_range: [f64; 2],
    /// `[training.rules]`: what the agent's choices act under whatever it
    /// asks (`octopus_building::Rules`: the lights' shutoff, the window
    /// lockout and its conditions, the heating setback, the daylight
    /// floor). None by default, as the paper's agent. The flat keys that
    /// files written before held them under (`lights_scheduled_shutoff`,
    /// `window_lockout_c`, …, beside the other keys here) still read.
    pub rules: Rules,
    /// Keep each episode's folder (EnergyPlus's output, about 1.2 MB a
    /// January) under episodes/; by default it is removed once the episode's
    /// row is written.
    pub keep_episode_output: bool,
    /// The learner runs on a thread of its own while EnergyPlus simulates,
    /// and the network that acts catches up with it every this many
    /// transitions (96: a day of 15-minute steps), so that the two cores
    /// work at once instead of taking turns. The updates taken are the same;
    /// the actions come from weights up to two days of updates old, and a
    /// run stays deterministic for its seed. 0: the learner takes the
    /// updates each transition owes before the next action, in turn with
    /// EnergyPlus (how the agents committed before this setting learnt).
    pub learner_sync_steps: usize,
    /// A trained agent's checkpoint to start from instead of random weights
    /// (relative to the configuration file): each weight of the same name and
    /// shape is copied, so a BDQ agent on a DDQN-HVAC checkpoint with the same
    /// state and network sizes starts with its trunk, value head and HVAC
    /// branch. None: start afresh. A resumed run ignores it.
    pub warm_start: Option<PathBuf>,
    /// Keep the trunk and branches the warm start copied fixed, so that the
    /// copied branches act as they did (a BDQ agent on DDQN-HVAC's trunk and
    /// HVAC branch keeps its setpoint policy) and only the value head and
    /// the other branches learn. Needs `warm_start`.
    pub warm_start_frozen: bool,
    /// The state items, by name: the paper's fifteen sensor roles, and any
    /// of occupants, daylight_illuminance, co2, occupied, hour_sin,
    /// hour_cos, weekday, outdoor_temperature_next_hour,
    /// outdoor_minus_indoor_temperature.
    pub state: Vec<String>,
    /// `[training.weather_variation]`: each episode's weather is the file's
    /// with Ornstein–Uhlenbeck noise on the dry bulb, seeded by the episode
    /// number (`weather_seed` in episodes.csv). Set `sigma = 0` to train on
    /// the files as they are.
    pub weather_variation: VariationEntry,
}

/// Training uses weather seeds below this; evaluation on seeds from here on
/// is on weather the agent never saw.
pub const HELD_OUT_SEEDS_FROM: u64 = 1_000_000;

/// `[training.weather_variation]`.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct VariationEntry {
    /// Stationary standard deviation of the added noise, °C.
    pub sigma: f64,
    /// Its mean, °C (a warmer or colder year).
    pub mu: f64,
    /// Its time constant, hours: how long a warm or cold spell lasts.
    pub tau_hours: f64,
    /// Solar radiation scaled by one factor per episode in [1 − s, 1 + s].
    pub solar_spread: f64,
}

impl Default for VariationEntry {
    /// Weather-to-weather spells of a day or so, ±1.5 °C: about the spread
    /// of January means between years in Chicago is larger (several °C),
    /// so this is a modest variation, not a new climate.
    fn default() -> VariationEntry {
        VariationEntry { sigma: 1.5, mu: 0.0, tau_hours: 24.0, solar_spread: 0.0 }
    }
}

impl VariationEntry {
    /// None when it changes nothing.
    pub fn variation(&self) -> Result<Option<octopus_weather::Variation>> {
        ensure!(
            self.sigma >= 0.0 && self.tau_hours > 0.0 && (0.0..1.0).contains(&self.solar_spread) && self.mu.is_finite(),
            "[training.weather_variation] needs sigma >= 0, tau_hours > 0 and 0 <= solar_spread < 1"
        );
        if self.sigma == 0.0 && self.mu == 0.0 && self.solar_spread == 0.0 {
            return Ok(None);
        }
        Ok(Some(octopus_weather::Variation {
            temperature: octopus_weather::OrnsteinUhlenbeck {
                sigma: self.sigma,
                mu: self.mu,
                tau_hours: self.tau_hours,
            },
            solar_spread: self.solar_spread,
        }))
    }
}

impl Default for TrainingEntry {
    fn default() -> TrainingEntry {
        TrainingEntry {
            weathers: vec!["chicago".into()],
            periods: vec!["january".into()],
            checkpoint_every: 5,
            save_replay: false,
            keep_checkpoints: false,
            history: 1,
            branches: vec!["hvac".into(), "lighting".into(), "blind".into(), "window".into()],
            levels: octopus_building::ActionConfig::default().levels(),
            window_range: [0.0, 1.0],
            rules: Rules::none(),
            keep_episode_output: false,
            learner_sync_steps: 96,
            warm_start: None,
            warm_start_frozen: false,
            state: StateItem::paper().into_iter().map(|item| item.name().to_owned()).collect(),
            weather_variation: VariationEntry::default(),
        }
    }
}

/// The action space of `branches` with `levels` per branch (hvac, lighting,
/// blind, window), over the paper's ranges but the window's, which runs
/// over `window_range`.
pub fn action_config(branches: &[String], levels: [usize; 4], window_range: [f64; 2]) -> Result<ActionConfig> {
    ensure!(levels.iter().all(|&n| n >= 2), "[training] levels must be at least 2 per branch, not {levels:?}");
    let [low, high] = window_range;
    ensure!(
        (0.0..high).contains(&low) && high <= 1.0,
        "[training] window_range must be two opening fractions with 0 <= low < high <= 1, not {window_range:?}"
    );
    let mut config = ActionConfig { branches: [false; 4], ..ActionConfig::default() };
    (config.window.low, config.window.high) = (low, high);
    let [hvac, lighting, blind, window] = levels;
    config.hvac.count = hvac;
    config.lighting.count = lighting;
    config.blind.count = blind;
    config.window.count = window;
    for name in branches {
        let named = branch(name)?;
        let index = Branch::ALL.iter().position(|&b| b == named).expect("every branch is in ALL");
        config.branches[index] = true;
    }
    Ok(config)
}

/// The branch called `name` (`hvac`, `lighting`, `blind`, `window`), or an
/// error that names the known ones.
pub fn branch(name: &str) -> Result<Branch> {
    Branch::parse(name).with_context(|| {
        let known: Vec<&str> = Branch::ALL.iter().map(|branch| branch.name()).collect();
        format!("unknown branch {name:?} (known: {})", known.join(", "))
    })
}
