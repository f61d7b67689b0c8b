//! The stand-in BCVTB installation EnergyPlus needs before it connects.
//!
//! EnergyPlus (PtolemyServer mode) validates `variables.cfg` by running
//! `java -jar "$BCVTB_HOME/lib/xml/build/jar/DTDValidator.jar" "variables.cfg"
//! "$BCVTB_HOME/lib/xml/"` through the shell, and refuses to start without
//! `$BCVTB_HOME/lib/xml/variables.dtd`. Most users have neither BCVTB nor
//! Java. So each run gets a small BCVTB home of its own: the DTD, and a
//! `bin/java` that EnergyPlus finds first on its `PATH`. That `java` performs
//! the same check with libxml2 (Python's lxml): the file is parsed and
//! validated against the DTD, and an invalid file fails the run exactly as
//! BCVTB's validator would. It answers nothing but that one command.

use std::fs;
use std::io;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use octopus_bcvtb::config::{VARIABLES_DTD, VARIABLES_DTD_FILE};

/// The Python program behind the stand-in `java`; `{python}` is replaced by
/// the interpreter's path.
const JAVA_STAND_IN: &str = r#"#!{python}
# Written by Octopus. EnergyPlus validates variables.cfg by running
#   java -jar $BCVTB_HOME/lib/xml/build/jar/DTDValidator.jar FILE DTD_DIR
# This stand-in performs that validation with libxml2 (lxml), so that no
# Java or BCVTB installation is needed. It runs nothing else.
import os
import sys

args = sys.argv[1:]
if len(args) != 4 or args[0] != "-jar" or not args[1].endswith("DTDValidator.jar"):
    sys.exit("octopus java stand-in: only BCVTB's DTDValidator is available here, not: java " + " ".join(args))
xml_file, dtd_dir = args[2], args[3]
from lxml import etree

try:
    dtd = etree.DTD(os.path.join(dtd_dir, "variables.dtd"))
    document = etree.parse(xml_file, etree.XMLParser(dtd_validation=False, load_dtd=False, no_network=True))
except (OSError, etree.Error) as error:
    sys.exit(f"{xml_file}: {error}")
if not dtd.validate(document):
    for entry in dtd.error_log.filter_from_errors():
        print(f"{xml_file}:{entry.line}: {entry.message}", file=sys.stderr)
    sys.exit(f"{xml_file} is not valid against {os.path.join(dtd_dir, 'variables.dtd')}")
"#;

/// Paths of a prepared BCVTB home.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BcvtbHome {
    /// The value for `BCVTB_HOME`.
    pub home: PathBuf,
    /// The folder to put first on EnergyPlus's `PATH`.
    pub bin: PathBuf,
}

impl BcvtbHome {
    /// Writes the DTD and the stand-in `java` under `dir/bcvtb`, the stand-in
    /// run by `python` (which must have lxml).
    pub fn create(dir: &Path, python: &Path) -> io::Result<BcvtbHome> {
        let home = dir.join("bcvtb");
        let xml = home.join("lib").join("xml");
        let bin = home.join("bin");
        fs::create_dir_all(&xml)?;
        fs::create_dir_all(&bin)?;
        fs::write(xml.join(VARIABLES_DTD_FILE), VARIABLES_DTD)?;
        let java = bin.join("java");
        fs::write(&java, JAVA_STAND_IN.replacen("{python}", &python.to_string_lossy(), 1))?;
        fs::set_permissions(&java, fs::Permissions::from_mode(0o755))?;
        Ok(BcvtbHome { home, bin })
    }

    /// EnergyPlus's `PATH`: the stand-in first, then the caller's.
    pub fn path_env(&self) -> std::ffi::OsString {
        let mut paths = vec![self.bin.clone()];
        if let Some(existing) = std::env::var_os("PATH") {
            paths.extend(std::env::split_paths(&existing));
        }
        std::env::join_paths(paths).expect("paths from PATH and our own folder join")
    }
}
