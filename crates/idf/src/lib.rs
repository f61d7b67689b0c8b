//! EnergyPlus input files: reading them, and writing a controllable copy.
//!
//! [`controllable_copy`] takes a model and the roles a controller needs
//! (which schedule each actuator drives, which output each observation
//! reads) and returns the text of a copy that EnergyPlus will co-simulate:
//! the `ExternalInterface` objects and `Output:Variable`s it lacks are added
//! from the fragments in the checkout's `idf/` folder, the actuated schedules
//! become `ExternalInterface:Schedule`s, and the run period and orientation
//! are set. Every name is checked first, so that a misspelt one is an error
//! naming it rather than an EnergyPlus run that fails later.

mod dictionary;
mod edit;
mod geometry;
mod parse;

use std::fmt::Write as _;

pub use dictionary::{Reporting, ReportingError, VariableDictionary};
pub use edit::{field_index, idd_fields, with_field, FieldRef};
pub use geometry::{floor_area_m2, zone_floor_area_m2};
pub use octopus_bcvtb::config::Input;
pub use parse::{objects, Object, SyntaxError};

const EXTERNAL_INTERFACE: &str = include_str!("../../../idf/external_interface.idf");
const EXTERNAL_INTERFACE_SCHEDULE: &str = include_str!("../../../idf/external_interface_schedule.idf");
const API_SCHEDULE: &str = include_str!("../../../idf/api_schedule.idf");
const OUTPUT_VARIABLE: &str = include_str!("../../../idf/output_variable.idf");
const RUN_PERIOD: &str = include_str!("../../../idf/run_period.idf");
const SHADOW_CALCULATION: &str = include_str!("../../../idf/shadow_calculation.idf");
const OUTPUT_CONTROL_FILES: &str = include_str!("../../../idf/output_control_files.idf");

/// The schedule classes an actuator may name; any of them is replaced by an
/// `ExternalInterface:Schedule` of the same name.
const SCHEDULE_CLASSES: &[&str] = &[
    "Schedule:Compact",
    "Schedule:Constant",
    "Schedule:Year",
    "Schedule:File",
    "Schedule:Week:Compact",
    "ExternalInterface:Schedule",
];

/// A schedule the controller sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// What it is for, for messages (`heating_setpoint`).
    pub role: String,
    /// The schedule (made an `ExternalInterface:Schedule`) or the
    /// `ExternalInterface:Variable` (which must exist) it drives.
    pub input: Input,
    /// Its value before the first exchange (warm-up and sizing).
    pub initial: f64,
}

/// An output the controller reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Observed {
    pub role: String,
    pub key: String,
    pub variable: String,
}

/// A run period within one year.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPeriod {
    pub name: String,
    pub begin: (u32, u32),
    pub end: (u32, u32),
    /// The calendar year, which fixes the day of the week of each date.
    pub year: i32,
}

/// How the controller's values reach EnergyPlus, which decides what the
/// actuated schedules become.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interface {
    /// `ExternalInterface:Schedule`s, set over the BCVTB socket; the copy
    /// has an `ExternalInterface` (PtolemyServer) object.
    #[default]
    Bcvtb,
    /// `Schedule:Constant`s at the initial value, which EnergyPlus's API
    /// actuates ("Schedule Value"); the copy has no `ExternalInterface`, so
    /// EnergyPlus opens no socket.
    Api,
}

/// What else a run changes in the copy.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Changes {
    /// How the actuated schedules are set.
    pub interface: Interface,
    pub run_period: Option<RunPeriod>,
    /// `Building`'s North Axis: the azimuth, clockwise from true north, of
    /// the model's +y axis.
    pub north_axis_deg: Option<f64>,
    /// Make EnergyPlus update shading every zone time step (see
    /// [`shading_update`]); for a controller that moves a blind's slats.
    pub shading_every_timestep: bool,
    /// Ask EnergyPlus for none of its own output files (eplusout.err aside):
    /// adds an `OutputControl:Files` that turns them off, unless the model
    /// has one of its own.
    pub quiet_output: bool,
}

