//! Sessions against misbehaving peers and controllers: every fault is a
//! typed error that names the exchange, nothing hangs, nothing panics, and
//! other sessions on the same server carry on. No EnergyPlus needed.

use std::time::{Duration, Instant};

use harness::{play, serve_once, test_zone_spec, trace};
use octopus_bcvtb::DecodeErrorKind;
use octopus_control::{ControlError, Controller, Fixed, Setback, Step};
use octopus_cosim::connection::ConnectionError;
use octopus_cosim::{SessionError, SessionErrorKind, SessionOptions, SessionSpec};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpStream;

/// A data line from EnergyPlus with the test zone's four outputs.
fn data(time: f64) -> String {
    format!("2 0 4 0 0 {time:e} -5.0 20.0 1000.0 0.0 \n")
}

fn quick() -> SessionOptions {
    SessionOptions {
        first_message_timeout: Duration::from_secs(5),
        read_timeout: Duration::from_millis(300),
        ..Default::default()
    }
}

/// A hand-driven EnergyPlus.
struct Client {
    read: BufReader<tokio::net::tcp::OwnedReadHalf>,
    write: tokio::net::tcp::OwnedWriteHalf,
}

impl Client {
    async fn connect(address: std::net::SocketAddr) -> Client {
        let (read, write) = TcpStream::connect(address).await.unwrap().into_split();
        Client { read: BufReader::new(read), write }
    }

    async fn send(&mut self, bytes: &[u8]) {
        let _ = self.write.write_all(bytes).await;
    }

    /// The server's next line, or None once it has closed the connection.
    async fn reply(&mut self) -> Option<String> {
        let mut line = String::new();
        match tokio::time::timeout(Duration::from_secs(5), self.read.read_line(&mut line)).await {
            Ok(Ok(0)) | Ok(Err(_)) => None,
            Ok(Ok(_)) => Some(line),
            Err(_) => panic!("the server neither replied nor closed within 5 s"),
        }
    }
}

async fn failing_session(
    spec: SessionSpec,
    controller: impl Controller + 'static,
    script: &[&[u8]],
) -> (SessionError, Vec<String>) {
    let (address, session) = serve_once(spec, controller, quick(), None).await;
    let mut client = Client::connect(address).await;
    let mut replies = Vec::new();
    for line in script {
        client.send(line).await;
        if line.ends_with(b"\n") {
            match client.reply().await {
                Some(reply) => replies.push(reply),
                None => break,
            }
        }
    }
    drop(client);
    let error = session.await.unwrap().expect_err("the session must fail");
    (error, replies)
}

#[tokio::test]
async fn malformed_line_is_a_decode_error_naming_the_exchange_and_text() {
    let (error, replies) = failing_session(
        test_zone_spec(),
        Setback::office_default(),
        &[data(0.0).as_bytes(), b"2 0 4 0 0 900 -5 oops 1 0\n"],
    )
    .await;
    assert_eq!(replies.len(), 1);
    assert_eq!(error.exchange, 1);
    let SessionErrorKind::Decode(decode) = &error.kind else { panic!("{error:?}") };
    assert_eq!(decode.kind, DecodeErrorKind::Malformed { expected: "double", at: 17 });
    let text = format!("{}: {}: {}", error, error.kind, decode);
    assert!(text.contains("at exchange 1 (t = 0 s)") && text.contains("\"2 0 4 0 0 900 -5 oops 1 0\""), "{text}");
}

#[tokio::test]
async fn wrong_value_count_is_refused() {
    let (error, _) =
        failing_session(test_zone_spec(), Setback::office_default(), &[b"2 0 3 0 0 0 1.0 2.0 3.0\n"]).await;
    assert!(matches!(error.kind, SessionErrorKind::WrongOutputCount { expected: 4, found: 3, .. }), "{error:?}");
}

#[tokio::test]
async fn over_long_line_is_refused_without_waiting_for_its_end() {
    let long = vec![b'2'; 70 * 1024];
    let (error, _) = failing_session(test_zone_spec(), Setback::office_default(), &[&long]).await;
    assert!(matches!(error.kind, SessionErrorKind::Read(ConnectionError::LineTooLong(_))), "{error:?}");
}

