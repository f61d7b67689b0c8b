//! Run periods: months or day ranges of the calendar year the runs use.

use anyhow::{bail, ensure, Context, Result};
use chrono::{Datelike, NaiveDate};

/// The calendar year of every run period: it fixes each date's weekday.
pub const CALENDAR_YEAR: i32 = 2017;

/// A run period: a month's name (`january`), or `M/D-M/D`.
#[derive(Debug, Clone, PartialEq)]
pub struct Period {
    pub name: String,
    pub begin: NaiveDate,
    pub end: NaiveDate,
}

impl Period {
    pub fn days(&self) -> u64 {
        (self.end - self.begin).num_days() as u64 + 1
    }

    /// The run period as reports name it (`January 2017`).
    pub fn label(&self) -> String {
        format!("{} {CALENDAR_YEAR}", self.name)
    }

    /// Zone steps at four a hour, as the bundled models run.
    pub fn steps(&self) -> u64 {
        self.days() * 96
    }
}

pub fn parse_period(text: &str) -> Result<Period> {
    const MONTHS: [&str; 12] = [
        "january",
        "february",
        "march",
        "april",
        "may",
        "june",
        "july",
        "august",
        "september",
        "october",
        "november",
        "december",
    ];
    let lower = text.to_ascii_lowercase();
    if let Some(index) = MONTHS.iter().position(|m| *m == lower) {
        let month = index as u32 + 1;
        let begin = NaiveDate::from_ymd_opt(CALENDAR_YEAR, month, 1).expect("a month's first day");
        let next = if month == 12 {
            NaiveDate::from_ymd_opt(CALENDAR_YEAR + 1, 1, 1)
        } else {
            NaiveDate::from_ymd_opt(CALENDAR_YEAR, month + 1, 1)
        };
        let end = next.expect("the next month's first day").pred_opt().expect("a day before");
        let mut name = lower.clone();
        name[..1].make_ascii_uppercase();
        return Ok(Period { name, begin, end });
    }
    let parse_day = |day: &str| -> Result<NaiveDate> {
        let (month, day) = day.trim().split_once('/').with_context(|| format!("{day:?} is not M/D"))?;
        NaiveDate::from_ymd_opt(CALENDAR_YEAR, month.parse()?, day.parse()?)
            .with_context(|| format!("{month}/{day} is not a date"))
    };
    let Some((begin, end)) = text.split_once('-') else {
        bail!("run period {text:?}: give a month (january) or M/D-M/D (1/1-1/7)");
    };
    let (begin, end) = (parse_day(begin)?, parse_day(end)?);
    ensure!(begin <= end, "run period {text:?} ends before it begins");
    let whole_month =
        begin.day() == 1 && end.month() == begin.month() && end.succ_opt().is_some_and(|next| next.day() == 1);
    if whole_month {
        return parse_period(MONTHS[begin.month0() as usize]);
    }
    Ok(Period { name: format!("{}-{}", begin.format("%-m/%-d"), end.format("%-m/%-d")), begin, end })
}
