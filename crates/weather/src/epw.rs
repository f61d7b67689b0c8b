//! The EPW format: eight header lines (LOCATION … DATA PERIODS), then one
//! comma-separated record per hour. Fields are kept as the text they were
//! read as, line endings included, so that a file round-trips byte for byte.

use std::fmt::Write as _;
use std::path::Path;

/// The header lines before the first record.
const HEADER_LINES: usize = 8;

/// A data field of an hourly record, by its position in the EPW
/// specification (EnergyPlus Auxiliary Programs, "Weather Converter").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    Year = 0,
    Month = 1,
    Day = 2,
    Hour = 3,
    DryBulb = 6,
    DewPoint = 7,
    RelativeHumidity = 8,
    GlobalHorizontalRadiation = 13,
    DirectNormalRadiation = 14,
    DiffuseHorizontalRadiation = 15,
    GlobalHorizontalIlluminance = 16,
    DirectNormalIlluminance = 17,
    DiffuseHorizontalIlluminance = 18,
}

impl Field {
    /// The fields that scale with the sun: radiation and illuminance.
    pub const SOLAR: [Field; 6] = [
        Field::GlobalHorizontalRadiation,
        Field::DirectNormalRadiation,
        Field::DiffuseHorizontalRadiation,
        Field::GlobalHorizontalIlluminance,
        Field::DirectNormalIlluminance,
        Field::DiffuseHorizontalIlluminance,
    ];
}

/// An EPW file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum EpwError {
    #[error("cannot read {path}")]
    Io { path: String, source: std::io::Error },
    #[error("the file has {0} lines; an EPW has {HEADER_LINES} header lines and then hourly records")]
    TooShort(usize),
    #[error("line {line}: {fields} fields; an EPW record has at least 22")]
    ShortRecord { line: usize, fields: usize },
    #[error("line {line}: field {field} is {text:?}, not a number")]
    NotANumber { line: usize, field: usize, text: String },
}

/// One hourly record: its line as read, and where each field starts in it.
/// One string a record, not one a field: a year's file has 300,000 fields,
/// and reading them into strings of their own was most of a short run's
/// preparation.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The line as read, its ending (`"\r\n"`, `"\n"`, or none on a
    /// last line) included.
    text: String,
    /// Where each field starts in `text`; it ends at the next comma, the
    /// last at `end`.
    starts: Vec<u32>,
    /// Where the line's ending starts.
    end: u32,
    line: usize,
}

impl Record {
    fn new(text: &str, line: usize) -> Record {
        let body = text.trim_end_matches(['\r', '\n']);
        let mut starts = Vec::with_capacity(36);
        starts.push(0);
        starts.extend(body.match_indices(',').map(|(at, _)| at as u32 + 1));
        Record { text: text.to_owned(), starts, end: body.len() as u32, line }
    }

    fn field_count(&self) -> usize {
        self.starts.len()
    }

    fn span(&self, index: usize) -> std::ops::Range<usize> {
        let start = self.starts[index] as usize;
        let end = self.starts.get(index + 1).map_or(self.end as usize, |next| *next as usize - 1);
        start..end
    }

    /// A field's text, as read.
    fn field(&self, index: usize) -> &str {
        &self.text[self.span(index)]
    }

    /// A numeric field.
    pub fn get(&self, field: Field) -> Result<f64, EpwError> {
        let index = field as usize;
        let text = self.field(index);
        text.trim().parse().map_err(|_| EpwError::NotANumber {
            line: self.line,
            field: index + 1,
            text: text.to_owned(),
        })
    }

    /// Sets a numeric field, written with `decimals` digits after the point
    /// as EPW files are (one for temperatures, none for radiation).
    pub fn set(&mut self, field: Field, value: f64, decimals: usize) {
        let mut text = String::new();
        let _ = write!(text, "{value:.decimals$}");
        if text.starts_with("-0") && text.trim_start_matches(['-', '0', '.']).is_empty() {
            text.remove(0);
        }
        let index = field as usize;
        let span = self.span(index);
        let shift = text.len() as i64 - span.len() as i64;
        self.text.replace_range(span, &text);
        for start in &mut self.starts[index + 1..] {
            *start = (*start as i64 + shift) as u32;
        }
        self.end = (self.end as i64 + shift) as u32;
    }
}

/// A whole weather file.
#[derive(Debug, Clone, PartialEq)]
pub struct Epw {
    /// The header lines, each with its line ending.
    header: Vec<String>,
    pub records: Vec<Record>,
}

