//! The stand-in BCVTB installation EnergyPlus needs before it connects.
//!
//! EnergyPlus (PtolemyServer mode) validates `variables.cfg` by running
//! `java -jar "$BCVTB_HOME/lib/xml/build/jar/DTDValidator.jar" "variables.cfg"
//! "$BCVTB_HOME/lib/xml/"` through the shell, and refuses to start without
//! `$BCVTB_HOME/lib/xml/variables.dtd`. Most users have neither BCVTB nor
//! Java. So each run gets a small BCVTB home of its own: the DTD, and a
//! `bin/java` that EnergyPlus finds first on its `PATH`. That `java` performs
//! the same check with libxml2 (Python's lxml, `bin/dtd-validator.py`): the
//! file is parsed and validated against the DTD, and an invalid file fails
//! the run exactly as BCVTB's validator would. It answers nothing but that
//! one command.
//!
//! A Python start-up with lxml costs about 65 ms, a tenth of a co-simulated
//! month, so Octopus validates the `variables.cfg` it wrote itself, while
//! EnergyPlus starts (once per content and process), and leaves a copy as
//! `bin/validated-variables.cfg`; `java` passes a file identical to that copy
//! at once and validates any other (one a person edited in `serve` mode, or
//! one EnergyPlus reads before Octopus's check is done).

use std::fs;
use std::io;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

use octopus_bcvtb::config::{VARIABLES_DTD, VARIABLES_DTD_FILE};

/// The validator, run as `python dtd-validator.py -jar DTDValidator.jar FILE
/// DTD_DIR` (BCVTB's arguments); exits [`NO_LXML_EXIT`] when lxml is missing.
const DTD_VALIDATOR: &str = r#"# Written by Octopus: BCVTB's DTDValidator (java -jar DTDValidator.jar
# FILE DTD_DIR) with libxml2 (lxml), so that no Java or BCVTB installation is
# needed.
import os
import sys

args = sys.argv[1:]
if len(args) != 4 or args[0] != "-jar" or not args[1].endswith("DTDValidator.jar"):
    sys.exit("octopus java stand-in: only BCVTB's DTDValidator is available here, not: java " + " ".join(args))
xml_file, dtd_dir = args[2], args[3]
try:
    from lxml import etree
except ImportError as error:
    print(f"octopus java stand-in: {sys.executable} cannot import lxml: {error}", file=sys.stderr)
    sys.exit(3)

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

/// The validator's exit status when its Python has no lxml.
pub const NO_LXML_EXIT: i32 = 3;

/// The `java` EnergyPlus runs; `{python}` is replaced by the interpreter,
/// quoted for `sh`. The shortcut needs BCVTB's exact arguments, the DTD of
/// this home, and a file byte-identical to the validated copy.
const JAVA_STAND_IN: &str = r#"#!/bin/sh
# Written by Octopus: EnergyPlus validates variables.cfg by running
#   java -jar $BCVTB_HOME/lib/xml/build/jar/DTDValidator.jar FILE DTD_DIR
# and this stand-in does that check with lxml (dtd-validator.py beside it).
# The file Octopus validated itself is validated-variables.cfg here; an
# identical file passes without a second Python start-up.
here=${0%/*}
if [ "$#" -eq 4 ] && [ "$1" = -jar ] && [ "$4" -ef "$here/../lib/xml" ] &&
   cmp -s "$3" "$here/validated-variables.cfg"; then
  case "$2" in *DTDValidator.jar) exit 0 ;; esac
fi
exec {python} "$here/dtd-validator.py" "$@"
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
    /// Writes the DTD, the validator and the stand-in `java` under
    /// `dir/bcvtb`, the validator run by `python` (which must have lxml).
    pub fn create(dir: &Path, python: &Path) -> io::Result<BcvtbHome> {
        let home = dir.join("bcvtb");
        let xml = home.join("lib").join("xml");
        let bin = home.join("bin");
        fs::create_dir_all(&xml)?;
        fs::create_dir_all(&bin)?;
        fs::write(xml.join(VARIABLES_DTD_FILE), VARIABLES_DTD)?;
        fs::write(bin.join("dtd-validator.py"), DTD_VALIDATOR)?;
        let python = format!("'{}'", python.to_string_lossy().replace('\'', "'\\''"));
        let java = bin.join("java");
        fs::write(&java, JAVA_STAND_IN.replacen("{python}", &python, 1))?;
        fs::set_permissions(&java, fs::Permissions::from_mode(0o755))?;
        Ok(BcvtbHome { home, bin })
    }

    /// The arguments EnergyPlus gives `java` for `variables_cfg`.
    pub fn validator_args(&self, variables_cfg: &Path) -> [std::ffi::OsString; 5] {
        [
            self.bin.join("dtd-validator.py").into_os_string(),
            "-jar".into(),
            self.home.join("lib/xml/build/jar/DTDValidator.jar").into_os_string(),
            variables_cfg.as_os_str().to_owned(),
            self.home.join("lib/xml/").into_os_string(),
        ]
    }

    /// Records `text` as a validated variables.cfg (written whole, then
    /// renamed, so that `java` never compares against half a file).
    pub fn mark_validated(&self, text: &str) -> io::Result<()> {
        let partial = self.bin.join(".validated-variables.cfg.partial");
        fs::write(&partial, text)?;
        fs::rename(&partial, self.bin.join("validated-variables.cfg"))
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
