//! Criterion benches of the core: describe (checked, learned, KRREG), describe_all and the
//! networks.
//!
//! The model is `REFEXP_MODEL` when set, else the bundled `python/refexp/weights/default.safetensors`
//! when present, else random weights of the paper's layer sizes (it says which). The bundled
//! model's hidden layers are mirror-tied, which the kernels compute with half the
//! multiply-adds: random weights cost more per pair.

use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use refexp::nets::kernel::Isa;
use refexp::nets::mlp::{Activation, Dense, Mlp};
use refexp::{describe, describe_all, BoxFormat, Method, Model, Options, Relation, Scene};

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn random_net(rng: &mut Lcg, sizes: &[usize], last: Activation) -> Mlp {
    let layers = sizes
        .windows(2)
        .enumerate()
        .map(|(k, w)| {
            let act = if k + 2 == sizes.len() {
                last
            } else {
                Activation::Relu
            };
            let wv: Vec<f32> = (0..w[0] * w[1]).map(|_| rng.next() - 0.5).collect();
            let bv: Vec<f32> = (0..w[1]).map(|_| rng.next() - 0.5).collect();
            Dense::from_row_major(w[1], w[0], &wv, &bv, act).expect("valid layer")
        })
        .collect();
    Mlp::new(layers).expect("valid network")
}

fn model() -> Model {
    // `cargo bench` runs in the crate's folder: the bundled model is found from it.
    let path = std::env::var("REFEXP_MODEL").unwrap_or_else(|_| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../python/refexp/weights/default.safetensors"
        )
        .to_string()
    });
    if Path::new(&path).is_file() {
        match Model::load(Path::new(&path)) {
            Ok(m) => {
                eprintln!("model: {path}");
                return m;
            }
            Err(e) => eprintln!("model: {path} not loaded ({e}); random weights"),
        }
    } else {
        eprintln!("model: {path} not found; random weights of the paper's sizes");
    }
    let mut rng = Lcg(1);
    let rpn = random_net(&mut rng, &[8, 32, 16, 6], Activation::Softmax);
    let rin = random_net(&mut rng, &[14, 64, 16, 8, 1], Activation::Sigmoid);
    Model::new(rpn, rin, BTreeMap::new()).expect("valid model")
}

/// A scene of `n` random boxes with a realistic class mix: about n/3 classes, so most
/// objects share their class with one or two others.
pub fn scene(n: usize, seed: u64) -> Scene {
    let mut rng = Lcg(seed);
    let classes = [
        "cup", "book", "bottle", "apple", "fork", "knife", "plate", "bowl", "mouse",
    ];
    let k = (n / 3).clamp(1, classes.len());
    let boxes: Vec<[f32; 4]> = (0..n)
        .map(|_| {
            let (x, y) = (rng.next() * 0.9, rng.next() * 0.9);
            [
                x,
                y,
                0.02 + rng.next() * (0.98 - x) * 0.5,
                0.02 + rng.next() * (0.98 - y) * 0.5,
            ]
        })
        .collect();
    let labels: Vec<&str> = (0..n).map(|i| classes[(i * 7 + i / 3) % k]).collect();
    Scene::new(&boxes, BoxFormat::Xywh, None, &labels).expect("valid scene")
}