/// How often EnergyPlus recomputes shading, daylight factors through a
/// blind included (`ShadowCalculation`'s update frequency method).
#[derive(Debug, Clone, PartialEq)]
pub enum ShadingUpdate {
    Timestep,
    /// Every `days` days, at the slat angle of that moment (EnergyPlus's
    /// default: 20 days). `object` says whether the IDF has a
    /// `ShadowCalculation` or relies on the default.
    Periodic {
        days: u32,
        object: bool,
    },
}

/// The model's shading update frequency. With `Periodic`, daylight through a
/// blind answers to the slat angle of the last update only, while solar
/// gains follow the angle every step (measured on the bundled office).
pub fn shading_update(text: &str) -> Result<ShadingUpdate, IdfError> {
    let objects = objects(text)?;
    let Some(shadow) = objects.iter().find(|o| o.is("ShadowCalculation")) else {
        return Ok(ShadingUpdate::Periodic { days: 20, object: false });
    };
    if shadow.field(1).is_some_and(|m| m.eq_ignore_ascii_case("Timestep")) {
        return Ok(ShadingUpdate::Timestep);
    }
    let days = shadow.field(2).and_then(|d| d.trim().parse().ok()).unwrap_or(20);
    Ok(ShadingUpdate::Periodic { days, object: true })
}

/// Whether the model has HVACTemplate objects, which EnergyPlus runs only
/// once ExpandObjects has turned them into the objects they stand for. Read
/// from the objects, so that a comment naming a template is none.
pub fn has_hvac_templates(text: &str) -> Result<bool, IdfError> {
    Ok(objects(text)?.iter().any(|object| object.class.to_ascii_lowercase().starts_with("hvactemplate:")))
}

/// Why a model cannot be made controllable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdfError {
    #[error("the IDF does not parse: {0}")]
    Syntax(#[from] SyntaxError),
    #[error("{role}: no schedule named {name:?} in the IDF{}", did_you_mean(.suggestions))]
    UnknownSchedule { role: String, name: String, suggestions: Vec<String> },
    #[error("{role}: no ExternalInterface:Variable named {name:?} in the IDF{}", did_you_mean(.suggestions))]
    UnknownInputVariable { role: String, name: String, suggestions: Vec<String> },
    #[error("{role}: no object named {key:?} in the IDF to report {variable:?} for{}", did_you_mean(.suggestions))]
    UnknownKey { role: String, key: String, variable: String, suggestions: Vec<String> },
    #[error("{role}: EnergyPlus has no output variable {variable:?}{}", did_you_mean(.suggestions))]
    UnknownVariable { role: String, variable: String, suggestions: Vec<String> },
    #[error("the IDF already uses ExternalInterface {found:?}; Octopus needs PtolemyServer")]
    OtherInterface { found: String },
    #[error(
        "{role}: the ExternalInterface:Variable {name:?} can be set over the BCVTB socket only; \
         run with --transport bcvtb, or map the role to a schedule"
    )]
    VariableNeedsBcvtb { role: String, name: String },
    #[error("the IDF has no Building object to orient")]
    NoBuilding,
    #[error("no {class} named {name:?} in the IDF{}", did_you_mean(.suggestions))]
    UnknownObject { class: String, name: String, suggestions: Vec<String> },
    #[error("{class} has no field {field:?}{}", did_you_mean(.known))]
    NoSuchField { class: String, field: String, known: Vec<String> },
}

fn did_you_mean(suggestions: &[String]) -> String {
    match suggestions {
        [] => String::new(),
        [one] => format!(" (did you mean {one:?}?)"),
        many => {
            format!(" (did you mean one of {}?)", many.iter().map(|s| format!("{s:?}")).collect::<Vec<_>>().join(", "))
        }
    }
}

