//! The replay harness: traces recorded from real EnergyPlus 25.2 sessions,
//! played back over TCP by a fake EnergyPlus against the real server loop.
//! Nothing here needs EnergyPlus.

use harness::{play, serve_once, test_zone_spec, trace, Divergence};
use octopus_bcvtb::{ErrorCode, Message};
use octopus_control::{Fixed, Setback};
use octopus_cosim::trace::{read_trace, Direction};
use octopus_cosim::{SessionErrorKind, SessionOptions};

const JANUARY: &str = "test_zone_january_setback.trace";

#[tokio::test]
async fn a_recorded_january_replays_with_identical_replies() {
    let lines = trace(JANUARY);
    let (address, session) =
        serve_once(test_zone_spec(), Setback::office_default(), SessionOptions::default(), None).await;
    let replayed = play(&lines, address).await.expect("every reply matches the recording");
    let summary = session.await.unwrap().expect("the session ends cleanly");

    // January: 31 days of 96 zone steps, plus the warm-up exchange at t = 0,
    // plus the end-of-simulation flag and its acknowledgement.
    assert_eq!(summary.steps, 31 * 96);
    assert_eq!(summary.exchanges, 31 * 96 + 1);
    assert_eq!(summary.last_time, 31.0 * 86400.0);
    assert_eq!(replayed.sent, 31 * 96 + 2);
    assert_eq!(replayed.replies, 31 * 96 + 2);
}

#[tokio::test]
async fn a_different_controller_diverges_at_the_first_reply() {
    // Guards the harness itself: a replay that compared nothing would pass.
    let lines = trace(JANUARY);
    let (address, _session) =
        serve_once(test_zone_spec(), Fixed::new(vec![20.0, 25.0]), SessionOptions::default(), None).await;
    match play(&lines, address).await {
        Err(Divergence::Reply { index, expected, got }) => {
            assert_eq!(index, 1);
            assert_eq!(expected, "2 0 2 0 0 0e+00 1.5e+01 3e+01 ");
            assert_eq!(got, "2 0 2 0 0 0e+00 2e+01 2.5e+01 ");
        }
        other => panic!("expected a divergence, got {other:?}"),
    }
}

#[tokio::test]
async fn recording_a_replay_reproduces_the_trace() {
    let lines = trace(JANUARY);
    let dir = tempfile::tempdir().unwrap();
    let again = dir.path().join("again.trace");
    let (address, session) =
        serve_once(test_zone_spec(), Setback::office_default(), SessionOptions::default(), Some(again.clone())).await;
    play(&lines, address).await.unwrap();
    session.await.unwrap().unwrap();
    let rerecorded = read_trace(&again).unwrap();
    let strip = |lines: &[octopus_cosim::trace::TraceLine]| {
        lines.iter().map(|l| (l.direction, l.bytes.clone())).collect::<Vec<_>>()
    };
    assert_eq!(strip(&rerecorded), strip(&lines));
}

#[tokio::test]
async fn an_energyplus_error_flag_behind_garbage_is_acknowledged_and_reported() {
    // Recorded from EnergyPlus 25.2 whose variables.cfg failed validation:
    // `<garbage>2 -10 ` then `<garbage>2 -1 `, each waiting for a reply.
    let lines = trace("test_zone_invalid_variables_cfg.trace");
    assert!(lines[0].bytes.iter().any(|b| !b.is_ascii()), "the recording keeps the garbage bytes");
    let (address, session) =
        serve_once(test_zone_spec(), Setback::office_default(), SessionOptions::default(), None).await;
    let replayed = play(&lines, address).await.expect("both flags are acknowledged");
    assert_eq!(replayed.replies, 2);
    let error = session.await.unwrap().expect_err("an EnergyPlus error fails the session");
    assert!(matches!(error.kind, SessionErrorKind::Reported(ErrorCode::Initialization)), "{error:?}");
    assert_eq!(error.exchange, 0);
    let replies: Vec<_> = lines.iter().filter(|l| l.direction == Direction::FromServer).collect();
    let flags: Vec<_> = replies.iter().map(|l| octopus_bcvtb::decode_line(&l.bytes).unwrap().message).collect();
    assert_eq!(flags, [Message::Error(ErrorCode::Initialization), Message::Error(ErrorCode::Terminated)]);
}
