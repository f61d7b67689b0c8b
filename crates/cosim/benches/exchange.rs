//! The server's per-exchange overhead with a trivial controller: one
//! EnergyPlus line in, decode, decide, encode, one line out. Measured over an
//! in-memory pipe (the server's own cost) and over loopback TCP (what a
//! co-simulation pays, kernel included).

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use octopus_bcvtb::config::{Input, OutputVariable};
use octopus_control::{Controller, Fixed};
use octopus_cosim::connection::Connection;
use octopus_cosim::session::run_session;
use octopus_cosim::{InputSpec, SessionOptions, SessionSpec};
use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncWrite, AsyncWriteExt, BufReader};

const OUTPUTS: usize = 24;

fn spec() -> SessionSpec {
    SessionSpec {
        inputs: (0..5).map(|i| InputSpec { input: Input::Schedule(format!("In{i}")), min: -1e9, max: 1e9 }).collect(),
        outputs: (0..OUTPUTS).map(|i| OutputVariable { key: "K".into(), name: format!("V{i}") }).collect(),
    }
}

fn lines(exchanges: u64) -> Vec<Vec<u8>> {
    (0..exchanges)
        .map(|step| {
            let mut line = format!("2 0 {OUTPUTS} 0 0 {:20.15e} ", step as f64 * 900.0);
            for i in 0..OUTPUTS {
                line.push_str(&format!("{:20.15e} ", 20.0 + i as f64 / 7.0));
            }
            line.push('\n');
            line.into_bytes()
        })
        .collect()
}

/// Plays EnergyPlus in lock step: one line, wait for the reply, next line.
async fn peer<S: AsyncRead + AsyncWrite + Unpin>(stream: S, lines: &[Vec<u8>]) {
    let (read, mut write) = tokio::io::split(stream);
    let mut read = BufReader::new(read);
    let mut reply = Vec::new();
    for line in lines {
        write.write_all(line).await.unwrap();
        reply.clear();
        read.read_until(b'\n', &mut reply).await.unwrap();
    }
    write.write_all(b"2 1 \n").await.unwrap();
    reply.clear();
    read.read_until(b'\n', &mut reply).await.unwrap();
}

async fn session_over<S: AsyncRead + AsyncWrite + Unpin>(server: S, client: S, lines: &[Vec<u8>]) -> Duration {
    let spec = spec();
    let mut controller = Fixed::new(vec![21.0, 0.5, 90.0, 0.0, 24.0]);
    controller.start(&spec.layout()).unwrap();
    let options = SessionOptions::default();
    let started = Instant::now();
    let mut connection = Connection::new(server, options.max_line);
    let (summary, ()) =
        tokio::join!(run_session(&mut connection, &spec, &mut controller, &options, None), peer(client, lines));
    let elapsed = started.elapsed();
    assert_eq!(summary.unwrap().exchanges, lines.len() as u64);
    elapsed
}

fn exchange(c: &mut Criterion) {
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let per_session = 2_000;
    let lines = lines(per_session);
    let mut group = c.benchmark_group("server exchange (24 outputs, 5 inputs)");
    group.bench_function("in-memory pipe, per exchange", |b| {
        b.iter_custom(|iters| {
            runtime.block_on(async {
                let mut total = Duration::ZERO;
                // One session carries `per_session` exchanges; criterion's
                // iteration count is rounded up to whole sessions.
                for _ in 0..iters.div_ceil(per_session) {
                    let (server, client) = tokio::io::duplex(64 * 1024);
                    total += session_over(server, client, &lines).await;
                }
                total.mul_f64(iters as f64 / (iters.div_ceil(per_session) * per_session) as f64)
            })
        })
    });
    group.bench_function("loopback TCP, per exchange", |b| {
        b.iter_custom(|iters| {
            runtime.block_on(async {
                let mut total = Duration::ZERO;
                for _ in 0..iters.div_ceil(per_session) {
                    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
                    let client = tokio::net::TcpStream::connect(listener.local_addr().unwrap()).await.unwrap();
                    let (server, _) = listener.accept().await.unwrap();
                    server.set_nodelay(true).unwrap();
                    client.set_nodelay(true).unwrap();
                    total += session_over(server, client, &lines).await;
                }
                total.mul_f64(iters as f64 / (iters.div_ceil(per_session) * per_session) as f64)
            })
        })
    });
    group.finish();
}

criterion_group!(benches, exchange);
criterion_main!(benches);