/// The text of a controllable copy of `text`. `dictionary`, when given, is
/// what variable names are checked against.
pub fn controllable_copy(
    text: &str,
    actuators: &[Actuator],
    observed: &[Observed],
    changes: &Changes,
    dictionary: Option<&VariableDictionary>,
) -> Result<String, IdfError> {
    let objects = objects(text)?;
    let mut removed: Vec<(&Object, String)> = Vec::new();
    let mut added = String::from("\n!- ===== Added by Octopus for co-simulation =====\n");

    match (objects.iter().find(|o| o.is("ExternalInterface")), changes.interface) {
        (Some(interface), _) if !interface.name().is_some_and(|n| n.eq_ignore_ascii_case("PtolemyServer")) => {
            return Err(IdfError::OtherInterface { found: interface.name().unwrap_or("").to_owned() })
        }
        (Some(_), Interface::Bcvtb) => {}
        (Some(interface), Interface::Api) => removed
            .push((interface, "! ExternalInterface is taken out: Octopus drives this copy through the API".into())),
        (None, Interface::Bcvtb) => added.push_str(&format!("\n{EXTERNAL_INTERFACE}")),
        (None, Interface::Api) => {}
    }

    for actuator in actuators {
        let wanted = match &actuator.input {
            Input::Schedule(name) => name,
            Input::Variable(name) if changes.interface == Interface::Api => {
                return Err(IdfError::VariableNeedsBcvtb { role: actuator.role.clone(), name: name.clone() })
            }
            Input::Variable(name) => {
                let variables =
                    || objects.iter().filter(|o| o.is("ExternalInterface:Variable")).filter_map(Object::name);
                if !variables().any(|n| n.eq_ignore_ascii_case(name)) {
                    return Err(IdfError::UnknownInputVariable {
                        role: actuator.role.clone(),
                        name: name.clone(),
                        suggestions: closest(name, variables()),
                    });
                }
                continue;
            }
        };
        let schedule = objects
            .iter()
            .find(|o| {
                SCHEDULE_CLASSES.iter().any(|c| o.is(c)) && o.name().is_some_and(|n| n.eq_ignore_ascii_case(wanted))
            })
            .ok_or_else(|| IdfError::UnknownSchedule {
                role: actuator.role.clone(),
                name: wanted.clone(),
                suggestions: closest(wanted, schedule_names(&objects)),
            })?;
        // An existing ExternalInterface:Schedule is rewritten too, so that
        // the warm-up runs at the mapping's initial value.
        let limits = schedule.field(1).unwrap_or("").to_owned();
        removed.push((schedule, format!("! {} {wanted} is set by Octopus (see the end of this file)", schedule.class)));
        added.push('\n');
        let fragment = match changes.interface {
            Interface::Bcvtb => EXTERNAL_INTERFACE_SCHEDULE,
            Interface::Api => API_SCHEDULE,
        };
        added.push_str(&fill(
            fragment,
            &[
                ("role", &actuator.role),
                ("name", schedule.name().unwrap_or(wanted)),
                ("limits", &limits),
                ("initial", &actuator.initial.to_string()),
            ],
        ));
    }

    for observation in observed {
        check_key(&objects, observation)?;
        if let Some(dictionary) = dictionary {
            if !dictionary.knows(&observation.variable) {
                return Err(IdfError::UnknownVariable {
                    role: observation.role.clone(),
                    variable: observation.variable.clone(),
                    suggestions: dictionary.closest(&observation.variable),
                });
            }
        }
        let reported = objects.iter().any(|o| {
            o.is("Output:Variable")
                && o.field(0).is_some_and(|k| k.eq_ignore_ascii_case(&observation.key) || k == "*")
                && o.field(1).is_some_and(|v| v.eq_ignore_ascii_case(&observation.variable))
                && o.field(2).is_some_and(|f| f.eq_ignore_ascii_case("Timestep") || f.eq_ignore_ascii_case("Detailed"))
        });
        if !reported {
            added.push('\n');
            added.push_str(&fill(
                OUTPUT_VARIABLE,
                &[("role", &observation.role), ("key", &observation.key), ("variable", &observation.variable)],
            ));
        }
    }

    if let Some(period) = &changes.run_period {
        for run_period in objects.iter().filter(|o| o.is("RunPeriod")) {
            removed.push((
                run_period,
                format!("! RunPeriod {} is replaced by Octopus's", run_period.name().unwrap_or("")),
            ));
        }
        added.push('\n');
        added.push_str(&fill(
            RUN_PERIOD,
            &[
                ("name", &period.name),
                ("begin_month", &period.begin.0.to_string()),
                ("begin_day", &period.begin.1.to_string()),
                ("end_month", &period.end.0.to_string()),
                ("end_day", &period.end.1.to_string()),
                ("year", &period.year.to_string()),
            ],
        ));
    }

    let mut replaced: Vec<(&Object, String)> = Vec::new();
    // The co-simulation is the weather-file run: a model set to simulate
    // its sizing periods alone (as the DOE reference buildings are) would
    // end before the first exchange.
    if changes.run_period.is_some() {
        if let Some(control) = objects.iter().find(|o| o.is("SimulationControl")) {
            if control.field(4).is_some_and(|run| run.eq_ignore_ascii_case("No")) {
                let mut fields = control.fields.clone();
                fields[4] = "Yes".into();
                replaced.push((control, render(&control.class, &fields)));
            }
        }
    }
    if let Some(north_axis) = changes.north_axis_deg {
        let building = objects.iter().find(|o| o.is("Building")).ok_or(IdfError::NoBuilding)?;
        let mut fields = building.fields.clone();
        fields.resize(fields.len().max(2), String::new());
        fields[1] = north_axis.to_string();
        replaced.push((building, render(&building.class, &fields)));
    }
    if changes.shading_every_timestep {
        match objects.iter().find(|o| o.is("ShadowCalculation")) {
            Some(shadow) => {
                let mut fields = shadow.fields.clone();
                fields.resize(fields.len().max(2), String::new());
                if fields[0].trim().is_empty() {
                    fields[0] = "PolygonClipping".into();
                }
                fields[1] = "Timestep".into();
                replaced.push((shadow, render(&shadow.class, &fields)));
            }
            None => added.push_str(&format!("\n{SHADOW_CALCULATION}")),
        }
    }
    if changes.quiet_output && !objects.iter().any(|o| o.is("OutputControl:Files")) {
        added.push_str(&format!("\n{OUTPUT_CONTROL_FILES}"));
    }

    removed.extend(replaced);
    removed.sort_by_key(|(object, _)| object.span.start);
    let mut copy = String::with_capacity(text.len() + added.len());
    let mut at = 0;
    for (object, replacement) in removed {
        copy.push_str(&text[at..object.span.start]);
        copy.push_str(&replacement);
        at = object.span.end;
    }
    copy.push_str(&text[at..]);
    copy.push_str(&added);
    Ok(copy)
}

