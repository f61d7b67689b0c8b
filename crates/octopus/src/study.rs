//! The commands over what runs leave behind, which run nothing themselves:
//! `report` (the results README and figures), `select` (the pre-registered
//! ranking of a run's snapshots) and `models` (the bundled models).

use anyhow::{bail, Context, Result};
use octopus_results::select::{rank, read_rows, table, Limits};
use octopus_results::{daily, draw_figures, read_data, readme, update_regions};

use crate::cli::{ModelsArgs, ReportArgs, SelectArgs};

pub fn report(args: ReportArgs) -> Result<()> {
    if let Some(comparison) = &args.daily {
        print!("{}", daily::daily_csv(comparison)?);
        return Ok(());
    }
    let (Some(data), Some(template_path), Some(out)) = (&args.data, &args.template, &args.out) else {
        bail!("octopus report needs DATA, --template and --out (or --daily COMPARISON)");
    };
    let data = read_data(data)?;
    let template = std::fs::read_to_string(template_path)
        .with_context(|| format!("cannot read the template {}", template_path.display()))?;
    let readme = readme(&data, &template).with_context(|| format!("in {}", template_path.display()))?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let figures = draw_figures(&data, out)?;
    let path = out.join("README.md");
    std::fs::write(&path, readme).with_context(|| format!("cannot write {}", path.display()))?;
    for document in &args.update {
        let text = std::fs::read_to_string(document).with_context(|| format!("cannot read {}", document.display()))?;
        let updated = update_regions(&data, &text).with_context(|| format!("in {}", document.display()))?;
        std::fs::write(document, updated).with_context(|| format!("cannot write {}", document.display()))?;
    }
    println!("octopus report: {} and {} figures in {}", path.display(), figures.len(), out.display());
    Ok(())
}

pub fn select(args: SelectArgs) -> Result<()> {
    let rows = read_rows(&args.table)?;
    let limits = Limits { january: args.january, july: args.july };
    let second = match (&args.second, args.second_january, args.second_july) {
        (Some(path), Some(january), Some(july)) => Some((read_rows(path)?, Limits { january, july })),
        _ => None,
    };
    let ranked = rank(&rows, &limits, second.as_ref().map(|(rows, limits)| (rows.as_slice(), limits)))?;
    print!("{}", table(&ranked));
    Ok(())
}

pub fn models(args: ModelsArgs) -> Result<()> {
    let listed = octopus_env::models::listings()?;
    if args.json {
        println!("{}", serde_json::to_string(&listed)?);
        return Ok(());
    }
    println!("{:<26} {:>5} {:>7}  {:<9} actuated", "model", "zones", "steps/h", "weather");
    for model in &listed {
        println!(
            "{:<26} {:>5} {:>7}  {:<9} {}",
            model.name,
            model.zones,
            model.steps_per_hour,
            model.weather,
            model.actuated.join(", ")
        );
    }
    Ok(())
}
