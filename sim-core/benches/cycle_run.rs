//! One FTP-75 run of the conventional vehicle, kinematic and dynamic.
//! Run with `RUST_BACKTRACE=0 cargo bench -p sim-core`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use sim_core::presets::conventional;
use sim_core::sim::{simulate, Method, SimOptions};
use sim_core::Cycle;

fn bench(c: &mut Criterion) {
    let doc = conventional();
    let ftp = Cycle::builtin("ftp75").expect("ftp75");
    c.bench_function("conventional vehicle build", |b| {
        b.iter(|| sim_core::architectures::conventional::Conventional::from_doc(black_box(&doc)))
    });
    for method in [Method::Kinematic, Method::Dynamic] {
        let opts = SimOptions {
            method,
            ..Default::default()
        };
        c.bench_function(&format!("conventional ftp75 {}", method.as_str()), |b| {
            b.iter(|| {
                simulate(black_box(&doc), black_box(&ftp), &opts)
                    .expect("run")
                    .summary
                    .fuel_g
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
