//! What can go wrong reading the data folder and writing the report. Each
//! error names the file it is about; the command prints the chain.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or folder that cannot be read.
    #[error("cannot read {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A CSV table that does not read as its rows.
    #[error("cannot read {}", path.display())]
    Table {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    /// One row of a training run's `episodes.csv` that does not read.
    #[error("{}: row {row}", path.display())]
    Row {
        path: PathBuf,
        row: usize,
        #[source]
        source: csv::Error,
    },
    /// A `CONTROLLER.json` that is not a run summary.
    #[error("{}: not a run summary", path.display())]
    Summary {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// A selection table (`octopus select`'s input) whose rows do not read.
    #[error("invalid selection table {}", path.display())]
    Selection {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    /// A `steps.csv` that does not give daily energy.
    #[error("in {}", path.display())]
    Steps {
        path: PathBuf,
        #[source]
        source: Box<Error>,
    },
    /// A figure plotters cannot draw (its error is not `std::error::Error`).
    #[error("cannot draw {}: {message}", path.display())]
    Figure { path: PathBuf, message: String },
    #[error("the bundled DejaVu Sans font does not load")]
    Font,
    /// Data, a template or a row that reads but cannot be reported; the
    /// message says where and what.
    #[error("{0}")]
    Invalid(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn read(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
        move |source| Error::Read { path: path.to_owned(), source }
    }

    pub(crate) fn table(path: &Path) -> impl FnOnce(csv::Error) -> Error + '_ {
        move |source| Error::Table { path: path.to_owned(), source }
    }
}

/// `return Err(Error::Invalid(format!(…)))`.
macro_rules! invalid {
    ($($message:tt)*) => {
        return Err($crate::Error::Invalid(format!($($message)*)))
    };
}
pub(crate) use invalid;