#[tokio::test]
async fn non_finite_values_from_energyplus_are_refused() {
    let (error, _) =
        failing_session(test_zone_spec(), Setback::office_default(), &[b"2 0 4 0 0 0 -5.0 nan 1000.0 0.0\n"]).await;
    // Named as the API transport names it: the output and what was sent.
    let SessionErrorKind::NonFiniteOutput { output, value } = &error.kind else { panic!("{error:?}") };
    assert_eq!((output.as_str(), value.as_str()), ("Zone Mean Air Temperature of ZONE ONE", "nan"));
    assert_eq!(error.exchange, 0);
}

#[tokio::test]
async fn unknown_flag_is_refused() {
    let (error, _) = failing_session(test_zone_spec(), Setback::office_default(), &[b"2 5 \n"]).await;
    let SessionErrorKind::Decode(decode) = &error.kind else { panic!("{error:?}") };
    assert_eq!(decode.kind, DecodeErrorKind::UnknownFlag(5));
}

#[tokio::test]
async fn a_client_closing_mid_run_ends_the_session() {
    let (error, replies) =
        failing_session(test_zone_spec(), Setback::office_default(), &[data(0.0).as_bytes(), data(900.0).as_bytes()])
            .await;
    assert_eq!(replies.len(), 2);
    assert!(matches!(error.kind, SessionErrorKind::ClosedBeforeEnd), "{error:?}");
    assert_eq!((error.exchange, error.time), (2, Some(900.0)));
}

#[tokio::test]
async fn a_client_closing_mid_line_ends_the_session() {
    let (error, _) =
        failing_session(test_zone_spec(), Setback::office_default(), &[data(0.0).as_bytes(), b"2 0 4 0"]).await;
    assert!(matches!(error.kind, SessionErrorKind::Read(ConnectionError::ClosedMidLine(_))), "{error:?}");
}

#[tokio::test]
async fn a_stalled_client_times_out() {
    let (address, session) = serve_once(test_zone_spec(), Setback::office_default(), quick(), None).await;
    let mut client = Client::connect(address).await;
    client.send(data(0.0).as_bytes()).await;
    assert!(client.reply().await.is_some());
    let started = Instant::now();
    // Send nothing more, but keep the socket open.
    let error = session.await.unwrap().expect_err("a stall must end the session");
    assert!(matches!(error.kind, SessionErrorKind::Timeout(t) if t == Duration::from_millis(300)), "{error:?}");
    assert!(started.elapsed() < Duration::from_secs(5));
    assert_eq!(client.reply().await, None, "the server hangs up on a stalled client");
}

/// A controller that misbehaves at its second decision.
struct Returns(f64, f64);

impl Controller for Returns {
    fn decide(&mut self, step: &Step<'_>, inputs: &mut [f64]) -> Result<(), ControlError> {
        inputs.copy_from_slice(&[20.0, 25.0]);
        if step.index == 1 {
            inputs.copy_from_slice(&[self.0, self.1]);
        }
        Ok(())
    }
}

#[tokio::test]
async fn regression_nan_from_the_controller_is_never_sent() {
    // EnergyPlus accepts a NaN setpoint and crashes much later; the server
    // must refuse to send one.
    let (error, replies) =
        failing_session(test_zone_spec(), Returns(f64::NAN, 25.0), &[data(0.0).as_bytes(), data(900.0).as_bytes()])
            .await;
    assert_eq!(replies, ["2 0 2 0 0 0e+00 2e+01 2.5e+01 \n"], "only the good reply went out");
    assert!(matches!(&error.kind, SessionErrorKind::NonFiniteInput { input, .. } if input == "HtgSP"), "{error:?}");
}

#[tokio::test]
async fn out_of_range_controller_values_are_clamped_and_counted() {
    let (address, session) = serve_once(test_zone_spec(), Returns(99.0, -5.0), quick(), None).await;
    let mut client = Client::connect(address).await;
    for time in [0.0, 900.0] {
        client.send(data(time).as_bytes()).await;
        client.reply().await.unwrap();
    }
    client.send(data(1800.0).as_bytes()).await;
    let _ = client.reply().await;
    client.send(b"2 1 \n").await;
    assert_eq!(client.reply().await.as_deref(), Some("2 1 \n"));
    drop(client);
    let summary = session.await.unwrap().unwrap();
    assert_eq!(summary.clamped, 2);
}

