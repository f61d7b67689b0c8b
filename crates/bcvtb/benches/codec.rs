//! Decode and encode of one 24-value line, the size of the OCTOPUS
//! building's exchange.

use bytes::BytesMut;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use octopus_bcvtb::{decode_line, encode, Message, Values};

fn line_of_24() -> Vec<u8> {
    let values: Vec<f64> = (0..24).map(|i| -17.25 + 3.7 * f64::from(i) + 1e-3 / f64::from(i + 1)).collect();
    // As EnergyPlus writes it: %20.15e with a space after every field.
    let mut line = format!("2 0 {} 0 0 9.000000000000000e+02 ", values.len());
    for value in values {
        line.push_str(&format!("{value:20.15e} "));
    }
    line.into_bytes()
}

fn codec(c: &mut Criterion) {
    let line = line_of_24();
    let message = decode_line(&line).unwrap().message;
    let mut out = BytesMut::with_capacity(1024);
    c.bench_function("decode 24-value line", |b| b.iter(|| decode_line(black_box(&line)).unwrap()));
    c.bench_function("encode 24-value line", |b| {
        b.iter(|| {
            out.clear();
            encode(black_box(&message), &mut out);
        })
    });
    let reply = Message::Normal(Values::new(900.0, vec![21.5, 0.75, 120.0, 0.25, 24.0]).unwrap());
    c.bench_function("decode 24 + encode 5-value reply", |b| {
        b.iter(|| {
            let decoded = decode_line(black_box(&line)).unwrap();
            out.clear();
            encode(black_box(&reply), &mut out);
            decoded
        })
    });
}

criterion_group!(benches, codec);
criterion_main!(benches);
