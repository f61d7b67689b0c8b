//! TensorBoard event files, so that `octopus train`'s curves open where
//! RL users look for them (`tensorboard --logdir runs/`), beside
//! `episodes.csv`. An event file is TFRecord-framed `Event` messages
//! (TensorFlow's `core/util/event.proto` and `summary.proto`), each record
//! `length | masked CRC32C(length) | data | masked CRC32C(data)`; its
//! first event names the file version.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// `tensorflow.Event`: the fields a scalar summary needs (`file_version`,
/// `summary` and `session_log` are arms of its `oneof what`, which prost
/// encodes the same as optional fields).
#[derive(Clone, PartialEq, prost::Message)]
struct Event {
    #[prost(double, tag = "1")]
    wall_time: f64,
    #[prost(int64, tag = "2")]
    step: i64,
    #[prost(string, optional, tag = "3")]
    file_version: Option<String>,
    #[prost(message, optional, tag = "5")]
    summary: Option<Summary>,
    #[prost(message, optional, tag = "7")]
    session_log: Option<SessionLog>,
}

/// `tensorflow.SessionLog`, for its START: TensorBoard then drops the
/// events of earlier files at this step and after, which a resumed run
/// writes again.
#[derive(Clone, PartialEq, prost::Message)]
struct SessionLog {
    /// `SessionStatus`: START is 1.
    #[prost(int32, tag = "1")]
    status: i32,
}

const SESSION_START: i32 = 1;

/// `tensorflow.Summary`.
#[derive(Clone, PartialEq, prost::Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<Value>,
}

/// `tensorflow.Summary.Value` with its `simple_value` arm.
#[derive(Clone, PartialEq, prost::Message)]
struct Value {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, optional, tag = "2")]
    simple_value: Option<f32>,
}

/// One event file, written record by record and flushed after each
/// episode's scalars, so that a run cut short keeps its curves.
pub struct EventWriter {
    file: File,
    path: PathBuf,
}

impl EventWriter {
    /// A new event file in `dir` (`events.out.tfevents.SECONDS.PID.octopus`:
    /// TensorBoard reads every file whose name holds `tfevents`, in name
    /// order) for a run whose next episode is `first_step`: a resumed run
    /// adds one, and its session start there hides what an earlier file
    /// holds of the episodes after the checkpoint it resumed from.
    pub fn create(dir: &Path, first_step: u64) -> std::io::Result<EventWriter> {
        let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
        let path = dir.join(format!("events.out.tfevents.{}.{}.octopus", now.as_secs(), std::process::id()));
        let mut writer = EventWriter { file: File::create(&path)?, path };
        writer.write(&Event {
            wall_time: now.as_secs_f64(),
            step: 0,
            file_version: Some("brain.Event:2".into()),
            summary: None,
            session_log: None,
        })?;
        writer.write(&Event {
            wall_time: now.as_secs_f64(),
            step: first_step as i64,
            file_version: None,
            summary: None,
            session_log: Some(SessionLog { status: SESSION_START }),
        })?;
        Ok(writer)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The scalars of one step (an episode), each under its tag.
    pub fn scalars(&mut self, step: u64, scalars: &[(&str, f64)]) -> std::io::Result<()> {
        let wall_time = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default().as_secs_f64();
        let value = scalars
            .iter()
            .filter(|(_, value)| value.is_finite())
            .map(|&(tag, value)| Value { tag: tag.to_owned(), simple_value: Some(value as f32) })
            .collect();
        let summary = Some(Summary { value });
        self.write(&Event { wall_time, step: step as i64, file_version: None, summary, session_log: None })?;
        self.file.sync_data()
    }

    fn write(&mut self, event: &Event) -> std::io::Result<()> {
        let data = prost::Message::encode_to_vec(event);
        let length = (data.len() as u64).to_le_bytes();
        let mut record = Vec::with_capacity(data.len() + 16);
        record.extend_from_slice(&length);
        record.extend_from_slice(&masked_crc(&length).to_le_bytes());
        record.extend_from_slice(&data);
        record.extend_from_slice(&masked_crc(&data).to_le_bytes());
        self.file.write_all(&record)
    }
}

/// TFRecord's masked CRC32C, which keeps a CRC of data that holds CRCs
/// from being one.
fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_framed_with_masked_crcs_and_hold_the_scalars() {
        let dir = tempfile::tempdir().unwrap();
        let mut writer = EventWriter::create(dir.path(), 2).unwrap();
        writer.scalars(3, &[("episode/reward", -12.5), ("train/loss", f64::NAN)]).unwrap();
        let bytes = std::fs::read(writer.path()).unwrap();
        let mut events = Vec::new();
        let mut rest = bytes.as_slice();
        while !rest.is_empty() {
            let (length, tail) = rest.split_at(8);
            assert_eq!(u32::from_le_bytes(tail[..4].try_into().unwrap()), masked_crc(length));
            let n = u64::from_le_bytes(length.try_into().unwrap()) as usize;
            let data = &tail[4..4 + n];
            assert_eq!(u32::from_le_bytes(tail[4 + n..8 + n].try_into().unwrap()), masked_crc(data));
            events.push(<Event as prost::Message>::decode(data).unwrap());
            rest = &tail[8 + n..];
        }
        assert_eq!(events[0].file_version.as_deref(), Some("brain.Event:2"));
        assert_eq!((events[1].step, events[1].session_log.as_ref().map(|log| log.status)), (2, Some(SESSION_START)));
        let summary = events[2].summary.as_ref().unwrap();
        assert_eq!(events[2].step, 3);
        // A NaN (no loss before the learner starts) is left out, not written.
        assert_eq!(summary.value, [Value { tag: "episode/reward".into(), simple_value: Some(-12.5) }]);
        // TFRecord's mask: CRC32C("") is 0, masked 0xa282ead8.
        assert_eq!(masked_crc(b""), 0xa282_ead8);
    }
}