impl Epw {
    pub fn read(path: &Path) -> Result<Epw, EpwError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| EpwError::Io { path: path.display().to_string(), source })?;
        Epw::parse(&text)
    }

    pub fn parse(text: &str) -> Result<Epw, EpwError> {
        let lines: Vec<&str> = text.split_inclusive('\n').collect();
        if lines.len() <= HEADER_LINES {
            return Err(EpwError::TooShort(lines.len()));
        }
        let header = lines[..HEADER_LINES].iter().map(|l| (*l).to_owned()).collect();
        let mut records = Vec::with_capacity(lines.len() - HEADER_LINES);
        for (offset, line) in lines[HEADER_LINES..].iter().enumerate() {
            let number = HEADER_LINES + offset + 1;
            let record = Record::new(line, number);
            if record.field_count() < 22 {
                return Err(EpwError::ShortRecord { line: number, fields: record.field_count() });
            }
            for field in [Field::Month, Field::Day, Field::Hour, Field::DryBulb, Field::RelativeHumidity] {
                record.get(field)?;
            }
            records.push(record);
        }
        Ok(Epw { header, records })
    }

    /// The first header line's location (city, region, country).
    pub fn location(&self) -> String {
        let fields: Vec<&str> = self.header[0].trim_end().split(',').collect();
        fields.get(1..4).map(|f| f.join(", ")).unwrap_or_default()
    }

    pub fn write_string(&self) -> String {
        let mut text = String::with_capacity(self.records.len() * 400);
        for line in &self.header {
            text.push_str(line);
        }
        for record in &self.records {
            text.push_str(&record.text);
        }
        text
    }

    pub fn write(&self, path: &Path) -> Result<(), EpwError> {
        std::fs::write(path, self.write_string())
            .map_err(|source| EpwError::Io { path: path.display().to_string(), source })
    }

    /// The dry-bulb temperature of every hour, in file order.
    pub fn dry_bulb(&self) -> Vec<f64> {
        self.records.iter().map(|r| r.get(Field::DryBulb).expect("checked when read")).collect()
    }

    /// The dry-bulb temperature at `month`/`day`, hour ending `hour` (1–24),
    /// as the file gives it; None for an hour the file lacks.
    pub fn dry_bulb_at(&self, month: u32, day: u32, hour: u32) -> Option<f64> {
        self.records.iter().find_map(|r| {
            let matches = r.get(Field::Month).ok()? as u32 == month
                && r.get(Field::Day).ok()? as u32 == day
                && r.get(Field::Hour).ok()? as u32 == hour;
            matches.then(|| r.get(Field::DryBulb).ok()).flatten()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundled(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weather").join(name)
    }

    #[test]
    fn an_unchanged_file_round_trips_byte_for_byte() {
        // One file with LF and one with CRLF line endings.
        for name in ["USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw", "USA_AZ_Davis-Monthan.AFB.722745_TMY3.epw"] {
            let text = std::fs::read_to_string(bundled(name)).unwrap();
            let epw = Epw::parse(&text).unwrap();
            assert_eq!(epw.records.len(), 8760, "{name}");
            assert!(epw.write_string() == text, "{name} changed on a round trip");
        }
    }

    #[test]
    fn a_changed_field_is_the_only_change() {
        let text = std::fs::read_to_string(bundled("USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw")).unwrap();
        let mut epw = Epw::parse(&text).unwrap();
        assert_eq!(epw.records[0].get(Field::DryBulb).unwrap(), -12.2);
        epw.records[0].set(Field::DryBulb, -11.04, 1);
        let written = epw.write_string();
        let first_record = |t: &str| t.lines().nth(8).unwrap().to_owned();
        assert_eq!(first_record(&written), first_record(&text).replacen(",-12.2,", ",-11.0,", 1));
        assert_eq!(written.lines().skip(9).collect::<Vec<_>>(), text.lines().skip(9).collect::<Vec<_>>());
        assert_eq!(epw.location(), "Chicago Ohare Intl Ap, IL, USA");
    }

    #[test]
    fn setting_a_field_longer_or_shorter_leaves_every_other_field_as_read() {
        let text = std::fs::read_to_string(bundled("USA_AZ_Davis-Monthan.AFB.722745_TMY3.epw")).unwrap();
        let mut epw = Epw::parse(&text).unwrap();
        let noon = &mut epw.records[12];
        let before: Vec<String> = (0..noon.field_count()).map(|i| noon.field(i).to_owned()).collect();
        let changes = [(Field::DryBulb, 1234.5, 1), (Field::DirectNormalIlluminance, 0.0, 0), (Field::Year, 7.0, 0)];
        for (field, value, decimals) in changes {
            noon.set(field, value, decimals);
        }
        for (index, was) in before.iter().enumerate() {
            match changes.iter().find(|(field, ..)| *field as usize == index) {
                Some((field, value, _)) => assert_eq!(noon.get(*field).unwrap(), *value, "field {index}"),
                None => assert_eq!(noon.field(index), was, "field {index}"),
            }
        }
        assert!(noon.text.ends_with("\r\n"), "the line keeps its ending");
    }

    #[test]
    fn values_are_written_as_epw_files_write_them() {
        let mut epw = Epw::parse(&format!("{}1986,1,1,1,0,x,{}\n", "H\n".repeat(8), vec!["1"; 30].join(","))).unwrap();
        let cases = [(-0.04, 1, "0.0"), (21.25, 1, "21.2"), (-3.96, 1, "-4.0"), (812.6, 0, "813")];
        for (value, decimals, text) in cases {
            epw.records[0].set(Field::DryBulb, value, decimals);
            assert_eq!(epw.records[0].field(6), text, "{value}");
        }
    }

    #[test]
    fn malformed_files_are_refused_with_the_line() {
        let cases = [
            ("LOCATION\n".to_owned(), "an EPW has 8 header lines"),
            (format!("{}1986,1,1\n", "H\n".repeat(8)), "line 9: 3 fields"),
            (format!("{}1986,1,1,1,0,x,warm,{}\n", "H\n".repeat(8), vec!["1"; 30].join(",")), "field 7 is \"warm\""),
        ];
        for (text, expected) in cases {
            let error = Epw::parse(&text).unwrap_err().to_string();
            assert!(error.contains(expected), "{error}");
        }
    }
}
