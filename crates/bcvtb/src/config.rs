//! The two files EnergyPlus reads from its working directory before it
//! connects: `socket.cfg` (where to connect) and `variables.cfg` (what is
//! exchanged, in wire order).

use std::net::SocketAddr;

use quick_xml::escape::escape;

/// One value EnergyPlus sends each step: an `Output:Variable`'s key and name,
/// exactly as in the IDF (`Zone Mean Air Temperature` of `ZONE ONE`).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct OutputVariable {
    pub key: String,
    pub name: String,
}

/// What a value sent to EnergyPlus drives.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Input {
    /// An `ExternalInterface:Schedule`.
    Schedule(String),
    /// An `ExternalInterface:Variable`: an EMS variable, for what a schedule
    /// cannot reach (EnergyPlus reads a scheduled slat angle's range once,
    /// so daylighting ignores changes made through a schedule).
    Variable(String),
}

impl Input {
    pub fn name(&self) -> &str {
        match self {
            Input::Schedule(name) | Input::Variable(name) => name,
        }
    }
}

/// What crosses the socket, in wire order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Variables {
    /// What EnergyPlus reads from us, named as EnergyPlus looks it up (see
    /// the runner for the 25.x `_xi_dy_` suffix of schedules).
    pub inputs: Vec<Input>,
    /// Values EnergyPlus sends us.
    pub outputs: Vec<OutputVariable>,
}

/// The name of the document type EnergyPlus validates `variables.cfg` against.
pub const VARIABLES_DTD_FILE: &str = "variables.dtd";

/// The DTD of `variables.cfg`, as BCVTB ships it in `lib/xml/variables.dtd`.
pub const VARIABLES_DTD: &str = include_str!("variables.dtd");

/// The text of `socket.cfg` for a server listening at `address`.
pub fn socket_cfg(address: SocketAddr) -> String {
    let host = escape(address.ip().to_string()).into_owned();
    format!(
        "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n\
         <BCVTB-client>\n  <ipc>\n    <socket port=\"{port}\" hostname=\"{host}\"/>\n  </ipc>\n</BCVTB-client>\n",
        port = address.port(),
    )
}

/// The text of `variables.cfg`: inputs first, then outputs, each in order.
pub fn variables_cfg(variables: &Variables) -> String {
    let mut text = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <!DOCTYPE BCVTB-variables SYSTEM \"{VARIABLES_DTD_FILE}\">\n<BCVTB-variables>\n"
    );
    for input in &variables.inputs {
        let (attribute, name) = match input {
            Input::Schedule(name) => ("schedule", name),
            Input::Variable(name) => ("variable", name),
        };
        text.push_str(&format!(
            "  <variable source=\"Ptolemy\">\n    <EnergyPlus {attribute}=\"{}\"/>\n  </variable>\n",
            escape(name.as_str())
        ));
    }
    for output in &variables.outputs {
        text.push_str(&format!(
            "  <variable source=\"EnergyPlus\">\n    <EnergyPlus name=\"{}\" type=\"{}\"/>\n  </variable>\n",
            escape(output.key.as_str()),
            escape(output.name.as_str())
        ));
    }
    text.push_str("</BCVTB-variables>\n");
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn socket_cfg_names_host_and_port() {
        let text = socket_cfg("127.0.0.1:40123".parse().unwrap());
        assert!(text.contains("<socket port=\"40123\" hostname=\"127.0.0.1\"/>"), "{text}");
        assert!(text.starts_with("<?xml"));
    }

    #[test]
    fn variables_cfg_lists_inputs_then_outputs_escaped() {
        let variables = Variables {
            inputs: vec![
                Input::Schedule("HtgSP_xi_dy_".into()),
                Input::Schedule("A&B".into()),
                Input::Variable("Slat".into()),
            ],
            outputs: vec![OutputVariable { key: "ZONE <1>".into(), name: "Zone Mean Air Temperature".into() }],
        };
        let text = variables_cfg(&variables);
        let htg = text.find("schedule=\"HtgSP_xi_dy_\"").unwrap();
        let amp = text.find("schedule=\"A&amp;B\"").unwrap();
        let out = text.find("name=\"ZONE &lt;1&gt;\" type=\"Zone Mean Air Temperature\"").unwrap();
        let slat = text.find("<EnergyPlus variable=\"Slat\"/>").unwrap();
        assert!(htg < amp && amp < slat && slat < out, "{text}");
        assert!(text.contains("<!DOCTYPE BCVTB-variables SYSTEM \"variables.dtd\">"));
    }
}