fn benches(c: &mut Criterion) {
    let m = model();
    let opts = Options::default();
    let mut g = c.benchmark_group("describe");
    for n in [5usize, 10, 20, 50, 100, 200] {
        let s = scene(n, n as u64);
        for (name, method) in [
            ("checked", Method::Checked),
            ("learned", Method::Learned),
            ("krreg", Method::Krreg),
        ] {
            // Cycle through the targets: their cost differs with their class's size.
            let mut t = 0;
            g.bench_with_input(BenchmarkId::new(name, n), &s, |b, s| {
                b.iter(|| {
                    t = (t + 1) % n;
                    describe(&m, s, black_box(t), &Options { method, ..opts })
                })
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("describe_all");
    g.sample_size(20);
    for n in [10usize, 50, 100, 200] {
        let s = scene(n, n as u64);
        for (name, method) in [("checked", Method::Checked), ("learned", Method::Learned)] {
            g.bench_with_input(BenchmarkId::new(name, n), &s, |b, s| {
                b.iter(|| describe_all(&m, s, &Options { method, ..opts }))
            });
        }
    }
    g.finish();
    // The kernels alone, on 1,024 pairs, per instruction-set path this CPU has.
    // Where the time of one describe goes at N = 20: building the scene (checks, encoding,
    // interning the labels), preparing the networks' per-object parts, and the whole call.
    let mut g = c.benchmark_group("stages_n20");
    let s = scene(20, 20);
    let raw: Vec<[f32; 4]> = s.boxes().to_vec();
    let labels: Vec<String> = (0..20).map(|i| s.label(i).to_string()).collect();
    g.bench_function("scene_new", |b| {
        b.iter(|| Scene::new(black_box(&raw), BoxFormat::Xywh, None, &labels))
    });
    let mut w = m.engine().work(s.boxes());
    g.bench_function("prepare", |b| {
        b.iter(|| {
            m.engine()
                .prepare(Isa::current(), black_box(s.boxes()), &mut w)
        })
    });
    for (name, method) in [("learned", Method::Learned), ("checked", Method::Checked)] {
        let mut t = 0;
        g.bench_function(format!("{name}_with_scene_new"), |b| {
            b.iter(|| {
                t = (t + 1) % 20;
                let s = Scene::new(black_box(&raw), BoxFormat::Xywh, None, &labels)?;
                describe(&m, &s, t, &Options { method, ..opts })
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("kernels_1024_pairs");
    let s = scene(2048, 7);
    let (t, r) = s.boxes().split_at(1024);
    let rels: Vec<Relation> = (0..1024).map(|k| Relation::ALL[k % 6]).collect();
    let mut p = vec![[0.0; 6]; 1024];
    let mut ci = vec![0.0; 1024];
    for isa in Isa::available() {
        g.bench_function(BenchmarkId::new("rpn", isa.name()), |b| {
            b.iter(|| m.engine().presence_pairs(isa, black_box(t), r, &mut p))
        });
        g.bench_function(BenchmarkId::new("rin", isa.name()), |b| {
            b.iter(|| {
                m.engine()
                    .informativeness_pairs(isa, black_box(t), r, &rels, &mut ci)
            })
        });
    }
    g.finish();
    flop_limit(&m, t, r, &rels);
}

/// Multiply-adds per pair of the plain layers: the fused first layer is `width` additions
/// (counted as multiply-adds), then every later layer in full. (The kernels do fewer where a
/// model's layers are mirror-tied: `Engine::multiply_adds`.)
fn madds(net: &Mlp) -> usize {
    let layers = net.layers();
    layers[0].outputs()
        + layers[1..]
            .iter()
            .map(|l| l.inputs() * l.outputs())
            .sum::<usize>()
}

/// The clock the core runs at while it is busy, in GHz, and how it was found.
///
/// On x86-64 it is measured: a chain of dependent integer adds retires one add per cycle,
/// so adds per second is cycles per second. The median of 15 runs of about 10 ms each,
/// taken after the kernels have kept the core busy (a loaded core runs above the nominal
/// clock `/proc/cpuinfo` reports: 3.1-3.2 GHz against 2.45 on the machine
/// docs/performance.md was measured on, so shares against the nominal clock overstate how
/// near the kernels are). Elsewhere, `/proc/cpuinfo`'s figure.
fn clock_ghz() -> Option<(f64, &'static str)> {
    #[cfg(target_arch = "x86_64")]
    {
        let run = || {
            let n: u64 = 4_000_000;
            let start = std::time::Instant::now();
            let mut x: u64 = 0;
            // SAFETY: register arithmetic only; no memory is touched.
            unsafe {
                std::arch::asm!(
                    "2:",
                    "add {x}, 1", "add {x}, 1", "add {x}, 1", "add {x}, 1",
                    "add {x}, 1", "add {x}, 1", "add {x}, 1", "add {x}, 1",
                    "dec {n}",
                    "jnz 2b",
                    x = inout(reg) x,
                    n = inout(reg) n => _,
                    options(nomem, nostack),
                );
            }
            black_box(x);
            (n * 8) as f64 / start.elapsed().as_nanos() as f64
        };
        let mut v: Vec<f64> = (0..15).map(|_| run()).collect();
        v.sort_by(f64::total_cmp);
        Some((v[v.len() / 2], "measured"))
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|c| {
                c.lines()
                    .find(|l| l.starts_with("cpu MHz"))
                    .and_then(|l| l.split(':').nth(1))
                    .and_then(|v| v.trim().parse::<f64>().ok())
            })
            .map(|mhz| (mhz / 1000.0, "/proc/cpuinfo"))
    }
}

/// The distance to the machine, printed beside the kernel cases: each kernel's multiply-adds
/// per pair, its median time per pair here, and the share of the FMA limit that is (vector
/// lanes x 2 FMA ports x the clock of [`clock_ghz`]; an upper bound no real kernel reaches).
fn flop_limit(m: &Model, t: &[[f32; 4]], r: &[[f32; 4]], rels: &[Relation]) {
    let mut p = vec![[0.0; 6]; t.len()];
    let mut c = vec![0.0; t.len()];
    let median_ns = |f: &mut dyn FnMut()| {
        let mut v: Vec<f64> = (0..51)
            .map(|_| {
                let s = std::time::Instant::now();
                for _ in 0..20 {
                    f();
                }
                s.elapsed().as_nanos() as f64 / 20.0 / t.len() as f64
            })
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for isa in Isa::available() {
        let lanes = match isa {
            Isa::Avx512 => 16.0,
            _ => 8.0,
        };
        let [rpn_done, rin_done] = m.engine().multiply_adds();
        let kernels: [(&str, usize, usize, f64); 2] = [
            (
                "rpn",
                rpn_done,
                madds(m.rpn()),
                median_ns(&mut || m.engine().presence_pairs(isa, black_box(t), r, &mut p)),
            ),
            (
                "rin",
                rin_done,
                madds(m.rin()),
                median_ns(&mut || {
                    m.engine()
                        .informativeness_pairs(isa, black_box(t), r, rels, &mut c)
                }),
            ),
        ];
        // RPN as `describe` runs it: a subject against every object of a scene, by blocks of
        // consecutive references (N = 24: three blocks of 8 per subject, no padding).
        let rows = scene(24, 24);
        let mut w = m.engine().work_on(isa, rows.boxes());
        let mut out = Vec::new();
        let per_pair = {
            let n = rows.len();
            let mut v: Vec<f64> = (0..51)
                .map(|_| {
                    let s = std::time::Instant::now();
                    for _ in 0..20 {
                        for i in 0..n {
                            out.clear();
                            let q = refexp::nets::Query::all(i, 0.5, false);
                            m.engine()
                                .candidates(black_box(rows.boxes()), &mut w, q, &mut out);
                        }
                    }
                    s.elapsed().as_nanos() as f64 / 20.0 / (n * n) as f64
                })
                .collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let kernels = [
            kernels[0],
            kernels[1],
            ("rpn by rows (describe)", rpn_done, madds(m.rpn()), per_pair),
        ];
        // The clock right after the kernels ran, as they ran.
        let clock = clock_ghz();
        for (name, ops, plain, ns) in kernels {
            let limit = clock.map_or_else(
                || "clock unknown".to_string(),
                |(g, how)| {
                    let best = ops as f64 / (lanes * 2.0 * g);
                    format!(
                        "FMA limit {best:.1} ns per pair at {g:.2} GHz ({how}): {:.0} % of it",
                        100.0 * best / ns
                    )
                },
            );
            // The share is of the multiply-adds done; a mirror-tied model's are fewer than
            // its plain layers'.
            let plain = if plain == ops {
                String::new()
            } else {
                format!(" ({plain} in the plain layers)")
            };
            eprintln!(
                "kernel {name}/{}: {ops} multiply-adds per pair{plain}, {ns:.1} ns per pair; {limit}",
                isa.name()
            );
        }
    }
}

criterion_group!(core, benches);
criterion_main!(core);
