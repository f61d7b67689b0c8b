//! Shared by the building and training tests.

use std::path::{Path, PathBuf};

/// The checkout's root.
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).ancestors().nth(2).expect("tests/building sits two folders down").to_owned()
}