#[tokio::test]
async fn out_of_range_reply_is_the_bound() {
    let (address, _session) = serve_once(test_zone_spec(), Returns(99.0, -5.0), quick(), None).await;
    let mut client = Client::connect(address).await;
    client.send(data(0.0).as_bytes()).await;
    client.reply().await.unwrap();
    client.send(data(900.0).as_bytes()).await;
    assert_eq!(client.reply().await.as_deref(), Some("2 0 2 0 0 9e+02 3e+01 1.8e+01 \n"));
}

#[tokio::test]
async fn a_failing_controller_ends_its_session() {
    struct Broken;
    impl Controller for Broken {
        fn decide(&mut self, _: &Step<'_>, _: &mut [f64]) -> Result<(), ControlError> {
            Err(ControlError::new("model weights are missing"))
        }
    }
    let (error, replies) = failing_session(test_zone_spec(), Broken, &[data(0.0).as_bytes()]).await;
    assert!(replies.is_empty());
    assert!(matches!(error.kind, SessionErrorKind::Controller(_)), "{error:?}");
}

#[tokio::test]
async fn many_sessions_at_once_do_not_cross_and_a_failing_one_spares_the_rest() {
    let january = trace("test_zone_january_setback.trace");
    let mut sessions = Vec::new();
    for _ in 0..6 {
        sessions.push(serve_once(test_zone_spec(), Setback::office_default(), SessionOptions::default(), None).await);
    }
    // Two more sessions with their own controllers, one of them broken by
    // a client that sends garbage.
    let (fixed_address, fixed_session) =
        serve_once(test_zone_spec(), Fixed::new(vec![19.0, 27.0]), quick(), None).await;
    let (bad_address, bad_session) = serve_once(test_zone_spec(), Setback::office_default(), quick(), None).await;

    let replays: Vec<_> = sessions
        .iter()
        .map(|(address, _)| {
            let january = january.clone();
            let address = *address;
            tokio::spawn(async move { play(&january, address).await })
        })
        .collect();
    let fixed = tokio::spawn(async move {
        let mut client = Client::connect(fixed_address).await;
        let mut replies = Vec::new();
        for step in 0..200 {
            client.send(data(f64::from(step) * 900.0).as_bytes()).await;
            replies.push(client.reply().await.unwrap());
        }
        client.send(b"2 1 \n").await;
        client.reply().await.unwrap();
        replies
    });
    let bad = tokio::spawn(async move {
        let mut client = Client::connect(bad_address).await;
        client.send(data(0.0).as_bytes()).await;
        client.reply().await.unwrap();
        client.send(b"\x00\x01garbage\xff\n").await;
        client.reply().await
    });

    for replay in replays {
        replay.await.unwrap().expect("each replay gets exactly its own replies");
    }
    for (_, session) in sessions {
        assert_eq!(session.await.unwrap().unwrap().steps, 31 * 96);
    }
    let fixed_replies = fixed.await.unwrap();
    for (step, reply) in fixed_replies.iter().enumerate() {
        let time = time_field(step as f64 * 900.0);
        assert_eq!(*reply, format!("2 0 2 0 0 {time} 1.9e+01 2.7e+01 \n"), "reply {step} of the fixed session");
    }
    assert_eq!(fixed_session.await.unwrap().unwrap().steps, 199);
    assert_eq!(bad.await.unwrap(), None, "the garbage client is hung up on");
    assert!(matches!(bad_session.await.unwrap().unwrap_err().kind, SessionErrorKind::Decode(_)));
}

/// How the encoder writes a time stamp.
fn time_field(time: f64) -> String {
    let mut out = bytes::BytesMut::new();
    let message = octopus_bcvtb::Message::Normal(octopus_bcvtb::Values::new(time, vec![]).unwrap());
    octopus_bcvtb::encode(&message, &mut out);
    let line = String::from_utf8(out.to_vec()).unwrap();
    line.trim_end().rsplit(' ').next().unwrap().to_owned()
}