fn schedule_names(objects: &[Object]) -> impl Iterator<Item = &str> {
    objects.iter().filter(|o| SCHEDULE_CLASSES.iter().any(|c| o.is(c))).filter_map(Object::name)
}

fn check_key(objects: &[Object], observation: &Observed) -> Result<(), IdfError> {
    let key = observation.key.as_str();
    if key.eq_ignore_ascii_case("Environment") || key == "*" {
        return Ok(());
    }
    if objects.iter().any(|o| o.name().is_some_and(|n| n.eq_ignore_ascii_case(key))) {
        return Ok(());
    }
    Err(IdfError::UnknownKey {
        role: observation.role.clone(),
        key: key.to_owned(),
        variable: observation.variable.clone(),
        suggestions: closest(key, objects.iter().filter_map(Object::name).chain(["Environment"])),
    })
}

/// Up to three names like `wanted`, best first.
fn closest<'a>(wanted: &str, names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let wanted = wanted.to_ascii_lowercase();
    let mut scored: Vec<(f64, &str)> = names
        .map(|name| (strsim::jaro_winkler(&wanted, &name.to_ascii_lowercase()), name))
        .filter(|(score, _)| *score > 0.8)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored.dedup_by(|a, b| a.1.eq_ignore_ascii_case(b.1));
    scored.into_iter().take(3).map(|(_, name)| name.to_owned()).collect()
}

