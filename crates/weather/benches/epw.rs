//! Reading a year's weather file: every `octopus run` and each process of a
//! training run reads one before its first exchange.

use criterion::{criterion_group, criterion_main, Criterion};
use octopus_weather::Epw;

fn read(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../weather/USA_IL_Chicago-OHare.Intl.AP.725300_TMY3.epw");
    let text = std::fs::read_to_string(path).unwrap();
    c.bench_function("parse a year's EPW (Chicago TMY3)", |b| b.iter(|| Epw::parse(&text).unwrap()));
    let epw = Epw::parse(&text).unwrap();
    c.bench_function("dry bulb of every hour", |b| b.iter(|| epw.dry_bulb()));
}

criterion_group!(benches, read);
criterion_main!(benches);