/// A fragment with its `{placeholders}` filled.
fn fill(fragment: &str, values: &[(&str, &str)]) -> String {
    values.iter().fold(fragment.to_owned(), |text, (name, value)| text.replace(&format!("{{{name}}}"), value))
}

fn render(class: &str, fields: &[String]) -> String {
    let mut text = format!("{class},");
    for (index, field) in fields.iter().enumerate() {
        let end = if index + 1 == fields.len() { ';' } else { ',' };
        let _ = write!(text, "\n  {field}{end}");
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: &str = "Version, 25.2;\nBuilding, B, 0, Suburbs;\nZone, OFFICE;\n\
        Schedule:Compact, HtgSP, Temperature, Through: 12/31, For: AllDays, Until: 24:00, 20;\n\
        ExternalInterface:Schedule, ClgSP, Temperature, 24;\n\
        RunPeriod, Year, 1, 1, , 12, 31, , , Yes, Yes, No, Yes, Yes;\n\
        Output:Variable, OFFICE, Zone Mean Air Temperature, Hourly;\n";

    fn actuator(role: &str, schedule: &str) -> Actuator {
        Actuator { role: role.into(), input: Input::Schedule(schedule.into()), initial: 20.0 }
    }

    #[test]
    fn templates_are_found_among_the_objects_never_in_comments_or_names() {
        let cases = [
            ("HVACTemplate:Thermostat, T, HtgSP, , ClgSP, ;\n", true),
            ("hvactemplate:zone:idealloadsairsystem, OFFICE, T;\n", true),
            ("! HVACTemplate:Zone:VAV would do the same\nZone, OFFICE;\n", false),
            ("Zone, OFFICE; ! see HVACTemplate:Zone:VAV\n", false),
            ("Schedule:Constant, HVACTemplate:Always, , 1;\n", false),
        ];
        for (text, templates) in cases {
            assert_eq!(has_hvac_templates(text), Ok(templates), "{text:?}");
        }
    }

    fn observed(role: &str, key: &str, variable: &str) -> Observed {
        Observed { role: role.into(), key: key.into(), variable: variable.into() }
    }

    #[test]
    fn adds_what_the_model_lacks_and_keeps_the_rest() {
        let changes = Changes {
            run_period: Some(RunPeriod { name: "July".into(), begin: (7, 1), end: (7, 31), year: 2017 }),
            north_axis_deg: Some(180.0),
            shading_every_timestep: false,
            quiet_output: false,
            interface: Interface::Bcvtb,
        };
        let copy = controllable_copy(
            MODEL,
            &[actuator("heating_setpoint", "HtgSP"), actuator("cooling_setpoint", "ClgSP")],
            &[observed("indoor_temperature", "OFFICE", "Zone Mean Air Temperature")],
            &changes,
            None,
        )
        .unwrap();
        let objects = objects(&copy).unwrap();
        let count = |class: &str| objects.iter().filter(|o| o.is(class)).count();
        assert_eq!(count("ExternalInterface"), 1);
        assert_eq!(count("ExternalInterface:Schedule"), 2);
        assert_eq!(count("Schedule:Compact"), 0, "the actuated schedule was taken out");
        assert_eq!(count("RunPeriod"), 1);
        assert_eq!(count("Output:Variable"), 2, "hourly is not enough: a Timestep one is added");
        let htg = objects.iter().find(|o| o.is("ExternalInterface:Schedule") && o.name() == Some("HtgSP")).unwrap();
        assert_eq!(htg.fields, ["HtgSP", "Temperature", "20"]);
        let clg = objects.iter().find(|o| o.is("ExternalInterface:Schedule") && o.name() == Some("ClgSP")).unwrap();
        assert_eq!(clg.fields, ["ClgSP", "Temperature", "20"], "the mapping's initial value replaces the IDF's");
        let period = objects.iter().find(|o| o.is("RunPeriod")).unwrap();
        assert_eq!(&period.fields[..7], ["July", "7", "1", "2017", "7", "31", "2017"]);
        let building = objects.iter().find(|o| o.is("Building")).unwrap();
        assert_eq!(building.fields, ["B", "180", "Suburbs"]);
        assert!(copy.starts_with("Version, 25.2;"), "untouched text stays as it was");
    }

    #[test]
    fn the_api_copy_has_constant_schedules_and_no_external_interface() {
        let model = format!("{MODEL}ExternalInterface, PtolemyServer;\nExternalInterface:Variable, SlatIn, 45;\n");
        let api = Changes { interface: Interface::Api, ..Changes::default() };
        let actuators = [actuator("heating_setpoint", "HtgSP"), actuator("cooling_setpoint", "ClgSP")];
        let copy = controllable_copy(&model, &actuators, &[], &api, None).unwrap();
        let objects = objects(&copy).unwrap();
        let count = |class: &str| objects.iter().filter(|o| o.is(class)).count();
        assert_eq!(count("ExternalInterface"), 0, "EnergyPlus would open a socket");
        assert_eq!(count("ExternalInterface:Schedule"), 0);
        let constant: Vec<_> = objects.iter().filter(|o| o.is("Schedule:Constant")).map(|o| &o.fields).collect();
        assert_eq!(constant, [&["HtgSP", "Temperature", "20"], &["ClgSP", "Temperature", "20"]]);

        let slat = Actuator { role: "slat_angle".into(), input: Input::Variable("SlatIn".into()), initial: 45.0 };
        let error = controllable_copy(&model, &[slat], &[], &api, None).unwrap_err();
        assert!(matches!(error, IdfError::VariableNeedsBcvtb { .. }), "{error}");
    }

    #[test]
    fn misspelt_names_are_errors_that_name_them() {
        let cases: Vec<(Vec<Actuator>, Vec<Observed>, &str)> = vec![
            (vec![actuator("heating_setpoint", "HtgSp ")], vec![], "heating_setpoint: no schedule named \"HtgSp \" in the IDF (did you mean \"HtgSP\"?)"),
            (vec![actuator("dimming", "Dimming")], vec![], "dimming: no schedule named \"Dimming\" in the IDF"),
            (
                vec![],
                vec![observed("indoor_temperature", "OFICE", "Zone Mean Air Temperature")],
                "indoor_temperature: no object named \"OFICE\" in the IDF to report \"Zone Mean Air Temperature\" for (did you mean \"OFFICE\"?)",
            ),
        ];
        for (actuators, observed, message) in cases {
            let error = controllable_copy(MODEL, &actuators, &observed, &Changes::default(), None).unwrap_err();
            assert_eq!(error.to_string(), message);
        }
    }

    #[test]
    fn an_ems_variable_input_must_exist() {
        let model = format!("{MODEL}ExternalInterface:Variable, SlatIn, 45;\n");
        let slat =
            |name: &str| Actuator { role: "slat_angle".into(), input: Input::Variable(name.into()), initial: 45.0 };
        assert!(controllable_copy(&model, &[slat("SlatIn")], &[], &Changes::default(), None).is_ok());
        let error = controllable_copy(&model, &[slat("SlatInn")], &[], &Changes::default(), None).unwrap_err();
        assert_eq!(
            error.to_string(),
            "slat_angle: no ExternalInterface:Variable named \"SlatInn\" in the IDF (did you mean \"SlatIn\"?)"
        );
    }

    #[test]
    fn shading_is_made_to_update_every_timestep() {
        let every_step = Changes { shading_every_timestep: true, ..Changes::default() };
        let periodic = format!("{MODEL}ShadowCalculation, PolygonClipping, Periodic, 20, 15000;\n");
        let cases = [
            (MODEL.to_owned(), ShadingUpdate::Periodic { days: 20, object: false }),
            (periodic.clone(), ShadingUpdate::Periodic { days: 20, object: true }),
            (format!("{MODEL}ShadowCalculation, , Periodic, 7;\n"), ShadingUpdate::Periodic { days: 7, object: true }),
            (format!("{MODEL}ShadowCalculation, PolygonClipping, timestep;\n"), ShadingUpdate::Timestep),
        ];
        for (model, before) in cases {
            assert_eq!(shading_update(&model).unwrap(), before, "{model}");
            let copy = controllable_copy(&model, &[], &[], &every_step, None).unwrap();
            assert_eq!(shading_update(&copy).unwrap(), ShadingUpdate::Timestep, "{copy}");
            let shadows: Vec<_> = objects(&copy).unwrap().into_iter().filter(|o| o.is("ShadowCalculation")).collect();
            assert_eq!(shadows.len(), 1);
            assert_eq!(shadows[0].field(0), Some("PolygonClipping"));
        }
        let kept = objects(&controllable_copy(&periodic, &[], &[], &every_step, None).unwrap()).unwrap();
        let shadow = kept.iter().find(|o| o.is("ShadowCalculation")).unwrap();
        assert_eq!(shadow.fields, ["PolygonClipping", "Timestep", "20", "15000"], "the other fields stay");
        let untouched = controllable_copy(&periodic, &[], &[], &Changes::default(), None).unwrap();
        assert_eq!(shading_update(&untouched).unwrap(), ShadingUpdate::Periodic { days: 20, object: true });
    }

    #[test]
    fn energypluss_own_output_is_turned_off_unless_the_model_says_otherwise() {
        let quiet = Changes { quiet_output: true, ..Changes::default() };
        let copy = objects(&controllable_copy(MODEL, &[], &[], &quiet, None).unwrap()).unwrap();
        let control: Vec<_> = copy.iter().filter(|o| o.is("OutputControl:Files")).collect();
        assert_eq!(control.len(), 1);
        assert_eq!(control[0].fields.len(), 33);
        assert!(control[0].fields.iter().all(|f| f == "No"));
        let own = format!("{MODEL}OutputControl:Files, Yes;\n");
        let copy = objects(&controllable_copy(&own, &[], &[], &quiet, None).unwrap()).unwrap();
        let control: Vec<_> = copy.iter().filter(|o| o.is("OutputControl:Files")).collect();
        assert_eq!(control.len(), 1);
        assert_eq!(control[0].fields, ["Yes"], "the model's own choice stands");
        let loud = objects(&controllable_copy(MODEL, &[], &[], &Changes::default(), None).unwrap()).unwrap();
        assert!(!loud.iter().any(|o| o.is("OutputControl:Files")));
    }

    #[test]
    fn another_external_interface_is_refused() {
        let model = format!("{MODEL}ExternalInterface, FunctionalMockupUnitExport;\n");
        let error = controllable_copy(&model, &[], &[], &Changes::default(), None).unwrap_err();
        assert!(matches!(error, IdfError::OtherInterface { .. }));
    }

    #[test]
    fn variable_names_are_checked_against_the_dictionary() {
        let dictionary = VariableDictionary::from_names(["Zone Mean Air Temperature", "{} Air Relative Humidity"]);
        let ok = controllable_copy(
            MODEL,
            &[],
            &[observed("indoor_rh", "OFFICE", "Zone Air Relative Humidity")],
            &Changes::default(),
            Some(&dictionary),
        );
        assert!(ok.is_ok(), "{ok:?}");
        let error = controllable_copy(
            MODEL,
            &[],
            &[observed("indoor_temperature", "OFFICE", "Zone Mean Air Temprature")],
            &Changes::default(),
            Some(&dictionary),
        )
        .unwrap_err();
        assert_eq!(
            error.to_string(),
            "indoor_temperature: EnergyPlus has no output variable \"Zone Mean Air Temprature\" (did you mean \"Zone Mean Air Temperature\"?)"
        );
    }
}
